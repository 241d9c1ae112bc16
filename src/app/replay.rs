//! `omnikeeper replay`: one trial run greedily on a Q-table, written out as
//! side-by-side frames (the omni image the policy saw | a top-down view of the
//! half field), an animated GIF of them and the trajectory as CSV.
//!
//! The trial starts from `StdRng::seed_from_u64(seed)` passed to
//! [`VecEnv::reset`], the same start distribution as training (docs/design.md §7). Each
//! frame the environment observes (renders at the observation size, or
//! projects in oracle mode), the state is quantized and the greedy action
//! applied by the crate's one episode loop ([`crate::episode`]), as in
//! [`crate::train::evaluate`]. The omni panel is
//! rendered again, from the same world and focal length, at the replay size
//! with 2 × 2 supersampling, so it can be looked at.
//!
//! Output folder: `frame_NNNN.png` (one per decision), `replay.gif`,
//! `trajectory.csv`. Every file is encoded in memory and written with
//! [`crate::io::write_atomic`]; frame files of an earlier, longer replay in the
//! same folder are removed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::RgbImage;
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::app::args::named;
use crate::app::{AppError, load_scene, parse_size};
use crate::env::{ObsMode, VecEnv};
use crate::episode::{EpisodeRunner, Episodes, Next};
use crate::geometry::Pose;
use crate::gpu::{AdapterSummary, GpuContext};
use crate::learn::{Learner, N_ACTIONS, Percept, QLearner, load_q, restore_learner};
use crate::plot::{MIN_TOPDOWN_HEIGHT, TopDown, compose, fonts_available};
use crate::render::{FrameSpec, Renderer};
use crate::scene::Scene;
use crate::servo::Attention;
use crate::sim::{Action, Field, Outcome, Step};
use crate::train::TrainConfig;
use crate::train::folder::{RUN_JSON, RunInfo};

/// Supersamples per axis of the omni panel.
pub const VIEW_SPP: u32 = 2;
/// Replays longer than this many frames put every 2nd frame into the GIF.
pub const GIF_MAX_FULL_FRAMES: usize = 150;
/// File names in the output folder.
pub const GIF_FILE: &str = "replay.gif";
pub const CSV_FILE: &str = "trajectory.csv";

/// What can go wrong in a replay beyond the module errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The Q-table's state count does not fit the state space of the chosen
    /// attention setting.
    #[error(
        "Q-table {path} has {found} states × {actions} actions, but attention {attention} needs {expected} states \
         × {N_ACTIONS} actions{hint}"
    )]
    StateCount { path: String, found: usize, actions: usize, expected: usize, attention: &'static str, hint: String },
    /// The GIF could not be encoded.
    #[error("cannot encode {path}: {source}")]
    Gif { path: String, source: image::ImageError },
    /// The output folder could not be created or cleaned.
    #[error("output folder {path}: {source}")]
    Folder { path: String, source: std::io::Error },
}

/// Options of `omnikeeper replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// Q-table to run greedily (`qtable.bin` of a paper-learner run).
    #[arg(long, required_unless_present = "run", conflicts_with = "run")]
    pub qtable: Option<PathBuf>,
    /// Run folder whose learner (any `--learner`) to run greedily, from its
    /// `checkpoint.bin`; attention, observation mode and size default to the run's.
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Seed of the trial's start (`StdRng::seed_from_u64(seed)`, as in training).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing): frame_NNNN.png, replay.gif, trajectory.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Size WxH of the omni panel (px), rendered with 2×2 supersampling.
    #[arg(long, value_parser = parse_size, default_value = "320x240")]
    pub size: (u32, u32),
    /// Attention control; defaults to what the Q-table was trained with.
    #[arg(long, value_parser = named(&Attention::ALL, Attention::name))]
    pub attention: Option<Attention>,
    /// Where the policy's features come from; defaults to the run's mode
    /// (`run.json` beside the Q-table), else `image`.
    #[arg(long, value_parser = crate::app::args::named(&ObsMode::ALL, ObsMode::name))]
    pub obs: Option<ObsMode>,
    /// Image size WxH the policy observes at (px); defaults to the run's
    /// (`run.json` beside the Q-table), else the training default.
    #[arg(long, value_parser = parse_size)]
    pub obs_size: Option<(u32, u32)>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

