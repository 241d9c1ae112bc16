//! The `tiles` keeper: linear SARSA(λ) on tile-coded camera cues.
//!
//! The paper's learner ([`crate::learn`]) sees 8 sectors of 45° and a few
//! change flags; this one sees the same camera more finely. Each frame
//! [`cues`] turns the image features and the focal length into ground
//! positions of ball and goal in the robot's frame (the mirror's inverse
//! projection) and their rates of change over the last few frames; [`coder`]
//! covers those inputs with offset grids, and the action values are linear
//! in the active tiles:
//!
//! `Q(x, a) = Σ_{tiles i active for x} w[i, a]`.
//!
//! Learning is SARSA(λ) with replacing traces (Sutton & Barto §12.7): a
//! decision is held for [`TileConfig::hold_frames`] frames, its reward
//! summed, and at the next decision
//! `δ = R + γ Q(x', a') − Q(x, a)` (`δ = R − Q(x, a)` at the end of a trial) moves
//! every traced tile by `α/n · δ · e`, `n` the active tiles per input, `e` the
//! trace, which decays by `γλ` per decision and is reset to 1 where a tile
//! is active again. Nothing of the simulator's world state is read: only
//! [`Observation`]s.

pub mod coder;
pub mod cues;
pub mod file;

use std::collections::VecDeque;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::env::Observation;
use crate::learn::{LearnConfig, N_ACTIONS};
use crate::scene::Scene;
use coder::{Group, MAX_ACTIVE, Range, TileCoder};
use cues::{
    ANGLE_RATE, BALL_BEARING, BALL_DISTANCE, BALL_GOAL_ANGLE, CueReader, DISTANCE_RATE, GOAL_DISTANCE, History,
    N_INPUTS,
};

/// What can go wrong with the tile keeper.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TileError {
    /// A setting is out of range or the groups do not fit the inputs.
    #[error("tile keeper settings: {0}")]
    Config(String),
    /// A keeper file could not be read or written, or does not fit.
    #[error(transparent)]
    File(#[from] file::FileError),
}

/// Settings of the tile keeper; [`TileConfig::default`] is the one README
/// reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TileConfig {
    /// Offset grids per group.
    pub tilings: u32,
    /// Range of each input ([`cues`] order).
    pub ranges: [Range; N_INPUTS],
    /// Input groups, each tiled on its own.
    pub groups: Vec<Group>,
    /// Step size, shared by the active tiles (each moves by α / n).
    pub alpha: f64,
    /// Discount per decision.
    pub gamma: f64,
    /// Trace decay λ.
    pub lambda: f64,
    /// Frames a decision is held (1: a decision every frame).
    pub hold_frames: u32,
    /// Frames over which the rates are measured (≥ 2; longer smooths pixel
    /// noise, shorter reacts faster).
    pub rate_frames: u32,
    /// Traces below this are dropped.
    pub trace_cutoff: f64,
    /// ε at the first trial.
    pub epsilon_start: f64,
    /// ε after the decay.
    pub epsilon_end: f64,
    /// Fraction of the trials over which ε falls linearly.
    pub epsilon_decay_fraction: f64,
}

impl Default for TileConfig {
    fn default() -> Self {
        let angle = Range { lo: -std::f64::consts::PI, hi: std::f64::consts::PI, periodic: true };
        let mm = |hi| Range { lo: 0.0, hi, periodic: false };
        let mut ranges = [angle; N_INPUTS];
        ranges[BALL_DISTANCE] = mm(3000.0);
        ranges[GOAL_DISTANCE] = mm(3000.0);
        ranges[ANGLE_RATE] = Range { lo: -1.0, hi: 1.0, periodic: false };
        ranges[DISTANCE_RATE] = Range { lo: -800.0, hi: 400.0, periodic: false };
        let g = |inputs: &[usize], intervals: &[u32]| Group { inputs: inputs.to_vec(), intervals: intervals.to_vec() };
        Self {
            tilings: 8,
            ranges,
            groups: vec![
                g(&[BALL_BEARING, BALL_GOAL_ANGLE, BALL_DISTANCE], &[12, 12, 6]),
                g(&[BALL_GOAL_ANGLE, ANGLE_RATE, BALL_DISTANCE], &[12, 6, 6]),
                g(&[BALL_BEARING, BALL_GOAL_ANGLE, GOAL_DISTANCE], &[12, 12, 5]),
                g(&[BALL_BEARING, ANGLE_RATE, DISTANCE_RATE], &[12, 6, 4]),
            ],
            alpha: 0.2,
            gamma: 0.98,
            lambda: 0.8,
            hold_frames: 3,
            rate_frames: 4,
            trace_cutoff: 0.02,
            epsilon_start: 0.3,
            epsilon_end: 0.02,
            epsilon_decay_fraction: 0.6,
        }
    }
}

