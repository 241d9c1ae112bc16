//! The learning loop (docs/design.md §9): Q-learning on quantized image features over a
//! [`VecEnv`], greedy evaluation on a fixed set of starts, and the paper's
//! with/without attention comparison. [`config`] holds the one training
//! configuration and its defaults, [`folder`] a run in a folder
//! (checkpoints, resume, the files a run leaves).
//!
//! Determinism: for a given seed, scene, batch size and backend, a run is
//! reproducible. The environments are processed in index order every frame,
//! and all randomness comes from one ChaCha12 stream (rand's `StdRng`) seeded
//! with the run's seed. Evaluation starts come from their own seed
//! ([`EVAL_SEED`]), the same at every evaluation point and for both learners,
//! so curves are comparable.
//!
//! Checkpoints: after every round (one frame of all environments) in which an
//! evaluation point fell, and when stopped, the loop hands its whole state to
//! [`TrainMonitor::checkpoint`]: the learner with every slot's trial in
//! flight, every environment, the episode loop, the rng's position and the
//! curve ([`Progress`]). A run continued from a checkpoint takes exactly the
//! steps the uninterrupted run takes, so it ends with the same bytes.

pub mod config;
pub mod folder;

pub use config::{ConfigError, MAX_ENVS, MAX_EVAL_TRIALS, TrainConfig};

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_chacha::ChaCha12Rng;
use serde::{Deserialize, Serialize};

use crate::env::{EnvError, EnvSnapshot, VecEnv};
use crate::episode::{EpisodeRunner, Episodes, Next, RunnerSnapshot};
use crate::learn::{LearnError, Learner, Percept};
use crate::quantize::QuantizeError;
use crate::sim::{Action, Outcome, Step};

/// Seed of the fixed evaluation starts.
pub const EVAL_SEED: u64 = 0x0e7a_15ee_d000;

/// What can go wrong while training or evaluating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Learn(#[from] LearnError),
    #[error(transparent)]
    Quantize(#[from] QuantizeError),
    /// Writing a checkpoint failed.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Stopped by the user (Ctrl-C); the last checkpoint stands.
    #[error("interrupted")]
    Interrupted,
}

/// The policy an evaluation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// Greedy on the learner.
    Greedy,
    /// A uniformly random action every frame.
    Random,
    /// Both wheels stopped: the keeper stays where it starts.
    StandStill,
    /// The cheating reference keeper of [`crate::intercept`]: drives to the
    /// ball's path from the simulator's true positions, no camera.
    Intercept,
}

impl Policy {
    /// Every policy, in the order `--help` lists them.
    pub const ALL: [Policy; 4] = [Policy::Greedy, Policy::Random, Policy::StandStill, Policy::Intercept];

    /// `greedy`, `random`, `stand-still` or `intercept`: the serialised and
    /// command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Policy::Greedy => "greedy",
            Policy::Random => "random",
            Policy::StandStill => "stand-still",
            Policy::Intercept => "intercept",
        }
    }
}

crate::names::named_setting!(Policy, "policy");

/// Outcome counts of an evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    pub trials: u32,
    pub blocked: u32,
    pub goals: u32,
    pub out: u32,
    pub timeouts: u32,
}

impl EvalResult {
    fn add(&mut self, o: Outcome) {
        self.trials += 1;
        match o {
            Outcome::Blocked => self.blocked += 1,
            Outcome::Goal => self.goals += 1,
            Outcome::Out => self.out += 1,
            Outcome::Timeout => self.timeouts += 1,
            Outcome::Running => {}
        }
    }

    /// The counts of a list of outcomes (those still running not counted).
    pub fn of(outcomes: &[Outcome]) -> Self {
        let mut r = Self::default();
        outcomes.iter().filter(|o| o.is_terminal()).for_each(|&o| r.add(o));
        r
    }

    fn rate(&self, k: u32) -> f64 {
        if self.trials == 0 { 0.0 } else { k as f64 / self.trials as f64 }
    }

    /// Fraction of trials blocked.
    pub fn success_rate(&self) -> f64 {
        self.rate(self.blocked)
    }

    pub fn goal_rate(&self) -> f64 {
        self.rate(self.goals)
    }

    pub fn out_rate(&self) -> f64 {
        self.rate(self.out)
    }

    /// 95 % Wilson score interval of the success rate.
    pub fn success_ci95(&self) -> (f64, f64) {
        wilson(self.blocked, self.trials)
    }
}

/// 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p, z) = (n as f64, k as f64 / n as f64, 1.96);
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    // At k = 0 (or n) the bound is 0 (1) exactly; rounding can put it a hair
    // outside, which prints as "-0.000".
    ((c - h).clamp(0.0, 1.0), (c + h).clamp(0.0, 1.0))
}

