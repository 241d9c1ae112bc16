//! `omnikeeper train`, `eval` and `compare`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::app::args::named;
use crate::app::run::read_curve_csv;
use crate::app::run::{CURVE_CSV, CURVE_PNG, QTABLE_FILE, RUN_JSON, RunInfo, write_curve_csv};
use crate::app::{AppError, load_scene, parse_size};
use crate::env::{ObsMode, VecEnv};
use crate::gpu::GpuContext;
use crate::learn::{Agent, QMeta, load_q, save_q};
use crate::scene::Scene;
pub use crate::servo::Attention;
use crate::train::{
    CurvePoint, EvalResult, Policy, TrainError, TrainMonitor, TrainOptions, TrainState, eval_starts, evaluate, train,
};

/// Camera and environment options shared by `train`, `eval` and `compare`.
#[derive(Debug, Clone, clap::Args, Serialize, Deserialize)]
pub struct EnvArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Where the features come from: rendered images (GPU moments), rendered
    /// images segmented on the CPU, or the analytic oracle.
    #[arg(long, value_parser = named(&ObsMode::ALL, ObsMode::name), default_value_t = ObsMode::Image)]
    pub obs: ObsMode,
    /// Image size WxH for training (px); the sensor keeps its physical size.
    #[arg(long, value_parser = parse_size, default_value = "160x120")]
    pub size: (u32, u32),
    /// Supersamples per axis for training frames.
    #[arg(long, default_value_t = 1)]
    pub spp: u32,
    /// Environments stepped together (one render dispatch per frame).
    #[arg(long, default_value_t = 64)]
    pub envs: usize,
}

impl EnvArgs {
    /// The scene at the training resolution.
    pub fn scene(&self) -> Result<Scene, AppError> {
        let mut scene = load_scene(self.scene.as_deref())?.resized(self.size.0, self.size.1)?;
        scene.camera.supersampling = self.spp;
        scene.validate()?;
        Ok(scene)
    }

    fn vec_env(&self, ctx: Option<&GpuContext>, scene: &Scene, attention: bool, n: usize) -> Result<VecEnv, AppError> {
        if !(1..=MAX_ENVS).contains(&self.envs) {
            return Err(AppError::BadArgument(format!("--envs {} outside 1..={MAX_ENVS}", self.envs)));
        }
        Ok(VecEnv::new(ctx, scene, self.obs, attention, n)?)
    }
}

/// Most environments stepped together (`--envs`): each holds a world, a servo
/// and its share of the GPU buffers, and past a few thousand a batch gains
/// nothing on any adapter (README's bench) while memory grows.
pub const MAX_ENVS: usize = 65_536;

/// Most evaluation starts (`eval --trials`, `--eval-trials`): a million
/// trials bound an interval to ±0.001, far finer than any figure needs.
pub const MAX_EVAL_TRIALS: usize = 1_000_000;

/// How long to train and how to evaluate, shared by `train` and `compare`.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct ScheduleArgs {
    /// Training trials (per learner and seed, for `compare`).
    #[arg(long, default_value_t = 2000)]
    pub trials: u64,
    /// Evaluate greedily every this many trials.
    #[arg(long, default_value_t = 250)]
    pub eval_every: u64,
    /// Number of fixed evaluation starts.
    #[arg(long, default_value_t = 200)]
    pub eval_trials: usize,
}

impl ScheduleArgs {
    /// The training options for `seed`; every count must be at least 1.
    pub fn options(&self, seed: u64) -> Result<TrainOptions, AppError> {
        if self.eval_trials > MAX_EVAL_TRIALS {
            return Err(AppError::BadArgument(format!(
                "--eval-trials {} outside 1..={MAX_EVAL_TRIALS}",
                self.eval_trials
            )));
        }
        if self.trials == 0 || self.eval_every == 0 || self.eval_trials == 0 {
            return Err(AppError::BadArgument(format!(
                "--trials ({}), --eval-every ({}) and --eval-trials ({}) must be at least 1",
                self.trials, self.eval_every, self.eval_trials
            )));
        }
        Ok(TrainOptions { trials: self.trials, seed, eval_every: self.eval_every, eval_trials: self.eval_trials })
    }
}

/// Options of `omnikeeper train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    /// Attention control (the zoom servo): on or off.
    #[arg(long, value_parser = named(&Attention::ALL, Attention::name))]
    pub attention: Attention,
    #[command(flatten)]
    pub schedule: ScheduleArgs,
    /// Seed of the run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (learning_curve.csv/.png, qtable.bin, run.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run checkpointed in --out.
    #[arg(long)]
    pub resume: bool,
}

