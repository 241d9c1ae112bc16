//! `omnikeeper bench`: the speed figures of README, measured in one run on
//! whatever adapter is found. Each figure is the median of `repeats` timed
//! runs after one warm-up.

use std::time::Instant;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::app::{AppError, load_scene};
use crate::env::{ObsMode, VecEnv};
use crate::episode::{EpisodeRunner, Episodes, Next};
use crate::geometry::Pose;
use crate::gpu::{AdapterSummary, GpuContext};
use crate::learn::{Percept, QLearner};
use crate::perception::{PerceptionConfig, Segmenter};
use crate::render::{FrameSpec, Renderer};
use crate::scene::Scene;
use crate::sim::Step;

/// Options of `omnikeeper bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
    /// Shorter runs (CI): fewer frames per measurement, B up to 256.
    #[arg(long)]
    pub quick: bool,
    /// Timed repeats per figure (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Only the oracle-mode figures (no rendering).
    #[arg(long)]
    pub oracle_only: bool,
}

/// Most timed repeats per figure (`--repeats`): a median of a thousand is
/// as steady as a measurement gets, and each repeat costs seconds.
pub const MAX_REPEATS: usize = 1000;

impl BenchArgs {
    /// Refuses settings out of range before an adapter is looked for.
    pub fn check(&self) -> Result<(), AppError> {
        if !(1..=MAX_REPEATS).contains(&self.repeats) {
            return Err(AppError::BadArgument(format!("--repeats {} outside 1..={MAX_REPEATS}", self.repeats)));
        }
        Ok(())
    }
}

/// One measured figure.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Figure {
    pub name: String,
    pub value: f64,
    pub unit: &'static str,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Median over `repeats` runs of `work` (which returns how many units it did)
/// of units per second; one untimed warm-up first.
fn rate(repeats: usize, mut work: impl FnMut() -> Result<u64, AppError>) -> Result<f64, AppError> {
    work()?;
    let mut v = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let n = work()?;
        v.push(n as f64 / t.elapsed().as_secs_f64());
    }
    Ok(median(v))
}

fn frames(scene: &Scene, n: usize) -> Vec<FrameSpec> {
    let field = crate::sim::Field::new(scene).expect("default scene is valid");
    let mut rng = StdRng::seed_from_u64(1);
    (0..n)
        .map(|k| {
            let w = field.reset(&mut rng).expect("start found");
            FrameSpec {
                pose: w.robot,
                ball: [w.ball.x, w.ball.y],
                focal_mm: rng.random_range(8.0..16.0),
                noise_seed: k as u32,
            }
        })
        .collect()
}

/// Frames per second of `per_run` moments dispatches of `batch`, timed once.
fn moments_fps(r: &mut Renderer, batch: &[FrameSpec], per_run: usize) -> Result<f64, AppError> {
    let t = Instant::now();
    for _ in 0..per_run {
        r.render_moments(batch)?;
    }
    Ok((per_run * batch.len()) as f64 / t.elapsed().as_secs_f64())
}

/// Environment speed with B environments, medians over the repeats.
struct EnvRate {
    /// Steps per second: render + perception + quantize + ε-greedy Q-update
    /// + simulation step.
    steps_per_s: f64,
    /// Image mode: frames per second of rendering with the GPU features
    /// alone, replaying the very frames the timed run rendered (same poses,
    /// zoom and batches), timed right after it.
    replay_fps: Option<f64>,
    /// Median over the repeats of steps/s ÷ replay frames/s, each pair
    /// measured back to back, so load changes between figures cancel.
    ratio: Option<f64>,
}