/// The validated settings of a replay (needs no GPU).
pub struct ReplaySetup {
    /// Scene at the observation size, 1 sample per pixel (as training).
    pub obs_scene: Scene,
    /// Scene at the replay size, [`VIEW_SPP`] samples per axis.
    pub view_scene: Scene,
    /// The policy, run greedily.
    pub learner: Box<dyn Learner>,
    pub attention: bool,
    pub obs: ObsMode,
}

impl ReplayArgs {
    /// Loads the scene and the policy (a Q-table or a run's learner) and
    /// checks that they fit together.
    /// No input inside `--out`, and an earlier replay there (the user's) kept
    /// unless `--force`.
    fn check_files(&self) -> Result<(), AppError> {
        let checkpoint = self.run.as_ref().map(|r| r.join(crate::train::folder::CHECKPOINT_FILE));
        let inputs = [
            ("--scene", self.scene.as_deref()),
            ("--qtable", self.qtable.as_deref()),
            ("--run", checkpoint.as_deref()),
        ];
        crate::io::check_inputs_outside(inputs.into_iter().filter_map(|(f, p)| Some((f, p?))), &self.out)?;
        let ours = |n: &str| n == CSV_FILE || n == GIF_FILE || frame_index(n).is_some();
        Ok(crate::io::check_folder_outputs(&self.out, ours, self.force)?)
    }

    pub fn setup(&self) -> Result<ReplaySetup, AppError> {
        self.check_files()?;
        let base = load_scene(self.scene.as_deref())?;
        let scenes = |obs_size: (u32, u32)| -> Result<(Scene, Scene), AppError> {
            let mut obs_scene = base.resized(obs_size.0, obs_size.1)?;
            obs_scene.camera.supersampling = 1;
            obs_scene.validate()?;
            let mut view_scene = base.resized(self.size.0, self.size.1)?;
            view_scene.camera.supersampling = VIEW_SPP;
            view_scene.validate()?;
            Ok((obs_scene, view_scene))
        };
        let Some(qtable) = &self.qtable else {
            let dir =
                self.run.as_ref().ok_or_else(|| AppError::BadArgument("replay needs --qtable or --run".into()))?;
            let saved = crate::app::train::read_finished_run(dir)?;
            let trained = saved.settings.attention;
            let attention = self.attention.map_or(trained, Attention::is_on);
            if attention != trained {
                return Err(AppError::BadArgument(format!(
                    "--attention {}: the run's learner was trained with attention {}",
                    on_off(attention),
                    on_off(trained)
                )));
            }
            let obs = self.obs.unwrap_or(saved.settings.obs);
            let (obs_scene, view_scene) = scenes(self.obs_size.unwrap_or(saved.settings.size))?;
            let learner = restore_learner(&saved.learner, &obs_scene)?;
            return Ok(ReplaySetup { obs_scene, view_scene, learner, attention, obs });
        };
        let (table, meta) = load_q(qtable)?;
        let run = qtable
            .parent()
            .map(|d| d.join(RUN_JSON))
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|t| serde_json::from_str::<RunInfo>(&t).ok());
        let attention = self.attention.map_or(meta.attention, Attention::is_on);
        let obs = self.obs.or(run.as_ref().map(|r| r.obs)).unwrap_or(ObsMode::Image);
        let (obs_scene, view_scene) =
            scenes(self.obs_size.or(run.as_ref().map(|r| r.size)).unwrap_or(TrainConfig::default().size))?;
        let expected = obs_scene.state.num_states(attention);
        if table.n_states != expected || table.n_actions != N_ACTIONS {
            let other = obs_scene.state.num_states(!attention);
            let hint = if table.n_states == other {
                format!(
                    " (it fits attention {}: pass --attention {0} or a table trained with attention {})",
                    on_off(!attention),
                    on_off(attention)
                )
            } else {
                String::new()
            };
            return Err(ReplayError::StateCount {
                path: qtable.display().to_string(),
                found: table.n_states,
                actions: table.n_actions,
                expected,
                attention: on_off(attention),
                hint,
            }
            .into());
        }
        let learner = Box::new(QLearner::with_table(table, meta.config));
        Ok(ReplaySetup { obs_scene, view_scene, learner, attention, obs })
    }
}