/// Mean of `d` with its 95 % Student-t interval (`(mean, lo, hi)`); the
/// interval is unbounded for fewer than two values.
pub fn mean_ci95(d: &[f64]) -> (f64, f64, f64) {
    let n = d.len();
    if n == 0 {
        return (f64::NAN, f64::NEG_INFINITY, f64::INFINITY);
    }
    let mean = d.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NEG_INFINITY, f64::INFINITY);
    }
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let h = t975(n - 1) * (var / n as f64).sqrt();
    (mean, mean - h, mean + h)
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom.
fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=30 => T[dof - 1],
        // Beyond 30 the normal quantile with a 1/dof correction is within 0.002.
        _ => 1.960 + 2.4 / dof as f64,
    }
}

/// Area under a learning curve, normalised to a mean success rate: the
/// trapezoid rule over the evaluation points, divided by the trials spanned.
pub fn curve_auc(curve: &[CurvePoint]) -> f64 {
    match curve {
        [] => f64::NAN,
        [p] => p.success,
        _ => {
            let area: f64 =
                curve.windows(2).map(|w| (w[1].trial - w[0].trial) as f64 * (w[0].success + w[1].success) / 2.0).sum();
            area / (curve[curve.len() - 1].trial - curve[0].trial) as f64
        }
    }
}

/// Runs every start of `starts` (seeds) once with `policy` and counts the
/// outcomes. All environments of `env` work in parallel on the starts.
pub fn evaluate(
    env: &mut VecEnv,
    learner: Option<&dyn Learner>,
    policy: Policy,
    starts: &[u64],
) -> Result<EvalResult, TrainError> {
    Ok(EvalResult::of(&evaluate_each(env, learner, policy, starts)?))
}

/// [`evaluate`], returning each start's outcome (in the order of `starts`)
/// instead of the counts: for pictures of where a keeper fails.
pub fn evaluate_each(
    env: &mut VecEnv,
    learner: Option<&dyn Learner>,
    policy: Policy,
    starts: &[u64],
) -> Result<Vec<Outcome>, TrainError> {
    Ok(run_evaluation(env, learner, policy, starts)?.outcomes)
}

fn run_evaluation<'a>(
    env: &mut VecEnv,
    learner: Option<&'a dyn Learner>,
    policy: Policy,
    starts: &'a [u64],
) -> Result<Evaluation<'a>, TrainError> {
    let mut runner = EpisodeRunner::new(env)?;
    // A random policy draws from its own RNG, so every evaluation is the same.
    let mut eval = Evaluation {
        learner,
        policy,
        policy_rng: StdRng::seed_from_u64(EVAL_SEED ^ 0x5eed),
        starts,
        next: 0,
        running: vec![0; env.len()],
        outcomes: vec![Outcome::Running; starts.len()],
    };
    for i in 0..env.len() {
        if !eval.start_next(env, i)? {
            runner.retire(i);
        }
    }
    while runner.any_active() {
        runner.round(env, &mut eval)?;
    }
    Ok(eval)
}

/// The hooks of [`evaluate`].
struct Evaluation<'a> {
    learner: Option<&'a dyn Learner>,
    policy: Policy,
    policy_rng: StdRng,
    starts: &'a [u64],
    /// Index of the next start to hand out.
    next: usize,
    /// The start each environment runs.
    running: Vec<usize>,
    /// Each start's outcome.
    outcomes: Vec<Outcome>,
}

impl Evaluation<'_> {
    /// Resets environment `i` to the next start; false when none is left.
    fn start_next(&mut self, env: &mut VecEnv, i: usize) -> Result<bool, EnvError> {
        let Some(&seed) = self.starts.get(self.next) else { return Ok(false) };
        env.reset(i, &mut StdRng::seed_from_u64(seed))?;
        self.running[i] = self.next;
        self.next += 1;
        Ok(true)
    }
}

impl Episodes for Evaluation<'_> {
    type Error = TrainError;

    fn act(&mut self, env: &VecEnv, i: usize, frame: &Percept) -> usize {
        match self.policy {
            Policy::Greedy => self.learner.expect("greedy evaluation needs a learner").greedy_in(i, frame),
            Policy::Random => rand::Rng::random_range(&mut self.policy_rng, 0..crate::learn::N_ACTIONS),
            Policy::StandStill => Action::STOP.index(),
            Policy::Intercept => crate::intercept::intercept(env.field(), env.world(i)).index(),
        }
    }

    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, TrainError> {
        if !step.outcome.is_terminal() {
            return Ok(Next::Continue);
        }
        if let Some(l) = self.learner {
            l.greedy_done(i);
        }
        self.outcomes[self.running[i]] = step.outcome;
        Ok(if self.start_next(env, i)? { Next::Continue } else { Next::Retire })
    }
}

