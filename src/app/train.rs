//! `omnikeeper train`, `eval` and `compare`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::app::args::named;
use crate::app::run::{
    CURVE_CSV, CURVE_PNG, QTABLE_FILE, RUN_JSON, RunError, RunInfo, RunSettings, check_same_run, read_checkpoint,
    run_info, write_checkpoint, write_views,
};
use crate::app::{AppError, load_scene, parse_size};
use crate::env::{ObsMode, VecEnv};
use crate::gpu::GpuContext;
use crate::learn::{LEARNERS, Learner, QLearner, load_q, new_learner, restore_learner};
use crate::scene::Scene;
pub use crate::servo::Attention;
use crate::train::{
    Checkpoint, CurvePoint, EvalResult, Policy, TrainError, TrainMonitor, TrainOptions, Trained, curve_auc,
    eval_starts, evaluate_each, train,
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
    /// The learner.
    #[arg(long, default_value = crate::learn::paper::NAME, value_parser = clap::builder::PossibleValuesParser::new(LEARNERS))]
    pub learner: String,
    #[command(flatten)]
    pub schedule: ScheduleArgs,
    /// Seed of the run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (checkpoint.bin, learning_curve.csv/.png, qtable.bin, run.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run checkpointed in --out (same settings only).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace the run in --out.
    #[arg(long)]
    pub force: bool,
}

/// The result of `train`.
pub struct TrainOutcome {
    pub curve: Vec<CurvePoint>,
    pub info: RunInfo,
}

struct Checkpointer<'a> {
    dir: &'a Path,
    settings: RunSettings,
    /// Wall time of this run's earlier invocations, before a resume (s).
    wall_before: f64,
    started: Instant,
    info: RunInfo,
    stop: &'a AtomicBool,
    bar: indicatif::ProgressBar,
}

