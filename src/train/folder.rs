//! A training run in a folder ([`train_in_folder`]): the run-folder format
//! of `train`, `compare`, the Python package and its sweep.
//!
//! `checkpoint.bin` *is* the run: one file, written atomically, holding the
//! settings, the learner and the loop's whole state ([`crate::train::Progress`]).
//! `--resume` reads nothing else. The other files are views of it for people
//! and for `eval`/`replay`, rewritten after each checkpoint: the Q-table
//! (`qtable.bin`, paper learner), the learning curve (`learning_curve.csv`,
//! `.png` at the end) and `run.json`. A crash between two of these writes
//! leaves a view one checkpoint behind, never a checkpoint that mixes two.
//!
//! # Checkpoint format (version 1)
//!
//! ```text
//! omni-keeper checkpoint v1\n          magic line
//! 0123456789abcdef\n                   FNV-1a 64 of everything after this line
//! {"settings":…,"progress":…,…}\n     one-line JSON header (f64 round-trip exact)
//! body_len bytes                        the learner's values (raw bits)
//! ```

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::config::{ConfigError, TrainConfig};
use super::{Checkpoint, CurvePoint, Progress, TrainError, TrainMonitor, TrainOptions, Trained, train};
use crate::env::{ObsMode, VecEnv};
use crate::gpu::GpuContext;
use crate::learn::{LearnerSnapshot, new_learner, restore_learner};
use crate::scene::Scene;

/// What a run leaves in its folder besides the table and the curve.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunInfo {
    /// The learner's name ([`crate::learn::LearnerKind`]); `paper` where a
    /// `run.json` lacks the key.
    #[serde(default = "paper")]
    pub learner: String,
    pub attention: bool,
    pub obs: ObsMode,
    pub size: (u32, u32),
    pub envs: usize,
    pub options: TrainOptions,
    pub trials_done: u64,
    pub steps: u64,
    pub wall_s: f64,
    pub adapter: Option<String>,
    /// The adapter's backend (Vulkan, Gl, …): the renderer's last-bit rounding,
    /// and so the Q-table, differ between backends. `None` in oracle modes
    /// (no rendering) and where a `run.json` lacks the key.
    #[serde(default)]
    pub backend: Option<String>,
    pub final_success: Option<f64>,
}

fn paper() -> String {
    crate::learn::paper::NAME.into()
}

/// File names inside a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
pub const QTABLE_FILE: &str = "qtable.bin";
pub const CURVE_CSV: &str = "learning_curve.csv";
pub const CURVE_PNG: &str = "learning_curve.png";
pub const RUN_JSON: &str = "run.json";

/// Writes a learning curve as CSV (atomically).
pub fn write_curve_csv(path: &Path, curve: &[CurvePoint]) -> Result<(), RunError> {
    let mut s = String::from("trial,success_rate,goal_rate,out_rate,epsilon,steps\n");
    for p in curve {
        s += &format!(
            "{},{:.4},{:.4},{:.4},{:.4},{}\n",
            p.trial, p.success, p.goal_rate, p.out_rate, p.epsilon, p.steps
        );
    }
    Ok(crate::io::write_atomic(path, s.as_bytes())?)
}

/// A run folder that cannot be used as asked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The checkpoint is damaged or not a checkpoint.
    #[error("{path} is damaged ({message}): the run cannot be resumed; start it over with --force")]
    Damaged { path: String, message: String },
    /// The checkpoint is of a run with other settings.
    #[error(
        "cannot resume {dir}: its run has {field} = {saved}, this one {now}; run with the same settings, or use --force to start over"
    )]
    Mismatch { dir: String, field: String, saved: String, now: String },
    /// The folder holds a run and neither `--resume` nor `--force` was given.
    #[error("{dir} holds a run ({done} of {total} trials): add --resume to continue it, or --force to replace it")]
    Exists { dir: String, done: u64, total: u64 },
    /// `--resume` on a folder without a checkpoint.
    #[error("cannot resume {dir}: it holds no {CHECKPOINT_FILE}")]
    NoCheckpoint { dir: String },
    /// `--resume` and `--force` together.
    #[error("--resume and --force together: continue the run or replace it, not both")]
    ResumeAndForce,
    /// Stopped by the user; the checkpoint stands.
    #[error("interrupted: the checkpoint of trial {trial} is in {dir}; continue with --resume")]
    Interrupted { trial: u64, dir: String },
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Learn(#[from] crate::learn::LearnError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

/// What a run must share with the checkpoint it resumes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSettings {
    pub learner: String,
    pub attention: bool,
    pub obs: ObsMode,
    pub size: (u32, u32),
    pub envs: usize,
    #[serde(flatten)]
    pub options: TrainOptions,
    /// The rendering adapter and backend: their last-bit rounding, and so
    /// the run, differ between them (`None` in oracle modes).
    pub adapter: Option<String>,
    pub backend: Option<String>,
    /// The scene at the training resolution.
    pub scene: Scene,
}

