//! `omnikeeper dataset`: a labelled set of rendered frames for training or
//! testing perception elsewhere.
//!
//! Frame `k` of a dataset with seed `S` is a pure function of the scene, the
//! command's image settings, `S` and `k` ([`frame_spec`]): its start is drawn
//! by [`Field::reset`] (docs/design.md §7: ball on the start half circle, robot in the
//! start disc, random heading) from a [`StdRng`] seeded from `(S, k)` alone
//! ([`frame_rng`]), then its focal length, uniform over the scene's zoom range
//! (not rounded, so every frame has its own calibration file), then its
//! sensor-noise seed. So frame `k` is the same whatever `--n`, `--batch` or
//! what an interrupted run left behind. (`StdRng` is ChaCha12 in the `rand`
//! version that `Cargo.lock` pins; another `rand` may draw other starts.)
//!
//! Files in the output folder, `NNNNNN` the zero-padded frame index:
//!
//! - `frame_NNNNNN.png`: the RGB frame;
//! - `frame_NNNNNN_mask.png`: 8-bit object ids of the pixel-centre rays
//!   ([`crate::render::object_id`]; names in the JSON's `object_ids`);
//! - `frame_NNNNNN_calib.yaml`: the camera at this frame's focal length,
//!   OpenCV `cv::omnidir` YAML ([`crate::calib`]); none for a camera that
//!   eq. 1 does not describe (docs/design.md §10), whose `calib` column is empty;
//! - `frame_NNNNNN.json`: [`DatasetLabels`]: the analytic labels
//!   ([`frame_labels`]) plus the frame's seeds, settings, file names and the
//!   id table, and the length and CRC-32 of the other three files
//!   ([`FileDigest`]). Written last, atomically: its presence means the frame
//!   is complete. A rerun keeps a complete frame only if its labels parse and
//!   every file still has its recorded length and CRC-32; a damaged frame
//!   (a file truncated, overwritten or garbled since) is rendered again, to
//!   the same bytes;
//! - `index.csv`: one row per complete frame ([`INDEX_HEADER`]), rewritten
//!   atomically while frames are written (at most once a second, so it
//!   trails the frames on disk by a second or so: its cost grows with the
//!   frames done, and a rewrite per batch would make the command quadratic) and always
//!   at the end, also when the command is interrupted or fails. A rerun
//!   rebuilds it from the complete frames.
//!
//! Pace: batch `n + 1` renders while batches `n`, `n − 1`, … (up to four)
//! are labelled, encoded and written on worker threads (one per core each).
//! PNGs are encoded for speed ([`crate::io::save_png`]: fast deflate, "Up"
//! filter: several times faster than adaptive filtering for slightly larger
//! files), because the writers share the CPU with a software renderer.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::app::{AppError, CameraArgs, scene_with_camera};
use crate::calib::write_validated_calibration;
use crate::gpu::{AdapterSummary, GpuContext};
use crate::labels::{frame_labels, frame_labels_with};
use crate::oracle::Oracle;
use crate::render::{FrameSpec, RenderedFrame, Renderer, object_id};
use crate::scene::Scene;
use crate::sim::{Field, SimError};

mod folder;

pub use folder::{DatasetLabels, FileDigest, FrameFiles, intact};
use folder::{IndexPace, check_same_scene, mismatch, read_labels};

/// Largest `--n`: frame names have six digits.
pub const MAX_FRAMES: u32 = 1_000_000;

/// Name of the index file in the output folder.
pub const INDEX_CSV: &str = "index.csv";
/// The scene a dataset folder was made with (TOML, at the dataset's size):
/// a later run into the folder continues it only with the same scene.
pub const SCENE_TOML: &str = "scene.toml";

/// Header of `index.csv`: frame index; focal length (mm); robot pose (mm, mm,
/// deg counter-clockwise from world +x); ball centre (mm); whether the ball's
/// and the goal-mouth centre's projections are visible (in frame, within the
/// rim, not hidden by the robot); the analytic ball-mask area (px); file names
/// relative to the folder.
pub const INDEX_HEADER: &str = "frame,focal_mm,robot_x_mm,robot_y_mm,robot_heading_deg,ball_x_mm,ball_y_mm,\
ball_visible,goal_visible,ball_mask_area_px,image,mask,labels,calib";