impl TileConfig {
    /// Checks every setting (the groups when the coder is built).
    pub fn validate(&self) -> Result<TileCoder, TileError> {
        let bad = |k: &str, v: f64, why: &str| Err(TileError::Config(format!("{k} = {v} {why}")));
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad("alpha", self.alpha, "must be in (0, 1]");
        }
        for (k, v) in [("gamma", self.gamma), ("lambda", self.lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(k, v, "must be in [0, 1]");
            }
        }
        if !(self.trace_cutoff > 0.0 && self.trace_cutoff < 1.0) {
            return bad("trace_cutoff", self.trace_cutoff, "must be in (0, 1)");
        }
        if self.hold_frames == 0 {
            return bad("hold_frames", 0.0, "must be at least 1");
        }
        if !(2..=60).contains(&self.rate_frames) {
            return bad("rate_frames", self.rate_frames as f64, "must be in 2..=60");
        }
        // ε settings: the paper learner's rules.
        self.epsilon_schedule().validate().map_err(|e| TileError::Config(e.to_string()))?;
        TileCoder::new(self.ranges, &self.groups, self.tilings)
    }

    /// The ε schedule as the paper learner's [`LearnConfig`] (its other
    /// fields at their defaults), so both decay alike.
    fn epsilon_schedule(&self) -> LearnConfig {
        LearnConfig {
            epsilon_start: self.epsilon_start,
            epsilon_end: self.epsilon_end,
            epsilon_decay_fraction: self.epsilon_decay_fraction,
            ..LearnConfig::default()
        }
    }

    /// ε for trial `trial` of `total` (as [`LearnConfig::epsilon`]).
    pub fn epsilon(&self, trial: u64, total: u64) -> f64 {
        self.epsilon_schedule().epsilon(trial, total)
    }
}

/// The active tiles of one decision.
#[derive(Debug, Clone, Copy)]
struct Tiles {
    ids: [u32; MAX_ACTIVE],
    n: usize,
}

impl Tiles {
    fn as_slice(&self) -> &[u32] {
        &self.ids[..self.n]
    }
}

/// A decision being held.
#[derive(Debug, Clone, Copy)]
struct Held {
    tiles: Tiles,
    action: usize,
    /// Reward summed while held.
    reward: f64,
    /// Frames it has been acted on.
    frames: u32,
}

/// A past decision in the eligibility trace.
#[derive(Debug, Clone, Copy)]
struct Traced {
    tiles: Tiles,
    action: usize,
    trace: f64,
    /// Bit `k`: tile `k` still carries this trace (a later decision with
    /// the same tile at position `k` replaced it).
    live: u64,
}

/// One environment's side of the keeper: its recent cues, its held
/// decision and its trace.
#[derive(Debug, Clone, Default)]
pub struct Slot {
    history: History,
    held: Option<Held>,
    trace: VecDeque<Traced>,
}

impl Slot {
    /// Forgets the trial (history, held decision, trace).
    pub fn clear(&mut self) {
        self.history.clear();
        self.held = None;
        self.trace.clear();
    }
}

/// The keeper: settings, tile coder, cue reader and the weights
/// `w[tile · 9 + action]`.
#[derive(Debug, Clone)]
pub struct TileKeeper {
    config: TileConfig,
    coder: TileCoder,
    cues: CueReader,
    weights: Vec<f32>,
    updates: u64,
}

impl TileKeeper {
    /// A keeper with all weights 0, reading cues with `scene`'s camera.
    pub fn new(config: TileConfig, scene: &Scene) -> Result<Self, TileError> {
        let coder = config.validate()?;
        let weights = vec![0.0; coder.tiles() * N_ACTIONS];
        Ok(Self { config, coder, cues: CueReader::new(scene), weights, updates: 0 })
    }

    /// A keeper from saved weights (checked against the coder's size).
    pub fn with_weights(config: TileConfig, scene: &Scene, weights: Vec<f32>) -> Result<Self, TileError> {
        let mut k = Self::new(config, scene)?;
        if weights.len() != k.weights.len() {
            return Err(TileError::Config(format!(
                "{} weights for a coder of {} tiles × {N_ACTIONS} actions = {}",
                weights.len(),
                k.coder.tiles(),
                k.weights.len()
            )));
        }
        k.weights = weights;
        Ok(k)
    }

    pub fn config(&self) -> &TileConfig {
        &self.config
    }

    /// The weights, `w[tile · 9 + action]`.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// TD updates made so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// A fresh slot per environment.
    pub fn slots(&self, n: usize) -> Vec<Slot> {
        vec![Slot::default(); n]
    }