/// A checkpoint read back.
pub struct SavedRun {
    pub settings: RunSettings,
    pub progress: Progress,
    pub learner: LearnerSnapshot,
    /// Training wall time so far (s).
    pub wall_s: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    settings: RunSettings,
    progress: Progress,
    learner: String,
    learner_meta: Value,
    body_len: u64,
    wall_s: f64,
}

/// The magic first line of a checkpoint (without its newline).
pub const CHECKPOINT_MAGIC: &str = "omni-keeper checkpoint v1";

/// Writes the run `settings` at `progress`, with the learner's `state`
/// ([`crate::learn::Learner::snapshot`]), into `dir` as one atomic file.
pub fn write_checkpoint(
    dir: &Path,
    settings: &RunSettings,
    progress: &Progress,
    state: &LearnerSnapshot,
    wall_s: f64,
) -> Result<(), RunError> {
    let header = Header {
        settings: settings.clone(),
        progress: progress.clone(),
        learner: state.name.clone(),
        learner_meta: state.meta.clone(),
        body_len: state.body.len() as u64,
        wall_s,
    };
    let mut rest = serde_json::to_vec(&header).expect("checkpoint header serialises");
    rest.push(b'\n');
    rest.extend_from_slice(&state.body);
    let mut bytes = format!("{CHECKPOINT_MAGIC}\n{:016x}\n", crate::io::fnv1a64(&rest)).into_bytes();
    bytes.extend_from_slice(&rest);
    Ok(crate::io::write_atomic(&dir.join(CHECKPOINT_FILE), &bytes)?)
}

/// Reads `dir`'s checkpoint; `None` when there is none. Verifies magic and
/// checksum, so a damaged file is refused, never half-used.
pub fn read_checkpoint(dir: &Path) -> Result<Option<SavedRun>, RunError> {
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(damaged(&path, e.to_string())),
    };
    let mut lines = bytes.splitn(3, |&b| b == b'\n');
    let (magic, sum, rest) = (lines.next().unwrap_or_default(), lines.next(), lines.next());
    if magic != CHECKPOINT_MAGIC.as_bytes() {
        return Err(damaged(&path, "not an omni-keeper checkpoint".into()));
    }
    let (Some(sum), Some(rest)) = (sum, rest) else { return Err(damaged(&path, "cut short".into())) };
    let found = format!("{:016x}", crate::io::fnv1a64(rest));
    if sum != found.as_bytes() {
        return Err(damaged(&path, "checksum mismatch".into()));
    }
    let end = rest.iter().position(|&b| b == b'\n').ok_or_else(|| damaged(&path, "no header".into()))?;
    let header: Header = serde_json::from_slice(&rest[..end]).map_err(|e| damaged(&path, e.to_string()))?;
    let body = rest[end + 1..].to_vec();
    if body.len() as u64 != header.body_len {
        return Err(damaged(&path, format!("{} body bytes, header says {}", body.len(), header.body_len)));
    }
    Ok(Some(SavedRun {
        settings: header.settings,
        progress: header.progress,
        learner: LearnerSnapshot { name: header.learner, meta: header.learner_meta, body },
        wall_s: header.wall_s,
    }))
}

fn damaged(path: &Path, message: String) -> RunError {
    RunError::Damaged { path: path.display().to_string(), message }
}

/// Refuses to resume `saved` with settings `now` unless every setting is
/// the same, naming the first that differs and both values.
pub fn check_same_run(dir: &Path, saved: &RunSettings, now: &RunSettings) -> Result<(), RunError> {
    let to = |s: &RunSettings| serde_json::to_value(s).expect("settings serialise");
    match first_difference(String::new(), &to(saved), &to(now)) {
        None => Ok(()),
        Some((field, saved, now)) => Err(RunError::Mismatch { dir: dir.display().to_string(), field, saved, now }),
    }
}

