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
//! is active again. Exploration is ε-greedy on the scene's `[learning]`
//! schedule, as for the paper's learner. Nothing of the simulator's world
//! state is read: only each [`Percept`]'s features and focal length.
//!
//! Evaluation runs the same policy as training: each evaluation slot
//! ([`Learner::greedy_in`]) keeps its own recent frames and held decision.
//! The whole state (weights, every slot's trial in flight) is saved in the
//! run's checkpoint ([`Learner::snapshot`]); a restored keeper continues
//! exactly.

pub mod coder;
pub mod cues;

use std::collections::VecDeque;
use std::sync::Mutex;

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use super::{LearnError, Learner, LearnerSnapshot, N_ACTIONS, Percept};
use crate::scene::Scene;
use coder::{Group, MAX_ACTIVE, Range, TileCoder};
use cues::{
    ANGLE_RATE, BALL_BEARING, BALL_DISTANCE, BALL_GOAL_ANGLE, CueReader, DISTANCE_RATE, GOAL_DISTANCE, History,
    N_INPUTS,
};

/// The tile keeper's name (`--learner tiles`).
pub const NAME: &str = "tiles";

/// What can go wrong with the tile keeper's settings.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TileError {
    /// A setting is out of range or the groups do not fit the inputs.
    #[error("tile keeper settings: {0}")]
    Config(String),
}

impl From<TileError> for LearnError {
    fn from(e: TileError) -> Self {
        LearnError::BadState { name: NAME.into(), message: e.to_string() }
    }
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
            alpha: 0.1,
            gamma: 0.99,
            lambda: 0.8,
            hold_frames: 4,
            rate_frames: 4,
            trace_cutoff: 0.02,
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
        TileCoder::new(self.ranges, &self.groups, self.tilings)
    }
}

/// A decision being held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Held {
    /// Active tiles of its input (empty in evaluation, which does not learn).
    tiles: Vec<u32>,
    action: usize,
    /// Reward summed while held.
    reward: f64,
    /// Frames it has been acted on.
    frames: u32,
}

/// A past decision in the eligibility trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Traced {
    tiles: Vec<u32>,
    action: usize,
    trace: f64,
    /// Bit `k`: tile `k` still carries this trace (a later decision with
    /// the same tile at position `k` replaced it).
    live: u64,
}

/// One environment's side of the keeper: its recent cues, its held
/// decision and its trace.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct Slot {
    history: History,
    held: Option<Held>,
    trace: VecDeque<Traced>,
}

impl Slot {
    /// Forgets the trial (history, held decision, trace).
    fn clear(&mut self) {
        self.history.clear();
        self.held = None;
        self.trace.clear();
    }
}

/// The keeper: settings, tile coder, cue reader, the weights
/// `w[tile · 9 + action]` and a slot per environment, for training and
/// for evaluation.
#[derive(Debug)]
pub struct TileKeeper {
    config: TileConfig,
    coder: TileCoder,
    cues: CueReader,
    weights: Vec<f32>,
    updates: u64,
    slots: Vec<Slot>,
    /// Evaluation slots, grown on demand; behind a lock because evaluation
    /// only borrows the learner ([`Learner::greedy_in`] takes `&self`).
    eval_slots: Mutex<Vec<Slot>>,
}

/// The small part of a saved keeper ([`LearnerSnapshot::meta`]); the body is
/// the weights as little-endian f32.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Saved {
    config: TileConfig,
    n_weights: usize,
    updates: u64,
    slots: Vec<Slot>,
}

impl TileKeeper {
    /// A keeper with all weights 0, reading cues with `scene`'s camera.
    pub fn new(config: TileConfig, scene: &Scene) -> Result<Self, TileError> {
        let coder = config.validate()?;
        let weights = vec![0.0; coder.tiles() * N_ACTIONS];
        let cues = CueReader::new(scene).map_err(|e| TileError::Config(e.to_string()))?;
        Ok(Self {
            config,
            coder,
            cues,
            weights,
            updates: 0,
            slots: vec![Slot::default()],
            eval_slots: Mutex::default(),
        })
    }