/// The result of `train`.
pub struct TrainOutcome {
    pub curve: Vec<CurvePoint>,
    pub info: RunInfo,
}

struct Checkpointer<'a> {
    dir: &'a Path,
    attention: bool,
    started: Instant,
    info: RunInfo,
    stop: &'a AtomicBool,
    bar: indicatif::ProgressBar,
}

impl TrainMonitor for Checkpointer<'_> {
    fn trial_done(&mut self, trials: u64, _total: u64) {
        self.bar.set_position(trials);
    }

    fn evaluated(&mut self, p: &CurvePoint, agent: &Agent, curve: &[CurvePoint]) -> Result<(), TrainError> {
        self.bar.set_message(format!("success {:.3}", p.success));
        let meta = QMeta { attention: self.attention, trials: p.trial, config: agent.config.clone() };
        save_q(&self.dir.join(QTABLE_FILE), &agent.table, &meta)?;
        self.info.trials_done = p.trial;
        self.info.steps = p.steps;
        self.info.wall_s += self.started.elapsed().as_secs_f64();
        self.started = Instant::now();
        self.info.final_success = Some(p.success);
        let io = |e: &dyn std::fmt::Display| TrainError::Checkpoint(e.to_string());
        write_curve_csv(&self.dir.join(CURVE_CSV), curve).map_err(|e| io(&e))?;
        crate::io::save_json(&self.dir.join(RUN_JSON), &self.info).map_err(|e| io(&e))?;
        Ok(())
    }

    fn should_stop(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Trains one learner and checkpoints into `args.out` at every evaluation
/// point (Q-table, curve CSV, run info), so an interrupt loses at most the
/// trials since the last one. `stop` is polled every frame (set it from a
/// Ctrl-C handler).
pub fn train_command(
    ctx: Option<&GpuContext>,
    args: &TrainArgs,
    stop: &AtomicBool,
    progress: bool,
) -> Result<TrainOutcome, AppError> {
    let opts = args.schedule.options(args.seed)?;
    let scene = args.env.scene()?;
    let attention = args.attention.is_on();
    std::fs::create_dir_all(&args.out)
        .map_err(|e| AppError::BadArgument(format!("cannot create {}: {e}", args.out.display())))?;
    let quantizer_states = scene.state.num_states(attention);
    let state = if args.resume {
        let (table, meta) = load_q(&args.out.join(QTABLE_FILE))?;
        if meta.attention != attention {
            return Err(AppError::BadArgument(format!(
                "cannot resume {}: it was trained with attention {}",
                args.out.display(),
                if meta.attention { "on" } else { "off" }
            )));
        }
        table.check_shape(quantizer_states, crate::learn::N_ACTIONS)?;
        let curve = read_curve_csv(&args.out.join(CURVE_CSV))?;
        let steps = curve.last().map_or(0, |p| p.steps);
        TrainState { agent: Agent::with_table(table, scene.learning.clone()), curve, trials_done: meta.trials, steps }
    } else {
        TrainState {
            agent: Agent::new(quantizer_states, scene.learning.clone())?,
            curve: Vec::new(),
            trials_done: 0,
            steps: 0,
        }
    };
    let mut env = args.env.vec_env(ctx, &scene, attention, args.env.envs)?;
    let mut eval_env = args.env.vec_env(ctx, &scene, attention, args.env.envs.min(opts.eval_trials))?;
    let bar = if progress { indicatif::ProgressBar::new(opts.trials) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} trials {msg} ({elapsed} / ~{eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("attention {}", if attention { "on " } else { "off" }));
    bar.set_position(state.trials_done);
    let info = RunInfo {
        attention,
        obs: args.env.obs,
        size: args.env.size,
        envs: args.env.envs,
        options: opts.clone(),
        trials_done: state.trials_done,
        steps: state.steps,
        wall_s: 0.0,
        adapter: ctx.map(|c| c.summary().name),
        backend: ctx.map(|c| c.summary().backend),
        final_success: None,
    };
    let mut monitor = Checkpointer { dir: &args.out, attention, started: Instant::now(), info, stop, bar };
    let result = train(&mut env, &mut eval_env, &opts, state, &mut monitor);
    monitor.bar.finish_and_clear();
    let state = match result {
        Ok(s) => s,
        Err(TrainError::Interrupted) => {
            return Err(AppError::BadArgument(format!(
                "interrupted: the checkpoint of trial {} is in {}; continue with --resume",
                monitor.info.trials_done,
                args.out.display()
            )));
        }
        Err(e) => return Err(e.into()),
    };
    let label = if attention { "attention on" } else { "attention off" };
    let points = state.curve.iter().map(|p| (p.trial as f64, p.success)).collect();
    crate::plot::line_chart(
        &args.out.join(CURVE_PNG),
        &format!("Greedy success rate on {} fixed starts ({label}, seed {})", opts.eval_trials, args.seed),
        "training trials",
        "success rate",
        &[crate::plot::Series::new(label, points)],
    )?;
    Ok(TrainOutcome { curve: state.curve, info: monitor.info })
}

/// Options of `omnikeeper eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    /// Q-table to run greedily (needed for --policy greedy).
    #[arg(long)]
    pub qtable: Option<PathBuf>,
    /// Attention control; defaults to what the Q-table was trained with.
    #[arg(long, value_parser = named(&Attention::ALL, Attention::name))]
    pub attention: Option<Attention>,
    /// Policy: greedy on the Q-table, random actions, standing still, or
    /// `intercept`, a keeper that cheats (the simulator's true positions).
    #[arg(long, value_parser = named(&Policy::ALL, Policy::name), default_value_t = Policy::Greedy)]
    pub policy: Policy,
    /// Number of evaluation trials (the fixed evaluation starts).
    #[arg(long, default_value_t = 500)]
    pub trials: usize,
}

/// Evaluates a policy on the fixed evaluation starts.
pub fn eval_command(ctx: Option<&GpuContext>, args: &EvalArgs) -> Result<EvalResult, AppError> {
    if !(1..=MAX_EVAL_TRIALS).contains(&args.trials) {
        return Err(AppError::BadArgument(format!("--trials {} outside 1..={MAX_EVAL_TRIALS}", args.trials)));
    }
    let scene = args.env.scene()?;
    let loaded = match (&args.qtable, args.policy) {
        (Some(p), _) => Some(load_q(p)?),
        (None, Policy::Greedy) => return Err(AppError::BadArgument("--policy greedy needs --qtable FILE".into())),
        (None, _) => None,
    };
    let attention = match (args.attention, &loaded) {
        (Some(a), _) => a.is_on(),
        (None, Some((_, meta))) => meta.attention,
        (None, None) => false,
    };
    if let Some((table, _)) = &loaded {
        table.check_shape(scene.state.num_states(attention), crate::learn::N_ACTIONS)?;
    }
    let mut env = args.env.vec_env(ctx, &scene, attention, args.env.envs.min(args.trials.max(1)))?;
    Ok(evaluate(&mut env, loaded.as_ref().map(|(t, _)| t), args.policy, &eval_starts(args.trials))?)
}

/// Options of `omnikeeper compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    #[command(flatten)]
    pub schedule: ScheduleArgs,
    /// Number of seeds (0..K) per learner.
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    /// Output folder: one run folder per learner and seed, compare.csv,
    /// compare.png, summary.json.
    #[arg(long)]
    pub out: PathBuf,
}

