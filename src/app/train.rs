//! `omnikeeper train`, `eval` and `compare`: the command-line form of
//! [`TrainConfig`] (whose defaults `--help` shows) over
//! [`crate::train::folder`].

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use crate::app::AppError;
use crate::app::args::{Size, named};
use crate::env::{ObsMode, VecEnv};
use crate::gpu::GpuContext;
use crate::learn::{Learner, LearnerKind, QLearner, load_q, restore_learner};
use crate::scene::Scene;
pub use crate::servo::Attention;
use crate::train::config::{check_envs, check_eval_trials, training_scene};
use crate::train::folder::{CHECKPOINT_FILE, Existing, RunError, TrainOutcome, read_checkpoint, train_in_folder};
use crate::train::{EvalResult, Policy, TrainConfig, curve_auc, eval_starts, evaluate_each};
pub use crate::train::{MAX_ENVS, MAX_EVAL_TRIALS};

/// The defaults `--help` shows: [`TrainConfig::default`].
fn defaults() -> TrainConfig {
    TrainConfig::default()
}

/// Camera and environment options shared by `train`, `eval` and `compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct EnvArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Where the features come from: rendered images (GPU moments), rendered
    /// images segmented on the CPU, or the analytic oracle.
    #[arg(long, value_parser = named(&ObsMode::ALL, ObsMode::name), default_value_t = defaults().obs)]
    pub obs: ObsMode,
    /// Image size WxH for training (px); the sensor keeps its physical size.
    #[arg(long, default_value_t = Size::from(defaults().size))]
    pub size: Size,
    /// Supersamples per axis for training frames.
    #[arg(long, default_value_t = defaults().spp)]
    pub spp: u32,
    /// Environments stepped together (one render dispatch per frame).
    #[arg(long, default_value_t = defaults().envs)]
    pub envs: usize,
}

impl EnvArgs {
    /// The scene at the training resolution.
    pub fn scene(&self) -> Result<Scene, AppError> {
        Ok(training_scene(self.scene.as_deref(), self.size.into(), self.spp)?)
    }

    fn vec_env(&self, ctx: Option<&GpuContext>, scene: &Scene, attention: bool, n: usize) -> Result<VecEnv, AppError> {
        check_envs(self.envs)?;
        Ok(VecEnv::new(ctx, scene, self.obs, attention, n)?)
    }
}

/// How long to train and how to evaluate, shared by `train` and `compare`.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct ScheduleArgs {
    /// Training trials (per learner and seed, for `compare`).
    #[arg(long, default_value_t = defaults().trials)]
    pub trials: u64,
    /// Evaluate greedily every this many trials.
    #[arg(long, default_value_t = defaults().eval_every)]
    pub eval_every: u64,
    /// Number of fixed evaluation starts.
    #[arg(long, default_value_t = defaults().eval_trials)]
    pub eval_trials: usize,
    /// Checkpoint at least every this many seconds of wall time (also after
    /// evaluation points, where that is cheap): a kill loses no more.
    #[arg(long, value_name = "SECONDS", default_value_t = defaults().checkpoint_every_s)]
    pub checkpoint_every: f64,
}