/// Times `frames_per_run` observe/step rounds of a `VecEnv` in `mode`.
fn env_steps(
    ctx: Option<&GpuContext>,
    scene: &Scene,
    mode: ObsMode,
    b: usize,
    frames_per_run: usize,
    repeats: usize,
) -> Result<EnvRate, AppError> {
    let mut env = VecEnv::new(ctx, scene, mode, true, b)?;
    let mut replay = match (ctx, mode) {
        (Some(ctx), ObsMode::Image) => Some(Renderer::new(ctx, scene)?),
        _ => None,
    };
    let mut runner = EpisodeRunner::new(&env)?;
    let mut hooks = Learning {
        agent: QLearner::new(runner.quantizer().num_states(), scene.learning.clone())?,
        rng: StdRng::seed_from_u64(2),
        rendered: Some(Vec::with_capacity(frames_per_run)),
    };
    hooks.agent.set_slots(b);
    for i in 0..b {
        env.reset(i, &mut hooks.rng)?;
    }
    let mut run = |hooks: &mut Learning| -> Result<(), AppError> {
        hooks.rendered.as_mut().expect("kept").clear();
        for _ in 0..frames_per_run {
            runner.round(&mut env, hooks)?;
        }
        Ok(())
    };
    run(&mut hooks)?; // warm-up
    let (mut steps, mut fps, mut ratios) = (vec![], vec![], vec![]);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        run(&mut hooks)?;
        let rate = (frames_per_run * b) as f64 / t.elapsed().as_secs_f64();
        steps.push(rate);
        if let Some(r) = replay.as_mut() {
            let t = Instant::now();
            for batch in hooks.rendered.iter().flatten() {
                r.render_moments(batch)?;
            }
            let replay_rate = (frames_per_run * b) as f64 / t.elapsed().as_secs_f64();
            fps.push(replay_rate);
            ratios.push(rate / replay_rate);
        }
    }
    let some_median = |v: Vec<f64>| (!v.is_empty()).then(|| median(v));
    Ok(EnvRate { steps_per_s: median(steps), replay_fps: some_median(fps), ratio: some_median(ratios) })
}

/// The hooks of the environment-step figure: ε-greedy (ε = 0.1) actions and
/// Q-updates, as in training, and the frames each round rendered.
struct Learning {
    agent: QLearner,
    rng: StdRng,
    /// The frame specs of each round of the current run, to render again
    /// alone (`None`: not kept, as in oracle mode).
    rendered: Option<Vec<Vec<FrameSpec>>>,
}

impl Episodes for Learning {
    type Error = AppError;

    fn act(&mut self, env: &VecEnv, i: usize, frame: &Percept) -> usize {
        if let (0, Some(rendered)) = (i, self.rendered.as_mut()) {
            // The round's observation has just rendered these.
            rendered.push(env.last_frames().to_vec());
        }
        self.agent.act_in(i, frame.state, 0.1, &mut self.rng)
    }

    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, AppError> {
        let done = step.outcome.is_terminal();
        self.agent.observe_in(i, step.reward, done);
        if done {
            env.reset(i, &mut self.rng)?;
        }
        Ok(Next::Continue)
    }
}

/// The oracle figures' set-up: `base` at 160×120, one sample per pixel
/// (the training set-up).
pub fn oracle_scene(base: &Scene) -> Result<Scene, AppError> {
    let mut small = base.resized(160, 120)?;
    small.camera.supersampling = 1;
    Ok(small)
}

/// `steps` oracle-mode steps of one environment (B = 1) on the light step
/// path: features, quantizer, ε-greedy Q-update and simulation step, no
/// allocation per step. Returns `steps`.
pub fn oracle_run(scene: &Scene, mode: ObsMode, attention: bool, steps: u64, seed: u64) -> Result<u64, AppError> {
    let mut env = VecEnv::new(None, scene, mode, attention, 1)?;
    let mut runner = EpisodeRunner::new(&env)?;
    let mut hooks = Learning {
        agent: QLearner::new(runner.quantizer().num_states(), scene.learning.clone())?,
        rng: StdRng::seed_from_u64(seed),
        rendered: None,
    };
    hooks.agent.set_slots(1);
    env.reset(0, &mut hooks.rng)?;
    for _ in 0..steps {
        runner.round(&mut env, &mut hooks)?;
    }
    Ok(steps)
}

/// Oracle-mode steps/s: `threads` independent B = 1 runs of `steps` steps
/// each, side by side; total steps over the wall time.
fn oracle_rate(
    scene: &Scene,
    mode: ObsMode,
    attention: bool,
    steps: u64,
    threads: usize,
    repeats: usize,
) -> Result<f64, AppError> {
    rate(repeats, || {
        std::thread::scope(|sc| {
            let runs: Vec<_> = (0..threads)
                .map(|t| sc.spawn(move || oracle_run(scene, mode, attention, steps, 3 + t as u64)))
                .collect();
            runs.into_iter().map(|r| r.join().expect("oracle bench thread")).sum()
        })
    })
}