/// Options of `omnikeeper dataset`.
#[derive(Debug, Clone, clap::Args)]
pub struct DatasetArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Number of frames (frame indices 0..N).
    #[arg(long)]
    pub n: u32,
    /// Seed of the random starts and focal lengths; frame k depends only on (seed, k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing); complete frames already there are kept.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Frames rendered per GPU dispatch.
    #[arg(long, default_value_t = 8)]
    pub batch: u32,
}

/// What can go wrong building a dataset, beyond the modules' own errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// The scene's field admits no random start.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A complete frame's labels file cannot be read (one that reads but does
    /// not parse is damaged: the frame is rendered again).
    #[error("cannot read {path}: {reason}; make it readable or delete it to render the frame again")]
    Read { path: String, reason: String },
    /// A complete frame in the folder was made with other settings.
    #[error("{path} was made with {what}; write into another --out folder or delete the frame")]
    Mismatch { path: String, what: String },
    /// A frame could not be made or written; the complete ones are kept.
    #[error("{source}; {kept} of {total} frames are complete, {index}; rerun the same command to finish")]
    Failed { source: Box<AppError>, kept: u32, total: u32, index: String },
    /// The folder was made with another scene.
    #[error("{dir} was made with {what} ({scene_file}); write into another --out folder")]
    OtherScene { dir: String, what: String, scene_file: &'static str },
    /// A stale labels file of an incomplete frame cannot be removed.
    #[error("cannot remove the stale {path}: {source}")]
    Remove { path: String, source: std::io::Error },
    /// Stopped (Ctrl-C) between batches; the index lists the frames done.
    #[error("interrupted after {done} of {total} frames; rerun the same command to finish {dir}")]
    Interrupted { done: u32, total: u32, dir: String },
}

/// The random-number generator of frame `k` of a dataset with seed `seed`:
/// ChaCha seeded with `seed` and `k` (little-endian) and a fixed tag, so
/// distinct `(seed, k)` give independent streams.
pub fn frame_rng(seed: u64, k: u32) -> StdRng {
    let mut s = [0u8; 32];
    s[..8].copy_from_slice(&seed.to_le_bytes());
    s[8..16].copy_from_slice(&u64::from(k).to_le_bytes());
    s[16..].copy_from_slice(b"omni-keeper data");
    StdRng::from_seed(s)
}

/// Frame `k`: a docs/design.md §7 start ([`Field::reset`]), then a focal length uniform
/// in `[zoom_min, zoom_max]` (mm), then a noise seed, all from [`frame_rng`].
pub fn frame_spec(field: &Field, scene: &Scene, seed: u64, k: u32) -> Result<FrameSpec, SimError> {
    let mut rng = frame_rng(seed, k);
    let world = field.reset(&mut rng)?;
    let focal_mm = rng.random_range(scene.camera.zoom_min_mm..=scene.camera.zoom_max_mm);
    let noise_seed = rng.random::<u32>();
    Ok(FrameSpec { pose: world.robot, ball: [world.ball.x, world.ball.y], focal_mm, noise_seed })
}

/// One row of `index.csv` (columns in [`INDEX_HEADER`]). The numbers come
/// from the frame's spec, not from a parsed labels file (`serde_json`'s
/// default parser may be 1 ulp off), so a resumed run writes the same bytes
/// as an uninterrupted one; they print as in the labels (shortest round-trip
/// decimals of the same `f64`).
fn index_row(k: u32, spec: &FrameSpec, l: &DatasetLabels) -> String {
    let f = FrameFiles::recorded(k, l);
    format!(
        "{k},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        spec.focal_mm,
        spec.pose.x,
        spec.pose.y,
        spec.pose.heading.to_degrees(),
        spec.ball[0],
        spec.ball[1],
        l.labels.ball.visible,
        l.labels.goal.visible,
        l.labels.ball_mask.area_px,
        f.image,
        f.mask,
        f.labels,
        f.calib.unwrap_or_default()
    )
}