impl EnvArgs {
    /// The run configuration of these options with `schedule`, `attention`,
    /// `learner` and `seed`.
    fn config(&self, schedule: &ScheduleArgs, attention: Attention, learner: LearnerKind, seed: u64) -> TrainConfig {
        TrainConfig {
            attention,
            learner,
            obs: self.obs,
            size: self.size.into(),
            spp: self.spp,
            envs: self.envs,
            trials: schedule.trials,
            eval_every: schedule.eval_every,
            eval_trials: schedule.eval_trials,
            checkpoint_every_s: schedule.checkpoint_every,
            seed,
            scene: self.scene.clone(),
        }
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
    #[arg(long, value_parser = named(&LearnerKind::ALL, LearnerKind::name), default_value_t = defaults().learner)]
    pub learner: LearnerKind,
    #[command(flatten)]
    pub schedule: ScheduleArgs,
    /// Seed of the run.
    #[arg(long, default_value_t = defaults().seed)]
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

impl TrainArgs {
    /// The run configuration these options give.
    pub fn config(&self) -> TrainConfig {
        self.env.config(&self.schedule, self.attention, self.learner, self.seed)
    }
}

/// Trains one learner into `args.out` ([`train_in_folder`]).
pub fn train_command(
    ctx: Option<&GpuContext>,
    args: &TrainArgs,
    stop: &AtomicBool,
    progress: bool,
) -> Result<TrainOutcome, AppError> {
    let existing = Existing::from_flags(args.resume, args.force)?;
    if args.env.obs == ObsMode::Oracle && !args.env.scene()?.is_eq1() {
        eprintln!(
            "omnikeeper: note: the closed-form oracle needs eq. 1's camera (docs/design.md §10); this run's \
             features come from the ray-traced masks, as with --obs oracle-mask (the same features, slower)"
        );
    }
    Ok(train_in_folder(ctx, &args.config(), &args.out, existing, stop, progress)?)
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
    check_eval_trials("--trials", args.trials)?;
    let scene = args.env.scene()?;
    // The learner and the attention setting it was trained with.
    let loaded: Option<(Box<dyn Learner>, bool)> = match (&args.qtable, &args.run) {
        (Some(p), _) => {
            let (table, meta) = load_q(p)?;
            table.check_shape(scene.state.num_states(meta.attention), crate::learn::N_ACTIONS)?;
            Some((Box::new(QLearner::with_table(table, meta.config)), meta.attention))
        }
        (None, Some(dir)) => {
            let saved = read_finished_run(dir)?;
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
        let mut inputs = vec![];
        inputs.extend(args.env.scene.as_deref().map(|s| ("--scene", s)));
        inputs.extend(args.qtable.as_deref().map(|q| ("--qtable", q)));
        let checkpoint = args.run.as_ref().map(|r| r.join(CHECKPOINT_FILE));
        inputs.extend(checkpoint.as_deref().map(|c| ("--run", c)));
        crate::io::check_outputs(&inputs, &[("--heatmap", p)], args.force)?;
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

/// The run in `dir` for `eval --run` and `replay --run`: its checkpoint,
/// refused when missing or damaged with advice those commands can follow.
pub fn read_finished_run(dir: &Path) -> Result<crate::train::folder::SavedRun, AppError> {
    match read_checkpoint(dir) {
        Ok(Some(s)) => Ok(s),
        Ok(None) => Err(RunError::NoCheckpoint { dir: dir.display().to_string() }.into()),
        Err(RunError::Damaged { path, message }) => Err(AppError::BadArgument(format!(
            "{path} is damaged ({message}): the run cannot be used; train it again (`train --force` into its folder)"
        ))),
        Err(e) => Err(e.into()),
    }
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
    #[arg(long, value_delimiter = ',', default_values_t = [defaults().learner],
        value_parser = named(&LearnerKind::ALL, LearnerKind::name))]
    pub learners: Vec<LearnerKind>,
    /// Output folder: one run folder per learner and seed, compare.csv,
    /// compare.png, summary.json. Runs already there are resumed or, when
    /// finished, kept (same settings only).
    #[arg(long)]
    pub out: PathBuf,
    /// Start every run over, replacing those in --out.
    #[arg(long)]
    pub force: bool,
    /// Train this many runs at once, each in its own `omnikeeper train`
    /// process (one-threaded rendering unless `LP_NUM_THREADS` is set);
    /// their output goes to `RUN.log` beside each run folder. The runs, and
    /// so every figure, are the same bytes as with `--jobs 1`.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
}

/// One run of a comparison: its learner, attention setting, seed and folder.
struct PlannedRun {
    learner: LearnerKind,
    attention: Attention,
    seed: u64,
    dir: PathBuf,
}

impl CompareArgs {
    /// The (learner, attention) pairs in plotting order: `paper` without and
    /// with attention, every other learner with it.
    fn pairs(&self) -> Vec<(LearnerKind, Attention)> {
        let mut pairs = Vec::new();
        for &l in &self.learners {
            let modes: &[Attention] =
                if l == LearnerKind::Paper { &[Attention::Off, Attention::On] } else { &[Attention::On] };
            for &a in modes {
                if !pairs.contains(&(l, a)) {
                    pairs.push((l, a));
                }
            }
        }
        pairs
    }

    /// Every run, seed after seed, each pair within a seed in plotting order.
    fn planned(&self) -> Vec<PlannedRun> {
        let pairs = self.pairs();
        (0..self.seeds)
            .flat_map(|seed| pairs.iter().map(move |&(learner, attention)| (seed, learner, attention)))
            .map(|(seed, learner, attention)| {
                // The paper learner's folders carry no learner name.
                let dir = if learner == LearnerKind::Paper {
                    self.out.join(format!("seed{seed}-attention-{attention}"))
                } else {
                    self.out.join(format!("seed{seed}-{learner}-attention-{attention}"))
                };
                PlannedRun { learner, attention, seed, dir }
            })
            .collect()
    }

    fn check(&self) -> Result<(), AppError> {
        crate::io::check_inputs_outside(self.env.scene.as_deref().map(|s| ("--scene", s)), &self.out)?;
        if self.seeds == 0 {
            return Err(AppError::BadArgument("--seeds must be at least 1".into()));
        }
        if self.jobs == 0 {
            return Err(AppError::BadArgument("--jobs must be at least 1".into()));
        }
        self.env.config(&self.schedule, Attention::Off, LearnerKind::Paper, 0).options()?;
        Ok(())
    }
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
    args.check()?; // before anything is written
    let _lock = crate::io::create_locked_folder(&args.out)?;
    let pairs = args.pairs();
    let mut runs: Vec<Vec<TrainOutcome>> = pairs.iter().map(|_| Vec::new()).collect();
    for run in args.planned() {
        // A finished run is kept, an interrupted one resumed (same settings only).
        let resume = !args.force && run.dir.join(CHECKPOINT_FILE).exists();
        let existing = Existing::from_flags(resume, args.force)?;
        let config = args.env.config(&args.schedule, run.attention, run.learner, run.seed);
        let outcome = train_in_folder(ctx, &config, &run.dir, existing, stop, progress).map_err(|e| match e {
            // compare has no --resume: the same command continues.
            RunError::Interrupted { trial, dir } => AppError::BadArgument(format!(
                "interrupted: the checkpoint of trial {trial} is in {dir}; run the same compare command again to \
                 continue"
            )),
            e => e.into(),
        })?;
        let k = pairs.iter().position(|&p| p == (run.learner, run.attention)).expect("a planned pair");
        runs[k].push(outcome);
    }
    let mut learners: Vec<LearnerSummary> =
        pairs.iter().zip(&runs).map(|(&(l, a), r)| summarise(l.name(), a.is_on(), r)).collect();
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
    let paper = |a| pairs.iter().position(|&p| p == (LearnerKind::Paper, a));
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
        size: args.env.size.into(),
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

/// Trains the runs of `args` that are not finished, `args.jobs` at a time,
/// each as `exe train …` (the `omnikeeper` binary) in its own process, so
/// that [`compare_command`] afterwards finds them finished and only
/// summarises. A run's output goes to `RUN.log` beside its folder. `stop`
/// (Ctrl-C, SIGTERM) stops starting runs and is passed on to those running
/// as SIGTERM: each stops after its checkpoint, and they are waited for.
pub fn train_jobs(exe: &Path, args: &CompareArgs, stop: &AtomicBool) -> Result<(), AppError> {
    args.check()?;
    let _lock = crate::io::create_locked_folder(&args.out)?;
    let mut todo: Vec<PlannedRun> = Vec::new();
    for run in args.planned() {
        let finished = !args.force && read_checkpoint(&run.dir)?.is_some_and(|s| s.progress.finished);
        if !finished {
            todo.push(run);
        }
    }
    todo.reverse();
    let mut running: Vec<(PathBuf, std::process::Child)> = Vec::new();
    let mut failed: Vec<String> = Vec::new();
    let mut passed_on = false;
    loop {
        if stop.load(Ordering::Relaxed) && !passed_on {
            // A terminal's Ctrl-C reaches the children too; a `kill` of this
            // process alone does not.
            for (_, child) in &running {
                let _ = std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
            }
            passed_on = true;
        }
        while running.len() < args.jobs && !stop.load(Ordering::Relaxed) {
            let Some(run) = todo.pop() else { break };
            let log_path = run.dir.with_extension("log");
            let log = std::fs::File::create(&log_path)
                .map_err(|e| AppError::BadArgument(format!("cannot create {}: {e}", log_path.display())))?;
            let mut cmd = std::process::Command::new(exe);
            cmd.arg("train").args(train_flags(args, &run));
            if !args.force && run.dir.join(CHECKPOINT_FILE).exists() {
                cmd.arg("--resume");
            } else if args.force {
                cmd.arg("--force");
            }
            if std::env::var_os("LP_NUM_THREADS").is_none() {
                cmd.env("LP_NUM_THREADS", "1");
            }
            let err = log.try_clone().map_err(|e| AppError::BadArgument(format!("{}: {e}", log_path.display())))?;
            let child = cmd
                .stdout(log)
                .stderr(err)
                .spawn()
                .map_err(|e| AppError::BadArgument(format!("cannot start {}: {e}", exe.display())))?;
            running.push((run.dir, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        let mut k = 0;
        while k < running.len() {
            let status =
                running[k].1.try_wait().map_err(|e| AppError::BadArgument(format!("waiting for a run: {e}")))?;
            match status {
                None => k += 1,
                Some(s) => {
                    let (dir, _) = running.swap_remove(k);
                    // A run stopped by the interrupt (exit 130) is not a failure.
                    let interrupted = stop.load(Ordering::Relaxed) && s.code() == Some(130);
                    if !s.success() && !interrupted {
                        failed.push(format!("{} ({s}; see {})", dir.display(), dir.with_extension("log").display()));
                    }
                }
            }
        }
    }
    if !failed.is_empty() {
        return Err(AppError::BadArgument(format!("runs failed: {}", failed.join(", "))));
    }
    if stop.load(Ordering::Relaxed) {
        return Err(AppError::BadArgument(format!(
            "interrupted: the runs stopped after their checkpoints ({} not started); run the same compare \
             command again to continue {}",
            todo.len(),
            args.out.display()
        )));
    }
    Ok(())
}

/// The `train` flags of one planned run of `args` (without `--resume`/`--force`).
fn train_flags(args: &CompareArgs, run: &PlannedRun) -> Vec<std::ffi::OsString> {
    let e = &args.env;
    let mut v: Vec<std::ffi::OsString> = [
        ("--attention", run.attention.to_string()),
        ("--learner", run.learner.to_string()),
        ("--seed", run.seed.to_string()),
        ("--trials", args.schedule.trials.to_string()),
        ("--eval-every", args.schedule.eval_every.to_string()),
        ("--eval-trials", args.schedule.eval_trials.to_string()),
        ("--checkpoint-every", args.schedule.checkpoint_every.to_string()),
        ("--obs", e.obs.to_string()),
        ("--size", e.size.to_string()),
        ("--spp", e.spp.to_string()),
        ("--envs", e.envs.to_string()),
    ]
    .into_iter()
    .flat_map(|(k, v)| [k.into(), v.into()])
    .collect();
    if let Some(s) = &e.scene {
        v.extend(["--scene".into(), s.clone().into_os_string()]);
    }
    v.extend(["--out".into(), run.dir.clone().into_os_string()]);
    v
}
