//! The learners (docs/design.md §9 and beyond): what every learner sees of a frame
//! ([`Percept`]: the camera's features and the paper's quantized state, never
//! the world), the [`Learner`] trait the training loop drives, and the
//! learners by name. [`paper`] is the paper's tabular Q-learner, on the
//! [`qtable`] it learns and saves; [`tiles`] learns SARSA(λ) on finer,
//! tile-coded camera cues.
//!
//! Randomness only enters through the rng passed to each call, so a learner
//! is deterministic for a seed.

pub mod paper;
pub mod qtable;
pub mod tiles;

use rand::RngCore;

use crate::quantize::ImageFeatures;
use crate::scene::Scene;
pub use crate::scene::{DecisionMode, LearnConfig};
pub use paper::QLearner;
pub use qtable::{Q_MAGIC, QMeta, QTable, load_q, save_q};

/// Number of actions: (left, right) wheel command ∈ {forward, stop,
/// backward}² (docs/design.md §7); [`crate::sim::Action`] spells them out.
pub const N_ACTIONS: usize = 9;

/// What can go wrong in learning and with Q-table files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A learning parameter is out of range.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The Q-table file does not exist.
    #[error("Q-table file {path} not found")]
    Missing { path: String },
    /// Reading the file failed.
    #[error("Q-table file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Writing the file (or its temporary sibling) failed.
    #[error(transparent)]
    Write(#[from] crate::io::IoError),
    /// The file does not start with the magic line.
    #[error("{path} is not an omni-keeper Q-table (it starts with {found})")]
    BadMagic { path: String, found: String },
    /// The header line is missing or not valid.
    #[error("Q-table file {path}: bad header: {message}")]
    BadHeader { path: String, message: String },
    /// The value block is not `n_states · n_actions · 8` bytes long.
    #[error(
        "Q-table file {path}: {found} value bytes, header says {expected} ({n_states} states × {n_actions} actions × 8)"
    )]
    WrongSize { path: String, expected: u64, found: u64, n_states: usize, n_actions: usize },
    /// The values do not match the header's checksum, or one is not finite.
    #[error("Q-table file {path} is corrupt: {message}")]
    Corrupt { path: String, message: String },
    /// A table does not fit the state space it is used with.
    #[error(
        "Q-table has {found_states} states × {found_actions} actions, expected {expected_states} × {expected_actions}"
    )]
    Shape { expected_states: usize, expected_actions: usize, found_states: usize, found_actions: usize },
    /// No learner has this name.
    #[error("unknown learner {name:?}: choose one of {}", LearnerKind::ALL.map(LearnerKind::name).join(", "))]
    UnknownLearner { name: String },
    /// A saved learner state does not fit (damaged or from another version).
    #[error("saved {name} learner state is unusable: {message}")]
    BadState { name: String, message: String },
}

impl LearnConfig {
    /// ε for trial `trial` (0-based) of `total` trials: linear from
    /// `epsilon_start` at trial 0 to `epsilon_end` at
    /// `epsilon_decay_fraction · total`, constant after.
    pub fn epsilon(&self, trial: u64, total: u64) -> f64 {
        let progress = if total == 0 { 1.0 } else { trial as f64 / total as f64 };
        let k =
            if self.epsilon_decay_fraction <= 0.0 { 1.0 } else { (progress / self.epsilon_decay_fraction).min(1.0) };
        self.epsilon_start + (self.epsilon_end - self.epsilon_start) * k
    }
}

/// What a learner sees of one frame: the camera's features and the paper's
/// quantized state of them, never the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percept {
    /// The docs/design.md §8 state index of this frame.
    pub state: usize,
    /// This frame's image features.
    pub features: ImageFeatures,
    /// The previous frame's features in this trial; `None` on its first frame.
    pub prev: Option<ImageFeatures>,
    /// Focal length the frame was taken with (mm): with attention on, the
    /// servo's, and so a measure of the ball's distance.
    pub focal_mm: f64,
}