/// What `dataset` did.
#[derive(Debug)]
pub struct DatasetOutcome {
    pub adapter: AdapterSummary,
    /// Frames in the dataset (`--n`).
    pub frames: u32,
    /// Indices of the frames rendered by this run, ascending.
    pub rendered: Vec<u32>,
    /// Complete frames found and kept.
    pub skipped: u32,
    /// Frames found complete but damaged (a file changed since it was
    /// written, or labels that do not parse), rendered again; also in
    /// `rendered`.
    pub damaged: Vec<u32>,
    /// The index file.
    pub index: PathBuf,
}

impl DatasetArgs {
    /// The scene with this command's overrides applied, validated, and its
    /// field; checks `--n` and `--batch`. Needs no GPU.
    pub fn setup(&self) -> Result<(Scene, Field), AppError> {
        let scene = scene_with_camera(self.scene.as_deref(), &self.camera, None)?;
        if !(1..=MAX_FRAMES).contains(&self.n) {
            return Err(AppError::BadArgument(format!("--n {} must be in 1..={MAX_FRAMES}", self.n)));
        }
        if self.batch == 0 {
            return Err(AppError::BadArgument("--batch must be at least 1".into()));
        }
        let field = Field::new(&scene).map_err(DatasetError::from)?;
        Ok((scene, field))
    }

    /// Every frame's spec ([`frame_spec`] of frames `0..n`), for the scene and
    /// field of [`DatasetArgs::setup`].
    pub fn frame_specs(&self, field: &Field, scene: &Scene) -> Result<Vec<FrameSpec>, DatasetError> {
        Ok((0..self.n).map(|k| frame_spec(field, scene, self.seed, k)).collect::<Result<_, _>>()?)
    }
}

/// Writes frame `k`'s files, the labels last.
fn write_frame(
    dir: &Path,
    scene: &Scene,
    oracle: Option<&Oracle>,
    seed: u64,
    k: u32,
    spec: &FrameSpec,
    frame: &RenderedFrame,
) -> Result<DatasetLabels, AppError> {
    let format = crate::calib::dataset_format(scene);
    let files = FrameFiles::new(k, format.map(folder::calib_extension));
    let json = dir.join(&files.labels);
    // A labels file must never stand beside half-replaced images.
    match std::fs::remove_file(&json) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(DatasetError::Remove { path: json.display().to_string(), source: e }.into());
        }
        _ => {}
    }
    // The masks' moments from the closed-form oracle (the same pixels as the
    // ray-traced masks, at a fraction of the cost); ray traced where it
    // does not apply.
    let ball = nalgebra::Vector2::new(spec.ball[0], spec.ball[1]);
    let labels = match oracle.and_then(|o| o.moments(&spec.pose, ball, spec.focal_mm).ok()) {
        Some(masks) => frame_labels_with(scene, &spec.pose, spec.ball, spec.focal_mm, &masks)?,
        None => frame_labels(scene, &spec.pose, spec.ball, spec.focal_mm)?,
    };
    crate::io::save_png(&dir.join(&files.image), &frame.rgb)?;
    crate::io::save_png(&dir.join(&files.mask), &frame.ids)?;
    if let (Some(calib), Some(format)) = (&files.calib, format) {
        write_validated_calibration(scene, spec.focal_mm, format, &dir.join(calib), true)?;
    }
    // Digests of the files as they stand on disk (read back from the cache).
    let digests = files.data().into_iter().map(|name| {
        FileDigest::of(dir, name)
            .map_err(|source| crate::io::IoError::Write { path: dir.join(name).display().to_string(), source })
    });
    let digests = digests.collect::<Result<Vec<_>, _>>()?;
    let out = DatasetLabels {
        frame: k,
        seed,
        noise_seed: spec.noise_seed,
        supersampling: scene.camera.supersampling,
        noise_sigma: scene.camera.noise_sigma,
        image: files.image,
        mask: files.mask,
        calib: files.calib,
        object_ids: object_id::NAMES.iter().map(|s| s.to_string()).collect(),
        files: digests,
        labels,
    };
    crate::io::save_json(&json, &out)?;
    Ok(out)
}