/// The first path (`a.b[2].c`) at which `a` and `b` differ, with both values.
fn first_difference(path: String, a: &Value, b: &Value) -> Option<(String, String, String)> {
    let join = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let none = Value::Null;
                first_difference(join(k), x.get(k).unwrap_or(&none), y.get(k).unwrap_or(&none))
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).enumerate().find_map(|(i, (p, q))| first_difference(format!("{path}[{i}]"), p, q))
        }
        _ if a == b => None,
        _ => Some((path, a.to_string(), b.to_string())),
    }
}

/// `dir`'s run summary for people, from a checkpoint.
pub fn run_info(settings: &RunSettings, progress: Option<&Progress>, wall_s: f64) -> RunInfo {
    RunInfo {
        learner: settings.learner.clone(),
        attention: settings.attention,
        obs: settings.obs,
        size: settings.size,
        envs: settings.envs,
        options: settings.options.clone(),
        trials_done: progress.map_or(0, |p| p.trials_done),
        steps: progress.map_or(0, |p| p.steps),
        wall_s,
        adapter: settings.adapter.clone(),
        backend: settings.backend.clone(),
        final_success: progress.and_then(|p| p.curve.last()).map(|p| p.success),
    }
}

/// Rewrites the views of a checkpoint from the learner's `state`: the paper
/// learner's Q-table, the curve CSV and `run.json`.
pub fn write_views(
    dir: &Path,
    info: &RunInfo,
    state: &LearnerSnapshot,
    curve: &[CurvePoint],
    config: &crate::learn::LearnConfig,
) -> Result<(), RunError> {
    if state.name == crate::learn::paper::NAME {
        let agent = crate::learn::QLearner::restore(state, config.clone())?;
        let meta = crate::learn::QMeta { attention: info.attention, trials: info.trials_done, config: config.clone() };
        crate::learn::save_q(&dir.join(QTABLE_FILE), &agent.table, &meta)?;
    }
    write_curve_csv(&dir.join(CURVE_CSV), curve)?;
    Ok(crate::io::save_json(&dir.join(RUN_JSON), info)?)
}

/// What to do with a folder that already holds a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it (neither `--resume` nor `--force`).
    Refuse,
    /// Continue it from its checkpoint, same settings only (`--resume`).
    Resume,
    /// Start over, replacing it (`--force`).
    Replace,
}

impl Existing {
    /// From the `--resume` and `--force` flags; both together are refused.
    pub fn from_flags(resume: bool, force: bool) -> Result<Self, RunError> {
        match (resume, force) {
            (true, true) => Err(RunError::ResumeAndForce),
            (true, false) => Ok(Existing::Resume),
            (false, true) => Ok(Existing::Replace),
            (false, false) => Ok(Existing::Refuse),
        }
    }
}

/// The result of [`train_in_folder`].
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
    /// Checkpoint at least this often ([`TrainConfig::checkpoint_every_s`]).
    every: Duration,
    /// When the last checkpoint was written, and how long it took.
    last: Instant,
    last_cost: Duration,
}

/// A checkpoint after an evaluation point waits until this many times the
/// last one's cost has passed: checkpoints then take at most about 1/20 of
/// the run however often it evaluates, while their size grows with the curve.
const CHECKPOINT_COST_SHARE: u32 = 20;

impl TrainMonitor for Checkpointer<'_> {
    fn trial_done(&mut self, trials: u64, _total: u64) {
        self.bar.set_position(trials);
    }

    fn evaluated(&mut self, p: &CurvePoint) {
        self.bar.set_message(format!("success {:.3}", p.success));
    }

    fn checkpoint_due(&mut self, evaluated: bool) -> bool {
        let since = self.last.elapsed();
        since >= self.every || (evaluated && since >= self.last_cost * CHECKPOINT_COST_SHARE)
    }

    fn checkpoint(&mut self, c: &Checkpoint<'_>) -> Result<(), TrainError> {
        let begun = Instant::now();
        let written = self.write(c);
        (self.last, self.last_cost) = (Instant::now(), begun.elapsed());
        written
    }

    fn should_stop(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

impl Checkpointer<'_> {
    fn write(&mut self, c: &Checkpoint<'_>) -> Result<(), TrainError> {
        let wall_s = self.wall_before + self.started.elapsed().as_secs_f64();
        let io = |e: RunError| TrainError::Checkpoint(e.to_string());
        // The learner is serialised once; the checkpoint first: it alone is
        // the run; the views follow it.
        let state = c.learner.snapshot();
        write_checkpoint(self.dir, &self.settings, c.progress, &state, wall_s).map_err(io)?;
        self.info = run_info(&self.settings, Some(c.progress), wall_s);
        write_views(self.dir, &self.info, &state, &c.progress.curve, &self.settings.scene.learning).map_err(io)
    }
}