impl TrainMonitor for Checkpointer<'_> {
    fn trial_done(&mut self, trials: u64, _total: u64) {
        self.bar.set_position(trials);
    }

    fn evaluated(&mut self, p: &CurvePoint) {
        self.bar.set_message(format!("success {:.3}", p.success));
    }

    fn checkpoint(&mut self, c: &Checkpoint<'_>) -> Result<(), TrainError> {
        let wall_s = self.wall_before + self.started.elapsed().as_secs_f64();
        let io = |e: AppError| TrainError::Checkpoint(e.to_string());
        // The learner is serialised once; the checkpoint first: it alone is
        // the run; the views follow it.
        let state = c.learner.snapshot();
        write_checkpoint(self.dir, &self.settings, c.progress, &state, wall_s).map_err(io)?;
        self.info = run_info(&self.settings, Some(c.progress), wall_s);
        write_views(self.dir, &self.info, &state, &c.progress.curve, &self.settings.scene.learning).map_err(io)
    }

    fn should_stop(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Trains one learner and checkpoints into `args.out` after every
/// evaluation point and when stopped (the whole state, one atomic file), so
/// an interrupt loses at most the trials since the last checkpoint and a
/// resumed run ends with the bytes of the uninterrupted one. `stop` is
/// polled every frame (set it from a Ctrl-C handler).
pub fn train_command(
    ctx: Option<&GpuContext>,
    args: &TrainArgs,
    stop: &AtomicBool,
    progress: bool,
) -> Result<TrainOutcome, AppError> {
    let opts = args.schedule.options(args.seed)?;
    let scene = args.env.scene()?;
    let attention = args.attention.is_on();
    // Checked before anything is written.
    let mut env = args.env.vec_env(ctx, &scene, attention, args.env.envs)?;
    let mut eval_env = args.env.vec_env(ctx, &scene, attention, args.env.envs.min(opts.eval_trials))?;
    let settings = RunSettings {
        learner: args.learner.clone(),
        attention,
        obs: args.env.obs,
        size: args.env.size,
        envs: args.env.envs,
        options: opts.clone(),
        adapter: ctx.filter(|_| args.env.obs.renders()).map(|c| c.summary().name),
        backend: ctx.filter(|_| args.env.obs.renders()).map(|c| c.summary().backend),
        scene: scene.clone(),
    };
    let dir = args.out.display().to_string();
    let saved = if args.force { None } else { read_checkpoint(&args.out)? };
    let saved = match (saved, args.resume) {
        (Some(s), true) => {
            check_same_run(&args.out, &s.settings, &settings)?;
            Some(s)
        }
        (Some(s), false) => {
            return Err(RunError::Exists { dir, done: s.progress.trials_done, total: s.settings.options.trials }.into());
        }
        (None, true) => return Err(RunError::NoCheckpoint { dir }.into()),
        (None, false) => {
            if !args.force && [QTABLE_FILE, RUN_JSON, CURVE_CSV].iter().any(|f| args.out.join(f).exists()) {
                return Err(RunError::Exists { dir, done: 0, total: opts.trials }.into());
            }
            None
        }
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| AppError::BadArgument(format!("cannot create {}: {e}", args.out.display())))?;
    let n_states = scene.state.num_states(attention);
    let learner = match &saved {
        Some(s) => restore_learner(&s.learner, &scene)?,
        None => new_learner(&args.learner, n_states, &scene)?,
    };
    let wall_before = saved.as_ref().map_or(0.0, |s| s.wall_s);
    let info = run_info(&settings, saved.as_ref().map(|s| &s.progress), wall_before);
    let label = format!("attention {}", if attention { "on" } else { "off" });
    let bar = if progress { indicatif::ProgressBar::new(opts.trials) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} trials {msg} ({elapsed} / ~{eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{label:<13}"));
    bar.set_position(info.trials_done);
    let mut monitor = Checkpointer { dir: &args.out, settings, wall_before, started: Instant::now(), info, stop, bar };
    let result = match saved.as_ref().map(|s| &s.progress) {
        // A finished run only has its views redone (they may be a checkpoint behind).
        Some(p) if p.finished => {
            monitor.checkpoint(&Checkpoint { learner: &*learner, progress: p })?;
            Ok(Trained { learner, curve: p.curve.clone(), trials_done: p.trials_done, steps: p.steps })
        }
        resume => train(&mut env, &mut eval_env, &opts, learner, resume, &mut monitor),
    };
    monitor.bar.finish_and_clear();
    let trained = match result {
        Ok(t) => t,
        Err(TrainError::Interrupted) => {
            return Err(AppError::BadArgument(format!(
                "interrupted: the checkpoint of trial {} is in {}; continue with --resume",
                monitor.info.trials_done,
                args.out.display()
            )));
        }
        Err(e) => return Err(e.into()),
    };
    let points = trained.curve.iter().map(|p| (p.trial as f64, p.success)).collect();
    crate::plot::line_chart(
        &args.out.join(CURVE_PNG),
        &format!("Greedy success rate on {} fixed starts ({label}, seed {})", opts.eval_trials, args.seed),
        "training trials",
        "success rate",
        &[crate::plot::Series::new(label, points)],
    )?;
    Ok(TrainOutcome { curve: trained.curve, info: monitor.info })
}

/// Options of `omnikeeper eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub env: EnvArgs,
    /// Q-table to run greedily (`qtable.bin` of a paper-learner run).
    #[arg(long, conflicts_with = "run")]
    pub qtable: Option<PathBuf>,
    /// Run folder whose learner (any `--learner`) to run greedily, from its
    /// `checkpoint.bin`.
    #[arg(long)]
    pub run: Option<PathBuf>,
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
    /// Also draw the success rate over the start positions (ball start angle
    /// × robot distance from the ball's path) into this PNG.
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Replace an existing --heatmap file.
    #[arg(long)]
    pub force: bool,
}

/// Evaluates a policy on the fixed evaluation starts.
pub fn eval_command(ctx: Option<&GpuContext>, args: &EvalArgs) -> Result<EvalResult, AppError> {
    if !(1..=MAX_EVAL_TRIALS).contains(&args.trials) {
        return Err(AppError::BadArgument(format!("--trials {} outside 1..={MAX_EVAL_TRIALS}", args.trials)));
    }
    let scene = args.env.scene()?;
    // The learner and the attention setting it was trained with.
    let loaded: Option<(Box<dyn Learner>, bool)> = match (&args.qtable, &args.run) {
        (Some(p), _) => {
            let (table, meta) = load_q(p)?;
            table.check_shape(scene.state.num_states(meta.attention), crate::learn::N_ACTIONS)?;
            Some((Box::new(QLearner::with_table(table, meta.config)), meta.attention))
        }
        (None, Some(dir)) => {
            let saved =
                read_checkpoint(dir)?.ok_or_else(|| RunError::NoCheckpoint { dir: dir.display().to_string() })?;
            Some((restore_learner(&saved.learner, &scene)?, saved.settings.attention))
        }
        (None, None) if args.policy == Policy::Greedy => {
            return Err(AppError::BadArgument("--policy greedy needs --qtable FILE or --run DIR".into()));
        }
        (None, None) => None,
    };
    let trained_with = loaded.as_ref().map(|l| l.1);
    let attention = args.attention.map(Attention::is_on).or(trained_with).unwrap_or(false);
    if let Some(t) = trained_with.filter(|&t| t != attention) {
        return Err(AppError::BadArgument(format!(
            "--attention {}: the learner was trained with attention {}; its states would not fit",
            if attention { "on" } else { "off" },
            if t { "on" } else { "off" }
        )));
    }
    if let Some(p) = &args.heatmap {
        crate::io::check_outputs(&[], &[("--heatmap", p)], args.force)?;
    }
    let mut env = args.env.vec_env(ctx, &scene, attention, args.env.envs.min(args.trials.max(1)))?;
    let starts = eval_starts(args.trials);
    let outcomes = evaluate_each(&mut env, loaded.as_ref().map(|l| &*l.0), args.policy, &starts)?;
    if let Some(p) = &args.heatmap {
        let who = match &loaded {
            Some((l, a)) => format!("{}, attention {}", l.name(), if *a { "on" } else { "off" }),
            None => args.policy.to_string(),
        };
        crate::app::heatmap::write_heatmap(p, &who, env.field(), &starts, &outcomes)?;
    }
    Ok(EvalResult::of(&outcomes))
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
    /// Learners to compare, comma-separated: `paper` runs without and with
    /// attention control (the paper's Fig. 9), every other learner with it.
    #[arg(long, value_delimiter = ',', default_value = crate::learn::paper::NAME,
        value_parser = clap::builder::PossibleValuesParser::new(LEARNERS))]
    pub learners: Vec<String>,
    /// Output folder: one run folder per learner and seed, compare.csv,
    /// compare.png, summary.json. Runs already there are resumed or, when
    /// finished, kept (same settings only).
    #[arg(long)]
    pub out: PathBuf,
    /// Start every run over, replacing those in --out.
    #[arg(long)]
    pub force: bool,
}