/// Writes the files of frames `ks` (specs and frames alike ordered) on
/// `workers` threads, and returns each frame's index row, in order.
#[allow(clippy::too_many_arguments)]
fn write_batch(
    dir: &Path,
    scene: &Scene,
    oracle: Option<&Oracle>,
    seed: u64,
    ks: &[u32],
    specs: &[FrameSpec],
    frames: &[RenderedFrame],
    workers: usize,
) -> (Vec<(u32, String)>, Option<AppError>) {
    let per = ks.len().div_ceil(workers.max(1)).max(1);
    std::thread::scope(|sc| {
        let parts: Vec<_> = ks
            .chunks(per)
            .zip(specs.chunks(per))
            .zip(frames.chunks(per))
            .map(|((ks, specs), frames)| {
                sc.spawn(move || {
                    // Every frame is tried: one that fails does not lose the
                    // rows of those that stand.
                    let rows = ks.iter().zip(specs).zip(frames).map(|((&k, spec), frame)| {
                        let l = write_frame(dir, scene, oracle, seed, k, spec, frame)?;
                        Ok((k, index_row(k, spec, &l)))
                    });
                    rows.collect::<Vec<Result<_, AppError>>>()
                })
            })
            .collect();
        let (mut out, mut failed) = (Vec::with_capacity(ks.len()), None);
        for p in parts {
            for r in p.join().expect("dataset writer thread panicked") {
                match r {
                    Ok(row) => out.push(row),
                    Err(e) => {
                        failed.get_or_insert(e);
                    }
                }
            }
        }
        (out, failed)
    })
}

/// What a batch's writer gives back: the index row of each frame that
/// stands, the frames (to be rendered into again), and the first failure.
type Written = (Vec<(u32, String)>, Vec<RenderedFrame>, Option<AppError>);