    fn tiles(&self, slot: &Slot) -> Tiles {
        let mut v = Vec::with_capacity(MAX_ACTIVE);
        self.coder.active(&slot.history.inputs(self.cues.dt_s()), &mut v);
        let mut ids = [0; MAX_ACTIVE];
        ids[..v.len()].copy_from_slice(&v);
        Tiles { ids, n: v.len() }
    }

    /// `Q(x, a)` for every action.
    fn values(&self, tiles: &Tiles) -> [f64; N_ACTIONS] {
        let mut q = [0.0f32; N_ACTIONS];
        for &t in tiles.as_slice() {
            let w = &self.weights[t as usize * N_ACTIONS..][..N_ACTIONS];
            for (q, w) in q.iter_mut().zip(w) {
                *q += w;
            }
        }
        q.map(f64::from)
    }

    /// This frame's action for the environment of `slot` having observed
    /// `obs`: the held one, or a new ε-greedy decision (ties broken at random
    /// through `rng`), learning from the decision it ends.
    pub fn act_learning<R: Rng + ?Sized>(
        &mut self,
        slot: &mut Slot,
        obs: &Observation,
        epsilon: f64,
        rng: &mut R,
    ) -> usize {
        if let Some(a) = self.hold(slot, obs) {
            return a;
        }
        let tiles = self.tiles(slot);
        let q = self.values(&tiles);
        let action = if rng.random::<f64>() < epsilon {
            rng.random_range(0..N_ACTIONS)
        } else {
            let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let ties: Vec<usize> = (0..N_ACTIONS).filter(|&a| q[a] == m).collect();
            ties[if ties.len() > 1 { rng.random_range(0..ties.len()) } else { 0 }]
        };
        if let Some(h) = slot.held.take() {
            self.learn(slot, h, Some(q[action]));
        }
        slot.held = Some(Held { tiles, action, reward: 0.0, frames: 1 });
        action
    }

    /// This frame's greedy action (ties to the lowest index), without
    /// learning: for evaluation and replays.
    pub fn act_greedy(&self, slot: &mut Slot, obs: &Observation) -> usize {
        if let Some(a) = self.hold(slot, obs) {
            return a;
        }
        let q = self.values(&self.tiles(slot));
        let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let action = q.iter().position(|&v| v == m).unwrap_or(0);
        slot.held = Some(Held { tiles: Tiles { ids: [0; MAX_ACTIVE], n: 0 }, action, reward: 0.0, frames: 1 });
        action
    }

    /// Records the frame's cue; the held action if it is still to be held.
    fn hold(&self, slot: &mut Slot, obs: &Observation) -> Option<usize> {
        let keep = self.config.rate_frames as usize + 1;
        slot.history.push(self.cues.read(&obs.features, obs.focal_mm), keep);
        let h = slot.held.as_mut()?;
        (h.frames < self.config.hold_frames).then(|| {
            h.frames += 1;
            h.action
        })
    }

    /// The reward of the step just taken in `slot`'s environment; `done` if
    /// the trial ended (learn from the last decision, forget the trial).
    pub fn observe_learning(&mut self, slot: &mut Slot, reward: f64, done: bool) {
        if let Some(h) = slot.held.as_mut() {
            h.reward += reward;
        }
        if done {
            if let Some(h) = slot.held.take() {
                self.learn(slot, h, None);
            }
            slot.clear();
        }
    }

    /// The SARSA(λ) update for the held decision `h` ending with the value
    /// `next` of the new decision (`None`: the trial ended).
    fn learn(&mut self, slot: &mut Slot, h: Held, next: Option<f64>) {
        let c = &self.config;
        let n = h.tiles.n;
        let q = self.values(&h.tiles)[h.action];
        let delta = h.reward + next.map_or(0.0, |v| c.gamma * v) - q;
        // Replacing traces: this decision's tiles take over from older
        // entries with the same tile (same position, so the same group and
        // tiling), whatever their action.
        for old in slot.trace.iter_mut() {
            for k in 0..n {
                if old.tiles.ids[k] == h.tiles.ids[k] {
                    old.live &= !(1u64 << k);
                }
            }
        }
        let all = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        slot.trace.push_front(Traced { tiles: h.tiles, action: h.action, trace: 1.0, live: all });
        let step = (c.alpha / n as f64 * delta) as f32;
        for t in &slot.trace {
            let s = step * t.trace as f32;
            for k in 0..n {
                if t.live >> k & 1 == 1 {
                    self.weights[t.tiles.ids[k] as usize * N_ACTIONS + t.action] += s;
                }
            }
        }
        let decay = c.gamma * c.lambda;
        let cutoff = c.trace_cutoff;
        slot.trace.retain_mut(|t| {
            t.trace *= decay;
            t.trace >= cutoff && t.live != 0
        });
        self.updates += 1;
    }
}