/// Mean curve of one learner over the seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LearnerSummary {
    /// The learner's name (`--learner`).
    pub learner: String,
    pub attention: bool,
    /// (trial, mean, min, max) of the greedy success rate over the seeds.
    pub curve: Vec<(u64, f64, f64, f64)>,
    pub final_mean: f64,
    /// Final minus untrained success, per seed: mean and 95 % t-interval
    /// over the seeds (`(mean, lo, hi)`). Above 0: the learner learned.
    pub gain: (f64, f64, f64),
    /// Mean over the seeds of each curve's area ([`crate::train::curve_auc`]).
    pub auc_mean: f64,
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
    /// Success rate halfway between the untrained start (mean over the
    /// learners at trial 0) and the highest final mean: half the best
    /// learner's gain. A learner that never gets there has `None`.
    pub threshold: f64,
    /// One per learner and attention setting, in `--learners` order (`paper`
    /// without attention, then with it).
    pub learners: Vec<LearnerSummary>,
    /// Paired effect of attention on the paper learner: per seed, the AUC
    /// with attention minus without; mean and 95 % t-interval over the seeds
    /// (NaN without `paper` in `--learners`).
    pub auc_difference: (f64, f64, f64),
    pub adapter: Option<String>,
}

impl LearnerSummary {
    /// `paper, attention on` and the like.
    pub fn label(&self) -> String {
        format!("{}, attention {}", self.learner, if self.attention { "on" } else { "off" })
    }

    /// The CSV's learner column: `attention-on` / `attention-off` for the
    /// paper learner (as before other learners existed), `tiles-attention-on`
    /// and the like for the others.
    fn label_key(&self) -> String {
        let on_off = if self.attention { "on" } else { "off" };
        if self.learner == crate::learn::paper::NAME {
            format!("attention-{on_off}")
        } else {
            format!("{}-attention-{on_off}", self.learner)
        }
    }
}