/// The oracle-mode figures (160×120 at 1 sample per pixel, the training
/// set-up): closed form on one thread and on every core, the mask oracle on
/// one thread; attention off and on.
pub fn oracle_figures(
    base: &Scene,
    quick: bool,
    repeats: usize,
    mut report: impl FnMut(String, f64, &'static str),
) -> Result<(), AppError> {
    let small = oracle_scene(base)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let steps = if quick { 20_000 } else { 200_000 };
    for attention in [false, true] {
        let on = if attention { "on" } else { "off" };
        let r = oracle_rate(&small, ObsMode::Oracle, attention, steps, 1, repeats)?;
        report(format!("oracle-mode env steps/s, B = 1, 1 thread, attention {on}"), r, "steps/s");
        let r = oracle_rate(&small, ObsMode::Oracle, attention, steps, cores, repeats)?;
        report(format!("oracle-mode env steps/s, B = 1, {cores} threads, attention {on}"), r, "steps/s");
        let r = oracle_rate(&small, ObsMode::OracleMask, attention, steps / 50, 1, repeats)?;
        report(format!("oracle-mask env steps/s, B = 1, 1 thread, attention {on}"), r, "steps/s");
    }
    Ok(())
}

/// What a run folder's checkpoints cost: an oracle-mode run of `trials`
/// trials evaluated after every trial (on one start, so that the curve and
/// the checkpoint grow as fast as they can), into a folder and bare (no
/// folder, no checkpoint), timed in alternation; the median ratio of their
/// times is the folder's overhead.
pub fn checkpoint_figures(
    scene: Option<&std::path::Path>,
    quick: bool,
    repeats: usize,
    mut report: impl FnMut(String, f64, &'static str),
) -> Result<(), AppError> {
    use crate::train::folder::{Existing, train_in_folder};
    use crate::train::{Silent, TrainConfig, train};
    let trials = if quick { 500 } else { 2000 };
    let config = TrainConfig {
        obs: ObsMode::Oracle,
        trials,
        eval_every: 1,
        eval_trials: 1,
        envs: 1,
        scene: scene.map(Into::into),
        ..TrainConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("omnikeeper-bench-run-{}", std::process::id()));
    let stop = std::sync::atomic::AtomicBool::new(false);
    let folder = || -> Result<f64, AppError> {
        let t = Instant::now();
        train_in_folder(None, &config, &dir, Existing::Replace, &stop, false)?;
        Ok(t.elapsed().as_secs_f64())
    };
    let bare = || -> Result<f64, AppError> {
        let t = Instant::now();
        let (scene, opts) = (config.load_scene()?, config.options()?);
        let mut env = VecEnv::new(None, &scene, config.obs, false, 1)?;
        let mut eval_env = VecEnv::new(None, &scene, config.obs, false, 1)?;
        let learner = crate::learn::new_learner(config.learner, scene.state.num_states(false), &scene)?;
        train(&mut env, &mut eval_env, &opts, learner, None, &mut Silent)?;
        Ok(t.elapsed().as_secs_f64())
    };
    let measured = (|| {
        folder()?;
        let (mut with, mut without, mut ratios) = (vec![], vec![], vec![]);
        for _ in 0..repeats {
            let (a, b) = (folder()?, bare()?);
            with.push(trials as f64 / a);
            without.push(trials as f64 / b);
            ratios.push(a / b);
        }
        Ok::<_, AppError>((median(with), median(without), median(ratios)))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    let (with, without, ratio) = measured?;
    report(format!("train, oracle, {trials} trials, eval every trial, run folder (trials/s)"), with, "trials/s");
    report("  the same bare, no folder or checkpoint (trials/s)".into(), without, "trials/s");
    report("  run folder ÷ bare time (median of paired runs)".into(), ratio, "ratio");
    Ok(())
}

/// What `bench` measured, on which adapter; its `Display` is the table.
#[derive(Debug, Clone)]
pub struct BenchReport {
    pub adapter: AdapterSummary,
    pub figures: Vec<Figure>,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "adapter: {}", self.adapter)?;
        for Figure { name, value, unit } in &self.figures {
            let digits = if *unit == "ratio" { 2 } else { 1 };
            write!(f, "\n{name:<58} {value:>12.digits$} {unit}")?;
        }
        Ok(())
    }
}

/// Measures everything; the caller prints the [`BenchReport`].
pub fn bench(ctx: &GpuContext, args: &BenchArgs) -> Result<BenchReport, AppError> {
    args.check()?;
    let base = load_scene(args.scene.as_deref())?;
    let reps = args.repeats;
    let mut out = Vec::new();
    let mut report = |name: String, value: f64, unit: &'static str| out.push(Figure { name, value, unit });
    if args.oracle_only {
        oracle_figures(&base, args.quick, reps, &mut report)?;
        checkpoint_figures(args.scene.as_deref(), args.quick, reps, &mut report)?;
        return Ok(BenchReport { adapter: ctx.summary(), figures: out });
    }
    let work = if args.quick { 1 } else { 4 };

    // Render alone, frames read back: 640×480 at 2×2, 160×120 at 1.
    let mut big = base.clone();
    big.camera.supersampling = 2;
    let mut r = Renderer::new(ctx, &big)?;
    let spec = frames(&big, 1)[0];
    let fps = rate(reps, || {
        for _ in 0..2 * work {
            r.render_one(&spec)?;
        }
        Ok(2 * work as u64)
    })?;
    report("render 640x480 2x2, read back (frames/s)".into(), fps, "fps");
    report("  samples/s (4 per pixel, holder pixels included)".into(), fps * 640.0 * 480.0 * 4.0 / 1e6, "M/s");
    // The whole `dataset` command beside it: render, labels, PNGs, files.
    let dir = std::env::temp_dir().join(format!("omnikeeper-bench-dataset-{}", std::process::id()));
    let n = if args.quick { 24 } else { 100 };
    let ds = crate::app::DatasetArgs {
        scene: args.scene.clone(),
        n,
        seed: 1,
        out: dir.clone(),
        camera: crate::app::args::CameraArgs::default(),
        batch: 8,
    };
    let ds_fps = rate(reps, || {
        let _ = std::fs::remove_dir_all(&dir); // every run writes every frame
        crate::app::dataset(ctx, &ds, &std::sync::atomic::AtomicBool::new(false), false)?;
        Ok(n as u64)
    });
    let _ = std::fs::remove_dir_all(&dir);
    report(format!("dataset 640x480 2x2, {n} frames, whole command (frames/s)"), ds_fps?, "fps");
    // The renderer alone on that command's very frames (its seed, its
    // batches, read back into frames handed back): the pace it is held to.
    {
        let (scene, field) = ds.setup()?;
        let specs = ds.frame_specs(&field, &scene)?;
        let mut rd = Renderer::new(ctx, &scene)?;
        let mut frames = Vec::new();
        let fps = rate(reps, || {
            for batch in specs.chunks(ds.batch as usize) {
                rd.render_into(batch, &mut frames)?;
            }
            Ok(n as u64)
        })?;
        report("  its frames rendered alone, B = 8, read back (frames/s)".into(), fps, "fps");
    }
    let mut small = base.resized(160, 120)?;
    small.camera.supersampling = 1;
    r.set_scene(&small)?;
    let fps = rate(reps, || {
        for _ in 0..20 * work {
            r.render_one(&spec)?;
        }
        Ok(20 * work as u64)
    })?;
    report("render 160x120 1x1, read back (frames/s)".into(), fps, "fps");

    // Render alone with the GPU perception (no frame read back), per batch size.
    let sizes: &[usize] = if args.quick { &[1, 16, 256] } else { &[1, 16, 256, 1024] };
    let mut render_alone = Vec::new();
    for &b in sizes {
        let batch = frames(&small, b);
        let per_run = (2048 * work / b).max(2);
        let fps = rate(reps, || {
            for _ in 0..per_run {
                r.render_moments(&batch)?;
            }
            Ok((per_run * b) as u64)
        })?;
        report(format!("render + GPU features 160x120, B = {b} (frames/s)"), fps, "fps");
        render_alone.push((b, fps));
    }
    // What shadows (ball, robot and the goal's faces) cost the training
    // loop: B = 256 with them on (the default) and off, timed in alternation
    // so that load changes cancel in the ratio.
    {
        let mut unshaded = small.clone();
        unshaded.light.shadows = !small.light.shadows;
        let mut other = Renderer::new(ctx, &unshaded)?;
        let batch = frames(&small, 256);
        let per_run = (8 * work).max(2);
        let time = |r: &mut Renderer| -> Result<f64, AppError> {
            let t = Instant::now();
            for _ in 0..per_run {
                r.render_moments(&batch)?;
            }
            Ok((per_run * 256) as f64 / t.elapsed().as_secs_f64())
        };
        time(&mut other)?;
        let (mut with, mut without, mut ratios) = (vec![], vec![], vec![]);
        for _ in 0..reps.max(1) {
            let (a, b) = (time(&mut r)?, time(&mut other)?);
            let (on, off) = if small.light.shadows { (a, b) } else { (b, a) };
            with.push(on);
            without.push(off);
            ratios.push(on / off);
        }
        report("render + GPU features 160x120, B = 256, shadows on (frames/s)".into(), median(with), "fps");
        report("  the same, shadows off (frames/s)".into(), median(without), "fps");
        report("  shadows on ÷ off (median of paired runs)".into(), median(ratios), "ratio");
    }
    // Every mirror of docs/design.md §10 at the training set-up, B = 256,
    // timed in alternation with the default scene so that load changes
    // cancel in the ratio.
    // Each at its own start focal length: the frames the scene trains on.
    // The mirrors' images differ in size, so the rate per pixel that sees
    // the mirror is given too.
    {
        let at_start = |scene: &Scene| {
            let mut b = frames(scene, 256);
            b.iter_mut().for_each(|s| s.focal_mm = scene.camera.focal_mm);
            b
        };
        let mirror_px = |r: &mut Renderer, spec: &FrameSpec| -> Result<f64, AppError> {
            let ids = r.render_one(spec)?.ids;
            Ok(ids.pixels().filter(|p| p.0[0] != 1).count().max(1) as f64)
        };
        let batch = at_start(&small);
        let px = mirror_px(&mut r, &batch[0])?;
        let per_run = (8 * work).max(2);
        let mut cameras = vec![];
        for (name, text) in crate::scene::EXAMPLE_SCENES {
            cameras.push((name, Scene::from_toml(text, name)?));
        }
        cameras.push(("calibrated OpenCV fisheye", Scene::example_calibrated()?));
        for (name, scene) in cameras {
            let mut shaped = scene.resized(160, 120)?;
            shaped.camera.supersampling = 1;
            let mut other = Renderer::new(ctx, &shaped)?;
            let other_batch = at_start(&shaped);
            let other_px = mirror_px(&mut other, &other_batch[0])?;
            moments_fps(&mut other, &other_batch, per_run)?;
            let (mut fps, mut ratios) = (vec![], vec![]);
            for _ in 0..reps.max(1) {
                let (a, b) = (moments_fps(&mut other, &other_batch, per_run)?, moments_fps(&mut r, &batch, per_run)?);
                fps.push(a);
                ratios.push(a / b);
            }
            let ratio = median(ratios);
            report(format!("render + GPU features 160x120, B = 256, {name} (frames/s)"), median(fps), "fps");
            report(format!("  {name} ÷ the default mirror (median of paired runs)"), ratio, "ratio");
            report(
                format!("  the same per mirror pixel ({other_px:.0} against {px:.0} px)"),
                ratio * other_px / px,
                "ratio",
            );
        }
    }
    let pose = Pose::new(0.0, 900.0, 1.0);
    let (_, fps_256) = render_alone.iter().copied().find(|(b, _)| *b == 256).unwrap_or(render_alone[0]);
    report("  pixels/s at B = 256 (1 sample per pixel)".into(), fps_256 * 160.0 * 120.0 / 1e6, "M px/s");

    // The CPU segmenter on a 640×480 frame.
    r.set_scene(&big)?;
    let frame = r.render_one(&FrameSpec { pose, ball: [400.0, 1800.0], focal_mm: 10.0, noise_seed: 0 })?;
    for refine_edges in [true, false] {
        let mut seg = Segmenter::new(&PerceptionConfig { refine_edges, ..big.perception.clone() })?;
        let per_s = rate(reps, || {
            for _ in 0..50 * work {
                seg.segment((&frame.rgb).into(), None)?;
            }
            Ok(50 * work as u64)
        })?;
        let what = if refine_edges { "outline refined" } else { "colour rule alone" };
        report(format!("CPU segmenter 640x480, {what} (ms/frame)"), 1000.0 / per_s, "ms");
    }

    // Environment steps: image mode per B, and oracle mode.
    for &(b, _) in &render_alone {
        let e = env_steps(Some(ctx), &small, ObsMode::Image, b, (1024 * work / b).max(2), reps)?;
        report(format!("image-mode env steps/s, B = {b}"), e.steps_per_s, "steps/s");
        if let (Some(fps), Some(ratio)) = (e.replay_fps, e.ratio) {
            report(format!("  render + GPU features, the same frames (frames/s), B = {b}"), fps, "fps");
            report(format!("  steps/s ÷ frames/s (median of paired runs), B = {b}"), ratio, "ratio");
        }
    }
    oracle_figures(&base, args.quick, reps, &mut report)?;
    checkpoint_figures(args.scene.as_deref(), args.quick, reps, &mut report)?;
    Ok(BenchReport { adapter: ctx.summary(), figures: out })
}