/// The fixed evaluation starts: `n` seeds derived from [`EVAL_SEED`].
pub fn eval_starts(n: usize) -> Vec<u64> {
    (0..n as u64).map(|k| EVAL_SEED.wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15))).collect()
}

/// One point of a learning curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Training trials completed.
    pub trial: u64,
    /// Greedy success rate on the evaluation starts.
    pub success: f64,
    pub goal_rate: f64,
    pub out_rate: f64,
    /// Exploration rate at this point.
    pub epsilon: f64,
    /// Environment steps taken so far (training only).
    pub steps: u64,
}

/// Options of a training run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Training trials.
    pub trials: u64,
    /// Seed of the training RNG.
    pub seed: u64,
    /// Evaluate every this many trials.
    pub eval_every: u64,
    /// Number of fixed evaluation starts.
    pub eval_trials: usize,
}

/// Hooks the caller gets during training.
pub trait TrainMonitor {
    /// After every completed trial.
    fn trial_done(&mut self, _trials: u64, _total: u64) {}
    /// After every evaluation point.
    fn evaluated(&mut self, _point: &CurvePoint) {}
    /// Between two rounds after an evaluation point, when stopped, and at the
    /// end: the whole state of the run, to save.
    fn checkpoint(&mut self, _checkpoint: &Checkpoint<'_>) -> Result<(), TrainError> {
        Ok(())
    }
    /// Polled every round: true stops training (after a checkpoint).
    fn should_stop(&self) -> bool {
        false
    }
    /// Polled every round: true asks for a checkpoint now. `evaluated` says
    /// whether an evaluation point fell since the last checkpoint; by
    /// default every one is followed by a checkpoint. The last round is
    /// always followed by one.
    fn checkpoint_due(&mut self, evaluated: bool) -> bool {
        evaluated
    }
}

/// No hooks.
pub struct Silent;
impl TrainMonitor for Silent {}

/// Where a run stands between two rounds, all but the learner: enough,
/// with the learner's own state, to continue it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// The curve so far.
    pub curve: Vec<CurvePoint>,
    /// Training trials completed.
    pub trials_done: u64,
    /// Environment steps taken.
    pub steps: u64,
    /// Whether the run has done all its trials.
    pub finished: bool,
    rng: ChaCha12Rng,
    env: EnvSnapshot,
    eval_env: EnvSnapshot,
    runner: RunnerSnapshot,
}

/// What [`TrainMonitor::checkpoint`] gets.
pub struct Checkpoint<'a> {
    pub learner: &'a dyn Learner,
    pub progress: &'a Progress,
}

/// The result of [`train`].
pub struct Trained {
    pub learner: Box<dyn Learner>,
    pub curve: Vec<CurvePoint>,
    pub trials_done: u64,
    pub steps: u64,
}

/// Trains `learner` on `env` for `opts.trials` trials, evaluating greedily on
/// `eval_env` every `eval_every` trials (and at trial 0), from the start or,
/// with `resume`, from a checkpoint of the same run (`learner` then being the
/// checkpoint's). Environments, rng and curve all continue from there.
pub fn train(
    env: &mut VecEnv,
    eval_env: &mut VecEnv,
    opts: &TrainOptions,
    mut learner: Box<dyn Learner>,
    resume: Option<&Progress>,
    monitor: &mut dyn TrainMonitor,
) -> Result<Trained, TrainError> {
    learner.set_slots(env.len());
    let mut runner = EpisodeRunner::new(env)?;
    let mut t = Training {
        learner,
        curve: Vec::new(),
        trials_done: 0,
        steps: 0,
        eval_due: false,
        schedule: env.scene().learning.clone(),
        rng: ChaCha12Rng::seed_from_u64(opts.seed),
        opts,
        eval_env,
        starts: eval_starts(opts.eval_trials),
        monitor,
    };
    match resume {
        Some(p) => {
            env.restore(&p.env)?;
            t.eval_env.restore(&p.eval_env)?;
            runner.restore(&p.runner)?;
            (t.curve, t.trials_done, t.steps) = (p.curve.clone(), p.trials_done, p.steps);
            t.rng = p.rng.clone();
        }
        None => {
            t.eval_point()?;
            // A first checkpoint soon after the start: a run killed early
            // can be resumed.
            t.eval_due = true;
            for i in 0..env.len() {
                env.reset(i, &mut t.rng)?;
            }
        }
    }
    while t.trials_done < opts.trials {
        if t.monitor.should_stop() {
            t.checkpoint(env, &runner)?;
            return Err(TrainError::Interrupted);
        }
        runner.round(env, &mut t)?;
        if t.trials_done >= opts.trials || t.monitor.checkpoint_due(t.eval_due) {
            t.eval_due = false;
            t.checkpoint(env, &runner)?;
        }
    }
    Ok(Trained { learner: t.learner, curve: t.curve, trials_done: t.trials_done, steps: t.steps })
}