fn on_off(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

/// One decision of the replay (a row of `trajectory.csv`): the world the
/// frame was taken in, what the policy did, and how the trial stood after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayRow {
    /// Frame index, from 0.
    pub frame: u32,
    /// Time of the frame (s).
    pub t_s: f64,
    /// Robot pose at the frame (mm, mm, rad).
    pub robot: Pose,
    /// Ball centre at the frame (mm).
    pub ball: [f64; 2],
    /// Focal length the frame was seen with (mm).
    pub focal_mm: f64,
    /// Quantized state.
    pub state: usize,
    /// Greedy action index (0..9, [`Action::from_index`]).
    pub action: usize,
    /// How the trial stood after the action's step.
    pub outcome: Outcome,
}

/// What `replay` produced.
#[derive(Debug, Clone)]
pub struct ReplayOutcome {
    pub adapter: AdapterSummary,
    pub rows: Vec<ReplayRow>,
    /// The trial's end.
    pub outcome: Outcome,
    /// Simulated time from the start to the end of the trial (s).
    pub duration_s: f64,
    /// Frames in the GIF (all, or every 2nd of a long replay).
    pub gif_frames: usize,
    /// Files written: the frames, the GIF and the CSV.
    pub files: usize,
    pub gif: PathBuf,
    pub csv: PathBuf,
}

/// File name of frame `k`.
pub fn frame_file(k: usize) -> String {
    format!("frame_{k:04}.png")
}

/// The frame index of a `frame_NNNN.png` name (four digits or more).
pub(crate) fn frame_index(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("frame_")?.strip_suffix(".png")?;
    (digits.len() >= 4 && digits.bytes().all(|b| b.is_ascii_digit())).then(|| digits.parse().ok())?
}

/// Runs the trial and writes the frames, `replay.gif` and `trajectory.csv`
/// into `args.out`.
pub fn replay(ctx: &GpuContext, args: &ReplayArgs) -> Result<ReplayOutcome, AppError> {
    let setup = args.setup()?;
    let _lock = crate::io::create_locked_folder(&args.out)?;
    let field = Field::new(&setup.view_scene).map_err(crate::env::EnvError::from)?;
    let mut env = VecEnv::new(Some(ctx), &setup.obs_scene, setup.obs, setup.attention, 1)?;
    env.reset(0, &mut StdRng::seed_from_u64(args.seed))?;
    let mut runner = EpisodeRunner::new(&env)?;
    let mut trial = Trial {
        learner: &*setup.learner,
        renderer: Renderer::new(ctx, &setup.view_scene)?,
        topdown: TopDown::new(&setup.view_scene, args.size.1.max(MIN_TOPDOWN_HEIGHT)),
        text: fonts_available(),
        obs: setup.obs,
        out: &args.out,
        dt: field.dt,
        pending: None,
        rows: Vec::new(),
        robot_path: Vec::new(),
        ball_path: Vec::new(),
        frames: Vec::new(),
    };
    while runner.any_active() {
        runner.round(&mut env, &mut trial)?;
    }
    let Trial { rows, frames, .. } = trial;
    let n = rows.len();
    let stride = if n > GIF_MAX_FULL_FRAMES { 2 } else { 1 };
    let gif_path = args.out.join(GIF_FILE);
    let gif_frames = write_gif(&gif_path, &frames, stride, field.dt)?;
    let csv = args.out.join(CSV_FILE);
    crate::io::write_atomic(&csv, trajectory_csv(&rows).as_bytes())?;
    remove_stale_frames(&args.out, n)
        .map_err(|source| ReplayError::Folder { path: args.out.display().to_string(), source })?;
    Ok(ReplayOutcome {
        adapter: ctx.summary(),
        outcome: rows.last().map_or(Outcome::Running, |r| r.outcome),
        duration_s: n as f64 * field.dt,
        rows,
        gif_frames,
        files: n + 2,
        gif: gif_path,
        csv,
    })
}

/// The hooks of [`replay`]: greedy actions, and after each step the row,
/// the side-by-side frame and its file.
struct Trial<'a> {
    learner: &'a dyn Learner,
    renderer: Renderer,
    topdown: TopDown,
    text: bool,
    obs: ObsMode,
    out: &'a Path,
    /// Time step (s).
    dt: f64,
    /// The row of the decision being stepped, without its outcome.
    pending: Option<ReplayRow>,
    rows: Vec<ReplayRow>,
    robot_path: Vec<Pose>,
    ball_path: Vec<[f64; 2]>,
    /// The composed frames, for the GIF once its stride is known.
    frames: Vec<RgbImage>,
}