/// A learner the training loop drives. Several environments share one
/// learner; each has a *slot* for its trial in flight (a held decision,
/// traces). Per frame the loop calls [`Learner::act`], steps, then
/// [`Learner::observe`] with the step's reward.
pub trait Learner: Send {
    /// The learner's name (`--learner`, run folders).
    fn name(&self) -> &'static str;
    /// Makes room for `n` slots.
    fn set_slots(&mut self, n: usize);
    /// The action for `slot`'s `frame`, exploring with probability
    /// `epsilon`; learns from the slot's previous decision where it ended.
    fn act(&mut self, slot: usize, frame: &Percept, epsilon: f64, rng: &mut dyn RngCore) -> usize;
    /// The reward of `slot`'s last step; `done` ends its trial.
    fn observe(&mut self, slot: usize, reward: f64, done: bool);
    /// The greedy action for `frame` (evaluation): deterministic, no learning.
    fn greedy(&self, frame: &Percept) -> usize;
    /// The greedy action for evaluation slot `slot`'s `frame`: as
    /// [`Learner::greedy`] for a learner that decides from this frame and the
    /// previous one alone; one that looks further back or holds decisions
    /// keeps that memory per evaluation slot, apart from the training slots.
    fn greedy_in(&self, _slot: usize, frame: &Percept) -> usize {
        self.greedy(frame)
    }
    /// Evaluation slot `slot`'s trial ended: forget its memory.
    fn greedy_done(&self, _slot: usize) {}
    /// Forgets every slot's trial in flight without learning from it.
    fn abandon_trials(&mut self);
    /// Number of updates made so far.
    fn updates(&self) -> u64;
    /// Everything needed to continue exactly where it stands: the learned
    /// values and every slot's trial in flight.
    fn snapshot(&self) -> LearnerSnapshot;
}

/// A learner's saved state: a small JSON part and a bulk binary part (the
/// values as raw bits, so a reload is exact).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerSnapshot {
    /// [`Learner::name`].
    pub name: String,
    /// Small things: counters, per-slot memory, shapes.
    pub meta: serde_json::Value,
    /// The learned values.
    pub body: Vec<u8>,
}

/// Which learner (`--learner`): the paper's Q-learner or the tile-coded keeper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LearnerKind {
    /// [`paper`]: tabular Q-learning on the docs/design.md §8 states.
    Paper,
    /// [`tiles`]: SARSA(λ) on tile-coded camera cues.
    Tiles,
}

impl LearnerKind {
    /// Every learner, in the order `--learner`'s help lists them.
    pub const ALL: [LearnerKind; 2] = [LearnerKind::Paper, LearnerKind::Tiles];

    /// `paper` or `tiles`: the serialised and command-line name.
    pub fn name(self) -> &'static str {
        match self {
            LearnerKind::Paper => paper::NAME,
            LearnerKind::Tiles => tiles::NAME,
        }
    }
}

crate::names::named_setting!(LearnerKind, "learner");

/// A fresh learner of `kind` for a state space of `n_states` (the
/// docs/design.md §8 quantizer's) with the scene's learning settings (and,
/// for `tiles`, its camera and the default [`tiles::TileConfig`]).
pub fn new_learner(kind: LearnerKind, n_states: usize, scene: &Scene) -> Result<Box<dyn Learner>, LearnError> {
    match kind {
        LearnerKind::Paper => Ok(Box::new(QLearner::new(n_states, scene.learning.clone())?)),
        LearnerKind::Tiles => Ok(Box::new(tiles::TileKeeper::new(tiles::TileConfig::default(), scene)?)),
    }
}

/// A learner continuing from `state` (written by [`Learner::snapshot`])
/// on `scene`.
pub fn restore_learner(state: &LearnerSnapshot, scene: &Scene) -> Result<Box<dyn Learner>, LearnError> {
    match state.name.parse::<LearnerKind>() {
        Ok(LearnerKind::Paper) => Ok(Box::new(QLearner::restore(state, scene.learning.clone())?)),
        Ok(LearnerKind::Tiles) => Ok(Box::new(tiles::TileKeeper::restore(state, scene)?)),
        Err(_) => Err(LearnError::UnknownLearner { name: state.name.clone() }),
    }
}