/// Builds (or completes) the dataset `args` asks for in `args.out`. Complete
/// frames already there are checked against this run's settings and kept;
/// the rest are rendered `args.batch` at a time. `stop` is polled between
/// batches (set it from a Ctrl-C handler); `progress` shows a progress bar.
pub fn dataset(
    ctx: &GpuContext,
    args: &DatasetArgs,
    stop: &AtomicBool,
    progress: bool,
) -> Result<DatasetOutcome, AppError> {
    let (scene, field) = args.setup()?;
    let dir = args.out.as_path();
    crate::io::check_inputs_outside(args.scene.as_deref().map(|s| ("--scene", s)), dir)?;
    // One writer per folder: a second dataset would mix its frames in.
    let _lock = crate::io::create_locked_folder(dir)?;
    check_same_scene(dir, &scene)?;
    let specs = args.frame_specs(&field, &scene)?;

    let mut rows: Vec<Option<String>> = vec![None; args.n as usize];
    let (mut todo, mut damaged) = (Vec::new(), Vec::new());
    for (k, spec) in (0..args.n).zip(&specs) {
        let files = FrameFiles::new(k, crate::calib::dataset_format(&scene).map(folder::calib_extension));
        if !files.complete(dir) {
            files.unlink(dir)?;
            todo.push(k);
            continue;
        }
        let path = dir.join(&files.labels);
        let Some(l) = read_labels(&path)? else {
            damaged.push(k);
            todo.push(k);
            continue;
        };
        // Another run's frame is the user's data: refused, never replaced.
        if let Some(what) = mismatch(&l, k, args.seed, &scene, spec) {
            return Err(DatasetError::Mismatch { path: path.display().to_string(), what }.into());
        }
        if !intact(dir, k, &l) {
            damaged.push(k);
            todo.push(k);
            continue;
        }
        rows[k as usize] = Some(index_row(k, spec, &l));
    }
    let skipped = args.n - todo.len() as u32;

    let bar = if progress { indicatif::ProgressBar::new(args.n as u64) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("dataset [{bar:30}] {pos}/{len} frames ({elapsed} / ~{eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_position(skipped as u64);
    let mut pace = IndexPace::new();
    pace.write(dir, &rows, true)?;
    let mut rendered = Vec::with_capacity(todo.len());
    if !todo.is_empty() {
        let mut renderer = Renderer::new(ctx, &scene)?;
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
        let oracle = Oracle::new(&scene).ok();
        let (scene, seed, oracle) = (&scene, args.seed, oracle.as_ref());
        let mut stopped = false;
        // Batches render while the files of the ones before are encoded and
        // written on worker threads; a batch's rows enter the index, in
        // order, once its files stand. Up to four batches' writers in flight:
        // a writer's fsync now and then stalls for a journal commit, and
        // with only two in flight the renderer would wait for it.
        const IN_FLIGHT: usize = 4;
        let run = std::thread::scope(|sc| -> Result<(), AppError> {
            let mut writing = std::collections::VecDeque::new();
            // Frames back from the writers, rendered into again.
            let mut spare: Vec<Vec<RenderedFrame>> = Vec::new();
            let mut chunks = todo.chunks(args.batch as usize);
            // The first failure; after it no batch is rendered, and the
            // writers in flight are still waited for, so that every frame
            // they complete enters the index.
            let mut failed: Option<AppError> = None;
            loop {
                let next = match chunks.next() {
                    _ if failed.is_some() => None,
                    Some(_) if stop.load(Ordering::Relaxed) => {
                        stopped = true;
                        None
                    }
                    Some(chunk) => {
                        let batch: Vec<FrameSpec> = chunk.iter().map(|&k| specs[k as usize]).collect();
                        let mut frames = spare.pop().unwrap_or_default();
                        match renderer.render_into(&batch, &mut frames) {
                            Ok(()) => Some((chunk, batch, frames)),
                            Err(e) => {
                                failed = Some(e.into());
                                None
                            }
                        }
                    }
                    None => None,
                };
                let keep = if next.is_some() { IN_FLIGHT - 1 } else { 0 };
                while writing.len() > keep {
                    let h: std::thread::ScopedJoinHandle<'_, Written> =
                        writing.pop_front().expect("a writer in flight");
                    let (done, frames, err) = h.join().expect("dataset writer thread panicked");
                    spare.push(frames);
                    for (k, row) in done {
                        rows[k as usize] = Some(row);
                        rendered.push(k);
                        bar.inc(1);
                    }
                    if let Some(e) = err {
                        failed.get_or_insert(e);
                    }
                    if let Err(e) = pace.write(dir, &rows, false) {
                        failed.get_or_insert(e);
                    }
                }
                let Some((chunk, batch, frames)) = next else {
                    return failed.map_or(Ok(()), Err);
                };
                writing.push_back(sc.spawn(move || {
                    let (done, err) = write_batch(dir, scene, oracle, seed, chunk, &batch, &frames, workers);
                    (done, frames, err)
                }));
            }
        });
        // The index of every frame that stands, however the run ended (a
        // failed run's error comes first; its index is written if it can be).
        let index = pace.write(dir, &rows, true);
        if let Err(e) = run {
            bar.finish_and_clear();
            let kept = rows.iter().flatten().count() as u32;
            let listed = if index.is_ok() { "listed in" } else { "but could not be listed in" };
            return Err(DatasetError::Failed {
                source: Box::new(e),
                kept,
                total: args.n,
                index: format!("{listed} {}", dir.join(INDEX_CSV).display()),
            }
            .into());
        }
        index?;
        if stopped {
            bar.finish_and_clear();
            let done = skipped + rendered.len() as u32;
            let dir = dir.display().to_string();
            return Err(DatasetError::Interrupted { done, total: args.n, dir }.into());
        }
    }
    bar.finish_and_clear();
    let index = dir.join(INDEX_CSV);
    Ok(DatasetOutcome { adapter: ctx.summary(), frames: args.n, rendered, skipped, damaged, index })
}