/// Mean curve of one learner over the seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LearnerSummary {
    pub attention: bool,
    /// (trial, mean, min, max) of the greedy success rate over the seeds.
    pub curve: Vec<(u64, f64, f64, f64)>,
    pub final_mean: f64,
    /// First evaluation trial at which the mean curve reaches the threshold.
    pub trials_to_threshold: Option<u64>,
    pub steps: u64,
    pub wall_s: f64,
}

/// What `compare` measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CompareSummary {
    pub seeds: u64,
    pub trials: u64,
    pub obs: ObsMode,
    pub size: (u32, u32),
    /// Success rate halfway between the untrained start (mean over both
    /// learners at trial 0) and the higher of the two final means: half the
    /// better learner's gain. A learner that never gets there has `None`.
    pub threshold: f64,
    pub without: LearnerSummary,
    pub with: LearnerSummary,
    pub adapter: Option<String>,
}

fn summarise(attention: bool, runs: &[TrainOutcome]) -> LearnerSummary {
    let n = runs.iter().map(|r| r.curve.len()).min().unwrap_or(0);
    let curve: Vec<(u64, f64, f64, f64)> = (0..n)
        .map(|k| {
            let v: Vec<f64> = runs.iter().map(|r| r.curve[k].success).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let min = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let max = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            (runs[0].curve[k].trial, mean, min, max)
        })
        .collect();
    LearnerSummary {
        attention,
        final_mean: curve.last().map_or(0.0, |c| c.1),
        curve,
        trials_to_threshold: None,
        steps: runs.iter().map(|r| r.info.steps).sum(),
        wall_s: runs.iter().map(|r| r.info.wall_s).sum(),
    }
}