fn summarise(learner: &str, attention: bool, runs: &[TrainOutcome]) -> LearnerSummary {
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
    let gains: Vec<f64> = runs
        .iter()
        .map(|r| r.curve.last().map_or(f64::NAN, |p| p.success) - r.curve.first().map_or(f64::NAN, |p| p.success))
        .collect();
    LearnerSummary {
        learner: learner.to_string(),
        attention,
        final_mean: curve.last().map_or(0.0, |c| c.1),
        gain: crate::train::mean_ci95(&gains),
        auc_mean: runs.iter().map(|r| curve_auc(&r.curve)).sum::<f64>() / runs.len().max(1) as f64,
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
    // (learner, attention) pairs in plotting order.
    let mut pairs: Vec<(&str, Attention)> = Vec::new();
    for name in &args.learners {
        let modes: &[Attention] =
            if name == crate::learn::paper::NAME { &[Attention::Off, Attention::On] } else { &[Attention::On] };
        for &a in modes {
            if !pairs.contains(&(name.as_str(), a)) {
                pairs.push((name.as_str(), a));
            }
        }
    }
    let mut runs: Vec<Vec<TrainOutcome>> = pairs.iter().map(|_| Vec::new()).collect();
    for seed in 0..args.seeds {
        for (k, &(learner, attention)) in pairs.iter().enumerate() {
            let on_off = if attention.is_on() { "on" } else { "off" };
            // The paper learner keeps the folder names of earlier runs.
            let dir = if learner == crate::learn::paper::NAME {
                args.out.join(format!("seed{seed}-attention-{on_off}"))
            } else {
                args.out.join(format!("seed{seed}-{learner}-attention-{on_off}"))
            };
            // A finished run is kept, an interrupted one resumed (same settings only).
            let targs = TrainArgs {
                env: args.env.clone(),
                attention,
                learner: learner.into(),
                schedule: args.schedule,
                seed,
                resume: !args.force && dir.join(crate::app::run::CHECKPOINT_FILE).exists(),
                force: args.force,
                out: dir,
            };
            let outcome = train_command(ctx, &targs, stop, progress)?;
            runs[k].push(outcome);
        }
    }
    let mut learners: Vec<LearnerSummary> =
        pairs.iter().zip(&runs).map(|(&(l, a), r)| summarise(l, a.is_on(), r)).collect();
    let n = learners.len() as f64;
    let start = learners.iter().map(|l| l.curve.first().map_or(0.0, |c| c.1)).sum::<f64>() / n;
    let best = learners.iter().map(|l| l.final_mean).fold(f64::NEG_INFINITY, f64::max);
    let threshold = start + 0.5 * (best - start);
    for s in &mut learners {
        // The untrained start itself does not count as reaching it.
        s.trials_to_threshold = s.curve.iter().skip(1).find(|c| c.1 >= threshold).map(|c| c.0);
    }
    let mut csv = String::from("trial,learner,seed,success_rate\n");
    for (l, r) in learners.iter().zip(&runs) {
        let name = l.label_key();
        for (seed, r) in r.iter().enumerate() {
            for p in &r.curve {
                csv += &format!("{},{name},{seed},{:.4}\n", p.trial, p.success);
            }
        }
    }
    crate::io::write_atomic(&args.out.join("compare.csv"), csv.as_bytes())?;
    let paper = |a| pairs.iter().position(|&p| p == (crate::learn::paper::NAME, a));
    let paired: Vec<f64> = match (paper(Attention::On), paper(Attention::Off)) {
        (Some(on), Some(off)) => {
            runs[on].iter().zip(&runs[off]).map(|(on, off)| curve_auc(&on.curve) - curve_auc(&off.curve)).collect()
        }
        _ => Vec::new(),
    };
    let summary = CompareSummary {
        auc_difference: crate::train::mean_ci95(&paired),
        seeds: args.seeds,
        trials: args.schedule.trials,
        obs: args.env.obs,
        size: args.env.size,
        threshold,
        learners,
        adapter: ctx.map(|c| c.summary().name),
    };
    crate::io::save_json(&args.out.join("summary.json"), &summary)?;
    let series: Vec<crate::plot::Series> = summary
        .learners
        .iter()
        .map(|l| {
            let label = format!("{} (mean of {} seeds, band min–max)", l.label(), args.seeds);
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