/// Trains one learner with `config` and checkpoints into `out` (the whole
/// state, one atomic file) at least every `config.checkpoint_every_s`, after
/// evaluation points where that costs under 1/20 of the time, when stopped
/// and at the end, so an interrupt loses at most the checkpoint interval and
/// a resumed run ends with the bytes of the uninterrupted one. `stop` is
/// polled every frame (set it from a Ctrl-C handler); `progress` draws a
/// progress bar on stderr.
pub fn train_in_folder(
    ctx: Option<&GpuContext>,
    config: &TrainConfig,
    out: &Path,
    existing: Existing,
    stop: &AtomicBool,
    progress: bool,
) -> Result<TrainOutcome, RunError> {
    crate::io::check_inputs_outside(config.scene.as_deref().map(|s| ("--scene", s)), out)?;
    let opts = config.options()?;
    let scene = config.load_scene()?;
    let attention = config.attention.is_on();
    // Checked before anything is written.
    config.check_envs()?;
    let mut env = VecEnv::new(ctx, &scene, config.obs, attention, config.envs)?;
    let mut eval_env = VecEnv::new(ctx, &scene, config.obs, attention, config.envs.min(opts.eval_trials))?;
    let renders = ctx.filter(|_| config.obs.renders());
    let settings = RunSettings {
        learner: config.learner.name().to_string(),
        attention,
        obs: config.obs,
        size: config.size,
        envs: config.envs,
        options: opts.clone(),
        adapter: renders.map(|c| c.summary().name),
        backend: renders.map(|c| c.summary().backend),
        scene: scene.clone(),
    };
    let dir = out.display().to_string();
    // One writer per run folder: a second run would overwrite this one's
    // checkpoint with its own.
    let _lock = crate::io::create_locked_folder(out)?;
    let force = existing == Existing::Replace;
    let saved = if force { None } else { read_checkpoint(out)? };
    let saved = match (saved, existing == Existing::Resume) {
        (Some(s), true) => {
            check_same_run(out, &s.settings, &settings)?;
            Some(s)
        }
        (Some(s), false) => {
            return Err(RunError::Exists { dir, done: s.progress.trials_done, total: s.settings.options.trials });
        }
        (None, true) => return Err(RunError::NoCheckpoint { dir }),
        (None, false) => {
            if !force && [QTABLE_FILE, RUN_JSON, CURVE_CSV].iter().any(|f| out.join(f).exists()) {
                return Err(RunError::Exists { dir, done: 0, total: opts.trials });
            }
            None
        }
    };
    let n_states = scene.state.num_states(attention);
    let learner = match &saved {
        Some(s) => restore_learner(&s.learner, &scene)?,
        None => new_learner(config.learner, n_states, &scene)?,
    };
    let wall_before = saved.as_ref().map_or(0.0, |s| s.wall_s);
    let info = run_info(&settings, saved.as_ref().map(|s| &s.progress), wall_before);
    let label = format!("attention {}", config.attention);
    let bar = if progress { indicatif::ProgressBar::new(opts.trials) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} trials {msg} ({elapsed} / ~{eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{label:<13}"));
    bar.set_position(info.trials_done);
    let mut monitor = Checkpointer {
        dir: out,
        settings,
        wall_before,
        started: Instant::now(),
        info,
        stop,
        bar,
        every: Duration::try_from_secs_f64(config.checkpoint_every_s).unwrap_or(Duration::MAX),
        last: Instant::now(),
        last_cost: Duration::ZERO,
    };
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
            return Err(RunError::Interrupted { trial: monitor.info.trials_done, dir });
        }
        Err(e) => return Err(e.into()),
    };
    let points = trained.curve.iter().map(|p| (p.trial as f64, p.success)).collect();
    crate::plot::line_chart(
        &out.join(CURVE_PNG),
        &format!("Greedy success rate on {} fixed starts ({label}, seed {})", opts.eval_trials, config.seed),
        "training trials",
        "success rate",
        &[crate::plot::Series::new(label, points)],
    )?;
    Ok(TrainOutcome { curve: trained.curve, info: monitor.info })
}