    /// The keeper saved by [`Learner::snapshot`], reading cues with
    /// `scene`'s camera.
    pub fn restore(state: &LearnerSnapshot, scene: &Scene) -> Result<Self, LearnError> {
        let bad = |message: String| LearnError::BadState { name: NAME.into(), message };
        let saved: Saved = serde_json::from_value(state.meta.clone()).map_err(|e| bad(e.to_string()))?;
        let mut k = Self::new(saved.config, scene)?;
        if saved.n_weights != k.weights.len() || state.body.len() != 4 * k.weights.len() {
            return Err(bad(format!(
                "{} weight bytes (header: {} weights) for a coder of {} tiles × {N_ACTIONS} actions = {} weights",
                state.body.len(),
                saved.n_weights,
                k.coder.tiles(),
                k.weights.len()
            )));
        }
        k.weights = state.body.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
        if let Some(i) = k.weights.iter().position(|w| !w.is_finite()) {
            return Err(bad(format!("weight {i} is {}", k.weights[i])));
        }
        let n = k.coder.active_count();
        let tiles_ok = |t: &[u32]| t.len() == n && t.iter().all(|&i| (i as usize) < k.coder.tiles());
        let slot_ok = |s: &Slot| {
            s.held.as_ref().is_none_or(|h| tiles_ok(&h.tiles) && h.action < N_ACTIONS)
                && s.trace.iter().all(|t| tiles_ok(&t.tiles) && t.action < N_ACTIONS)
        };
        if !saved.slots.iter().all(slot_ok) {
            return Err(bad("a saved trial in flight does not fit the coder".into()));
        }
        (k.updates, k.slots) = (saved.updates, saved.slots);
        Ok(k)
    }

    pub fn config(&self) -> &TileConfig {
        &self.config
    }

    /// The weights, `w[tile · 9 + action]`.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// The active tiles of the slot's newest frame.
    fn tiles(&self, slot: &Slot) -> Vec<u32> {
        let mut v = Vec::with_capacity(MAX_ACTIVE);
        self.coder.active(&slot.history.inputs(self.cues.dt_s()), &mut v);
        v
    }

    /// `Q(x, a)` for every action.
    fn values(&self, tiles: &[u32]) -> [f64; N_ACTIONS] {
        let mut q = [0.0f32; N_ACTIONS];
        for &t in tiles {
            let w = &self.weights[t as usize * N_ACTIONS..][..N_ACTIONS];
            for (q, w) in q.iter_mut().zip(w) {
                *q += w;
            }
        }
        q.map(f64::from)
    }

    /// Records the frame's cue; the held action if it is still to be held.
    fn hold(&self, slot: &mut Slot, frame: &Percept) -> Option<usize> {
        let keep = self.config.rate_frames as usize + 1;
        slot.history.push(self.cues.read(&frame.features, frame.focal_mm), keep);
        let h = slot.held.as_mut()?;
        (h.frames < self.config.hold_frames).then(|| {
            h.frames += 1;
            h.action
        })
    }