impl Episodes for Trial<'_> {
    type Error = AppError;

    fn act(&mut self, env: &VecEnv, i: usize, frame: &Percept) -> usize {
        let world = env.world(i);
        let state = frame.state;
        let action = self.learner.greedy_in(i, frame);
        self.pending = Some(ReplayRow {
            frame: self.rows.len() as u32,
            t_s: world.time_s(self.dt),
            robot: world.robot,
            ball: [world.ball.x, world.ball.y],
            focal_mm: frame.focal_mm,
            state,
            action,
            outcome: Outcome::Running,
        });
        action
    }

    fn stepped(&mut self, _: &mut VecEnv, _: usize, step: &Step) -> Result<Next, AppError> {
        let row = ReplayRow { outcome: step.outcome, ..self.pending.take().expect("act comes before stepped") };
        self.robot_path.push(row.robot);
        self.ball_path.push(row.ball);
        let omni = self.renderer.render_one(&FrameSpec {
            pose: row.robot,
            ball: row.ball,
            focal_mm: row.focal_mm,
            noise_seed: row.frame,
        })?;
        let map = self.topdown.draw(&self.robot_path, &self.ball_path, self.text)?;
        let caption = self.text.then(|| caption(&row, self.obs));
        let img = compose(&omni.rgb, &map, caption.as_deref())?;
        crate::io::save_png(&self.out.join(frame_file(row.frame as usize)), &img)?;
        self.frames.push(img);
        self.rows.push(row);
        Ok(if step.outcome.is_terminal() { Next::Retire } else { Next::Continue })
    }
}

/// The caption line of a frame.
fn caption(r: &ReplayRow, obs: ObsMode) -> String {
    let mut s = format!(
        "frame {}  t = {:.2} s  f = {:.1} mm  ({obs} obs)  state {}  action {}: {}",
        r.frame,
        r.t_s,
        r.focal_mm,
        r.state,
        r.action,
        Action::name_of(r.action)
    );
    if r.outcome.is_terminal() {
        let _ = write!(s, "  -> {}", r.outcome.name());
    }
    s
}

/// `trajectory.csv`: one row per frame.
pub fn trajectory_csv(rows: &[ReplayRow]) -> String {
    let mut s = String::from(
        "frame,t_s,robot_x_mm,robot_y_mm,heading_deg,ball_x_mm,ball_y_mm,focal_mm,action,outcome,state,action_name\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.4},{:.1},{:.1},{:.2},{:.1},{:.1},{:.3},{},{},{},{}",
            r.frame,
            r.t_s,
            r.robot.x,
            r.robot.y,
            r.robot.heading.to_degrees(),
            r.ball[0],
            r.ball[1],
            r.focal_mm,
            r.action,
            r.outcome.name(),
            r.state,
            Action::name_of(r.action).replace(", ", " / ")
        );
    }
    s
}

/// Encodes every `stride`-th frame into an animated GIF in memory (delay
/// `stride · dt` s, looping) and writes it atomically; returns the frame count.
fn write_gif(path: &Path, frames: &[RgbImage], stride: usize, dt: f64) -> Result<usize, AppError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let gif_err = |source| ReplayError::Gif { path: path.display().to_string(), source };
    let delay = image::Delay::from_saturating_duration(std::time::Duration::from_secs_f64(dt * stride as f64));
    let (mut bytes, mut count) = (Vec::new(), 0);
    {
        // Speed 10 of 1..=30: NeuQuant colour quantisation, fast enough for a
        // few hundred frames on a CPU and without visible banding on flat colour.
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite).map_err(gif_err)?;
        for frame in frames.iter().step_by(stride.max(1)) {
            let rgba = image::DynamicImage::ImageRgb8(frame.clone()).into_rgba8();
            enc.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay)).map_err(gif_err)?;
            count += 1;
        }
    }
    crate::io::write_atomic(path, &bytes)?;
    Ok(count)
}

/// Removes `frame_NNNN.png` files with `NNNN ≥ n` (left by a longer replay).
pub(crate) fn remove_stale_frames(dir: &Path, n: usize) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        if let Some(k) = e.file_name().to_str().and_then(frame_index)
            && k >= n
            && e.file_type()?.is_file()
        {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}