/// Trains both learners (attention off and on) over `seeds` seeds and
/// compares their greedy success curves (the paper's Fig. 9).
pub fn compare_command(
    ctx: Option<&GpuContext>,
    args: &CompareArgs,
    stop: &AtomicBool,
    progress: bool,
) -> Result<CompareSummary, AppError> {
    if args.seeds == 0 {
        return Err(AppError::BadArgument("--seeds must be at least 1".into()));
    }
    args.schedule.options(0)?; // checked before anything is written
    std::fs::create_dir_all(&args.out)
        .map_err(|e| AppError::BadArgument(format!("cannot create {}: {e}", args.out.display())))?;
    let mut runs: [Vec<TrainOutcome>; 2] = [Vec::new(), Vec::new()];
    for seed in 0..args.seeds {
        for (k, attention) in [Attention::Off, Attention::On].into_iter().enumerate() {
            let dir = args.out.join(format!("seed{seed}-attention-{}", if attention.is_on() { "on" } else { "off" }));
            let targs = TrainArgs {
                env: args.env.clone(),
                attention,
                schedule: args.schedule,
                seed,
                resume: dir.join(QTABLE_FILE).exists() && dir.join(RUN_JSON).exists(),
                out: dir,
            };
            // A finished run is kept, an interrupted one resumed.
            let done = targs.resume
                && std::fs::read_to_string(targs.out.join(RUN_JSON))
                    .ok()
                    .and_then(|t| serde_json::from_str::<RunInfo>(&t).ok())
                    .is_some_and(|i| i.trials_done >= args.schedule.trials);
            let outcome = if done {
                let info: RunInfo =
                    serde_json::from_str(&std::fs::read_to_string(targs.out.join(RUN_JSON)).expect("read above"))
                        .expect("parsed above");
                TrainOutcome { curve: read_curve_csv(&targs.out.join(CURVE_CSV))?, info }
            } else {
                train_command(ctx, &targs, stop, progress)?
            };
            runs[k].push(outcome);
        }
    }
    let mut without = summarise(false, &runs[0]);
    let mut with = summarise(true, &runs[1]);
    let start = (without.curve.first().map_or(0.0, |c| c.1) + with.curve.first().map_or(0.0, |c| c.1)) / 2.0;
    let threshold = start + 0.5 * (without.final_mean.max(with.final_mean) - start);
    for s in [&mut without, &mut with] {
        // The untrained start itself does not count as reaching it.
        s.trials_to_threshold = s.curve.iter().skip(1).find(|c| c.1 >= threshold).map(|c| c.0);
    }
    let mut csv = String::from("trial,learner,seed,success_rate\n");
    for (k, name) in [(0, "attention-off"), (1, "attention-on")] {
        for (seed, r) in runs[k].iter().enumerate() {
            for p in &r.curve {
                csv += &format!("{},{name},{seed},{:.4}\n", p.trial, p.success);
            }
        }
    }
    crate::io::write_atomic(&args.out.join("compare.csv"), csv.as_bytes())?;
    let summary = CompareSummary {
        seeds: args.seeds,
        trials: args.schedule.trials,
        obs: args.env.obs,
        size: args.env.size,
        threshold,
        without,
        with,
        adapter: ctx.map(|c| c.summary().name),
    };
    crate::io::save_json(&args.out.join("summary.json"), &summary)?;
    let series: Vec<crate::plot::Series> = [&summary.without, &summary.with]
        .iter()
        .map(|l| {
            let label = format!(
                "attention {} (mean of {} seeds, band min–max)",
                if l.attention { "on" } else { "off" },
                args.seeds
            );
            crate::plot::Series::new(label, l.curve.iter().map(|c| (c.0 as f64, c.1)).collect())
                .with_band(l.curve.iter().map(|c| (c.0 as f64, c.2, c.3)).collect())
        })
        .collect();
    crate::plot::line_chart(
        &args.out.join("compare.png"),
        &format!("Greedy success rate, {} obs, {}x{}", summary.obs, summary.size.0, summary.size.1),
        "training trials",
        "success rate",
        &series,
    )?;
    Ok(summary)
}