    /// The slot's action: the held one, or a new ε-greedy decision (ties
    /// broken at random), learning from the decision it ends.
    fn act_in<R: Rng + ?Sized>(&mut self, slot: &mut Slot, frame: &Percept, epsilon: f64, rng: &mut R) -> usize {
        if let Some(a) = self.hold(slot, frame) {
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

    /// The slot's greedy action (ties to the lowest index), without learning.
    fn greedy_slot(&self, slot: &mut Slot, frame: &Percept) -> usize {
        if let Some(a) = self.hold(slot, frame) {
            return a;
        }
        let q = self.values(&self.tiles(slot));
        let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let action = q.iter().position(|&v| v == m).unwrap_or(0);
        slot.held = Some(Held { tiles: Vec::new(), action, reward: 0.0, frames: 1 });
        action
    }

    /// The SARSA(λ) update for the held decision `h` ending with the value
    /// `next` of the new decision (`None`: the trial ended).
    fn learn(&mut self, slot: &mut Slot, h: Held, next: Option<f64>) {
        let c = &self.config;
        let n = h.tiles.len();
        let q = self.values(&h.tiles)[h.action];
        let delta = h.reward + next.map_or(0.0, |v| c.gamma * v) - q;
        // Replacing traces: this decision's tiles take over from older
        // entries with the same tile (same position, so the same group and
        // tiling), whatever their action.
        for old in slot.trace.iter_mut() {
            for (k, (a, b)) in old.tiles.iter().zip(&h.tiles).enumerate() {
                if a == b {
                    old.live &= !(1u64 << k);
                }
            }
        }
        let all = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        slot.trace.push_front(Traced { tiles: h.tiles, action: h.action, trace: 1.0, live: all });
        let step = (c.alpha / n as f64 * delta) as f32;
        for t in &slot.trace {
            let s = step * t.trace as f32;
            for (k, &i) in t.tiles.iter().enumerate() {
                if t.live >> k & 1 == 1 {
                    self.weights[i as usize * N_ACTIONS + t.action] += s;
                }
            }
        }
        let (decay, cutoff) = (c.gamma * c.lambda, c.trace_cutoff);
        slot.trace.retain_mut(|t| {
            t.trace *= decay;
            t.trace >= cutoff && t.live != 0
        });
        self.updates += 1;
    }
}

impl Learner for TileKeeper {
    fn name(&self) -> &'static str {
        NAME
    }

    fn set_slots(&mut self, n: usize) {
        self.slots.resize(n.max(1), Slot::default());
    }

    fn act(&mut self, slot: usize, frame: &Percept, epsilon: f64, rng: &mut dyn RngCore) -> usize {
        let mut s = std::mem::take(&mut self.slots[slot]);
        let a = self.act_in(&mut s, frame, epsilon, rng);
        self.slots[slot] = s;
        a
    }

    fn observe(&mut self, slot: usize, reward: f64, done: bool) {
        let mut s = std::mem::take(&mut self.slots[slot]);
        if let Some(h) = s.held.as_mut() {
            h.reward += reward;
        }
        if done {
            if let Some(h) = s.held.take() {
                self.learn(&mut s, h, None);
            }
            s.clear();
        }
        self.slots[slot] = s;
    }

    /// One frame alone: its cue and the previous frame's (rates over one
    /// frame), a fresh decision every frame. [`Learner::greedy_in`] runs the
    /// trained policy.
    fn greedy(&self, frame: &Percept) -> usize {
        let mut slot = Slot::default();
        if let Some(prev) = &frame.prev {
            slot.history.push(self.cues.read(prev, frame.focal_mm), 2);
        }
        self.greedy_slot(&mut slot, frame)
    }

    fn greedy_in(&self, slot: usize, frame: &Percept) -> usize {
        let mut slots = self.eval_slots.lock().unwrap_or_else(|e| e.into_inner());
        if slots.len() <= slot {
            slots.resize(slot + 1, Slot::default());
        }
        self.greedy_slot(&mut slots[slot], frame)
    }

    fn greedy_done(&self, slot: usize) {
        let mut slots = self.eval_slots.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = slots.get_mut(slot) {
            s.clear();
        }
    }

    fn abandon_trials(&mut self) {
        self.slots.iter_mut().for_each(Slot::clear);
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn snapshot(&self) -> LearnerSnapshot {
        let saved = Saved {
            config: self.config.clone(),
            n_weights: self.weights.len(),
            updates: self.updates,
            slots: self.slots.clone(),
        };
        LearnerSnapshot {
            name: NAME.into(),
            meta: serde_json::to_value(saved).expect("keeper state serialises"),
            body: self.weights.iter().flat_map(|w| w.to_le_bytes()).collect(),
        }
    }
}