/// The hooks of [`train`]: ε-greedy actions, learner updates, evaluation
/// points.
struct Training<'a> {
    learner: Box<dyn Learner>,
    curve: Vec<CurvePoint>,
    trials_done: u64,
    steps: u64,
    /// An evaluation point fell since the last checkpoint.
    eval_due: bool,
    /// The scene's learning settings, for the ε schedule.
    schedule: crate::learn::LearnConfig,
    /// Action draws and trial starts, in the order the loop makes them.
    rng: ChaCha12Rng,
    opts: &'a TrainOptions,
    eval_env: &'a mut VecEnv,
    starts: Vec<u64>,
    monitor: &'a mut dyn TrainMonitor,
}

impl Training<'_> {
    /// Evaluates the greedy policy now and adds a curve point.
    fn eval_point(&mut self) -> Result<(), TrainError> {
        let r = evaluate(self.eval_env, Some(&*self.learner), Policy::Greedy, &self.starts)?;
        let p = CurvePoint {
            trial: self.trials_done,
            success: r.success_rate(),
            goal_rate: r.goal_rate(),
            out_rate: r.out_rate(),
            epsilon: self.schedule.epsilon(self.trials_done, self.opts.trials),
            steps: self.steps,
        };
        self.curve.push(p);
        self.monitor.evaluated(&p);
        Ok(())
    }

    /// Hands the whole state to the monitor (between rounds only).
    fn checkpoint(&mut self, env: &VecEnv, runner: &EpisodeRunner) -> Result<(), TrainError> {
        let progress = Progress {
            curve: self.curve.clone(),
            trials_done: self.trials_done,
            steps: self.steps,
            finished: self.trials_done >= self.opts.trials,
            rng: self.rng.clone(),
            env: env.snapshot(),
            eval_env: self.eval_env.snapshot(),
            runner: runner.snapshot(),
        };
        self.monitor.checkpoint(&Checkpoint { learner: &*self.learner, progress: &progress })
    }
}

impl Episodes for Training<'_> {
    type Error = TrainError;

    fn act(&mut self, _: &VecEnv, i: usize, frame: &Percept) -> usize {
        let eps = self.schedule.epsilon(self.trials_done, self.opts.trials);
        self.learner.act(i, frame, eps, &mut self.rng)
    }

    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, TrainError> {
        self.steps += 1;
        let done = step.outcome.is_terminal();
        self.learner.observe(i, step.reward, done);
        if !done {
            return Ok(Next::Continue);
        }
        self.trials_done += 1;
        let (done_trials, total) = (self.trials_done, self.opts.trials);
        self.monitor.trial_done(done_trials, total);
        env.reset(i, &mut self.rng)?;
        if done_trials % self.opts.eval_every == 0 || done_trials == total {
            self.eval_point()?;
            self.eval_due = true;
        }
        if done_trials >= total {
            // Trials still running in other environments are not counted.
            self.learner.abandon_trials();
            return Ok(Next::Stop);
        }
        Ok(Next::Continue)
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn wilson_bounds_stay_inside_0_1() {
        for n in [1u32, 7, 200, 1000, 100_000] {
            for k in [0, n] {
                let (lo, hi) = wilson(k, n);
                assert!((0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi), "k {k} n {n}: {lo} {hi}");
                assert!(!format!("{lo:.3}").starts_with('-'), "k {k} n {n}: {lo:.3}");
            }
        }
    }

    use super::*;

    #[test]
    fn t_interval_matches_a_hand_example() {
        // d = 1..5: mean 3, sd √2.5, t(4) = 2.776: ±2.776·√(2.5/5) = ±1.963.
        let (m, lo, hi) = mean_ci95(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((m - 3.0).abs() < 1e-12 && (hi - m - 1.963).abs() < 1e-3 && (m - lo - 1.963).abs() < 1e-3);
        assert!(mean_ci95(&[0.4]).1.is_infinite());
        assert!((t975(200) - 1.972).abs() < 0.002);
    }

    #[test]
    fn auc_is_the_mean_rate_under_the_curve() {
        let p = |trial, success| CurvePoint { trial, success, goal_rate: 0.0, out_rate: 0.0, epsilon: 0.0, steps: 0 };
        // 0.2 → 0.4 over 0..100, then 0.4 flat to 300: (30 + 80) / 300.
        let auc = curve_auc(&[p(0, 0.2), p(100, 0.4), p(300, 0.4)]);
        assert!((auc - 110.0 / 300.0).abs() < 1e-12, "{auc}");
    }

    #[test]
    fn wilson_interval_brackets_the_rate() {
        let (lo, hi) = wilson(30, 100);
        assert!(lo < 0.3 && hi > 0.3 && (lo - 0.219).abs() < 0.002 && (hi - 0.396).abs() < 0.002, "{lo} {hi}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }
}
