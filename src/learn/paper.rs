//! The paper's learner (docs/design.md §9): one-step tabular Q-learning on the docs/design.md §8
//! state, holding each action until the state changes.

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use super::{DecisionMode, LearnConfig, LearnError, Learner, LearnerSnapshot, N_ACTIONS, Percept, QTable};

/// The paper learner's name.
pub const NAME: &str = "paper";

/// The decision being held: its state, action and the reward summed since.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Pending {
    state: usize,
    action: usize,
    reward: f64,
}

/// The paper's tabular Q-learner: the table plus the decision logic of
/// [`LearnConfig::decision`].
///
/// Per frame the caller calls [`QLearner::act`] with the frame's state, applies
/// the action, then [`QLearner::observe`] with the step's reward. In `hold` mode
/// `act` returns the held action while the state is unchanged; when it changes
/// the held decision `(s, a, R)` is updated towards `R + γ max Q(s')` (R the
/// undiscounted sum of rewards while held; γ applies once per decision) and a
/// new action is chosen. In `per_frame` mode every `act` ends the previous
/// decision. `observe(r, true)` ends the trial: the held decision is updated
/// with no bootstrap. Every terminal outcome, timeouts included, is treated as
/// terminal; that is exact for goal, block and out, and an approximation for a
/// timeout, which the default time limit makes unreachable (see
/// [`crate::sim::SimConfig::time_limit_s`]).
///
/// Several environments may share one learner (one table): each has its own
/// held decision, its *slot* (`act_in`, `observe_in`); `act`/`observe` use
/// slot 0.
#[derive(Debug, Clone)]
pub struct QLearner {
    /// The table being learned.
    pub table: QTable,
    /// α, γ and the decision mode in use (ε is passed per call).
    pub config: LearnConfig,
    pending: Vec<Option<Pending>>,
    updates: u64,
}

impl QLearner {
    /// A learner with a fresh table of `n_states` × [`N_ACTIONS`] at `q_init`.
    pub fn new(n_states: usize, config: LearnConfig) -> Result<Self, LearnError> {
        config.validate()?;
        let table = QTable::new(n_states, N_ACTIONS, config.q_init);
        Ok(Self::with_table(table, config))
    }

    /// A learner continuing from an existing table.
    pub fn with_table(table: QTable, config: LearnConfig) -> Self {
        Self { table, config, pending: vec![None], updates: 0 }
    }

    /// Makes room for `n` environments' held decisions.
    pub fn set_slots(&mut self, n: usize) {
        self.pending.resize(n.max(1), None);
    }

    /// The action for this frame's state `s`, exploring with probability
    /// `epsilon` (see the type doc for when it learns).
    pub fn act<R: Rng + ?Sized>(&mut self, s: usize, epsilon: f64, rng: &mut R) -> usize {
        self.act_in(0, s, epsilon, rng)
    }

    /// [`QLearner::act`] for the environment of `slot`.
    pub fn act_in<R: Rng + ?Sized>(&mut self, slot: usize, s: usize, epsilon: f64, rng: &mut R) -> usize {
        if let Some(p) = self.pending[slot] {
            if self.config.decision == DecisionMode::Hold && p.state == s {
                return p.action;
            }
            self.learn(p, Some(s));
        }
        let action = self.table.select(s, epsilon, rng);
        self.pending[slot] = Some(Pending { state: s, action, reward: 0.0 });
        action
    }

    /// The reward of the step just taken; `done` if the trial ended with it.
    pub fn observe(&mut self, reward: f64, done: bool) {
        self.observe_in(0, reward, done)
    }

    /// [`QLearner::observe`] for the environment of `slot`.
    pub fn observe_in(&mut self, slot: usize, reward: f64, done: bool) {
        if let Some(p) = self.pending[slot].as_mut() {
            p.reward += reward;
            if done {
                let p = *p;
                self.learn(p, None);
                self.pending[slot] = None;
            }
        }
    }

    /// Drops a held decision without learning from it (an aborted trial).
    pub fn abandon_trial(&mut self) {
        self.pending.iter_mut().for_each(|p| *p = None);
    }

    /// Number of Q updates made so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    fn learn(&mut self, p: Pending, next: Option<usize>) {
        let (alpha, gamma) = (self.config.alpha, self.config.gamma);
        self.table.update(p.state, p.action, p.reward, next, alpha, gamma);
        self.updates += 1;
    }
}

/// The small part of a saved [`QLearner`] ([`LearnerSnapshot::meta`]); the body is
/// the table's values as little-endian f64.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedAgent {
    n_states: usize,
    n_actions: usize,
    pending: Vec<Option<Pending>>,
    updates: u64,
}

impl QLearner {
    /// The learner saved by [`Learner::snapshot`], with `config`.
    pub fn restore(state: &LearnerSnapshot, config: LearnConfig) -> Result<Self, LearnError> {
        let bad = |message: String| LearnError::BadState { name: NAME.into(), message };
        let saved: SavedAgent = serde_json::from_value(state.meta.clone()).map_err(|e| bad(e.to_string()))?;
        let n = saved.n_states.checked_mul(saved.n_actions).filter(|&n| n * 8 == state.body.len());
        if n.is_none() || saved.n_actions != N_ACTIONS {
            return Err(bad(format!(
                "{} value bytes for {} states × {} actions",
                state.body.len(),
                saved.n_states,
                saved.n_actions
            )));
        }
        let values = state.body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
        let table = QTable { n_states: saved.n_states, n_actions: saved.n_actions, values };
        config.validate()?;
        Ok(Self { table, config, pending: saved.pending, updates: saved.updates })
    }
}

impl Learner for QLearner {
    fn name(&self) -> &'static str {
        NAME
    }

    fn set_slots(&mut self, n: usize) {
        QLearner::set_slots(self, n)
    }

    fn act(&mut self, slot: usize, frame: &Percept, epsilon: f64, rng: &mut dyn RngCore) -> usize {
        self.act_in(slot, frame.state, epsilon, rng)
    }

    fn observe(&mut self, slot: usize, reward: f64, done: bool) {
        self.observe_in(slot, reward, done)
    }

    fn greedy(&self, frame: &Percept) -> usize {
        self.table.greedy(frame.state)
    }

    fn abandon_trials(&mut self) {
        self.abandon_trial()
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn snapshot(&self) -> LearnerSnapshot {
        let saved = SavedAgent {
            n_states: self.table.n_states,
            n_actions: self.table.n_actions,
            pending: self.pending.clone(),
            updates: self.updates,
        };
        LearnerSnapshot {
            name: NAME.into(),
            meta: serde_json::to_value(saved).expect("agent state serialises"),
            body: self.table.values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn hold_mode_updates_only_on_state_change() {
        let mut rng = StdRng::seed_from_u64(1);
        let mut agent = QLearner::new(10, LearnConfig::default()).unwrap();
        let a = agent.act(3, 0.3, &mut rng);
        agent.observe(0.0, false);
        for _ in 0..20 {
            assert_eq!(agent.act(3, 0.3, &mut rng), a, "held");
            agent.observe(0.0, false);
        }
        assert_eq!(agent.updates(), 0);
        agent.act(4, 0.3, &mut rng);
        assert_eq!(agent.updates(), 1);
        agent.observe(0.0, false);
        agent.act(4, 0.3, &mut rng);
        assert_eq!(agent.updates(), 1);
        // The trial ends with a block held from state 4: Q(4, b) = 0.25 · 1.
        let b = agent.act(4, 0.3, &mut rng);
        agent.observe(1.0, true);
        assert_eq!(agent.updates(), 2);
        assert!((agent.table.q(4, b) - 0.25).abs() < 1e-12);
        // A new trial starts with no decision held.
        agent.act(4, 0.3, &mut rng);
        assert_eq!(agent.updates(), 2);
    }

    #[test]
    fn per_frame_mode_updates_every_frame() {
        let mut rng = StdRng::seed_from_u64(1);
        let config = LearnConfig { decision: DecisionMode::PerFrame, ..LearnConfig::default() };
        let mut agent = QLearner::new(10, config).unwrap();
        for _ in 0..5 {
            agent.act(3, 0.3, &mut rng);
            agent.observe(0.0, false);
        }
        assert_eq!(agent.updates(), 4);
        agent.observe(-1.0, true);
        assert_eq!(agent.updates(), 5);
    }

    #[test]
    fn hold_sums_rewards_and_discounts_once_per_decision() {
        // Held decision (s=0, a) ends in state 1 whose max Q is 0.4, after
        // rewards 0.1 and 0.2 while held: target 0.3 + 0.99·0.4 = 0.696,
        // Q ← 0 + 0.25 · 0.696 = 0.174.
        let mut rng = StdRng::seed_from_u64(2);
        let mut agent = QLearner::new(2, LearnConfig::default()).unwrap();
        agent.table.values[9..].fill(0.4);
        let a = agent.act(0, 0.0, &mut rng);
        agent.observe(0.1, false);
        agent.act(0, 0.0, &mut rng);
        agent.observe(0.2, false);
        agent.act(1, 0.0, &mut rng);
        assert!((agent.table.q(0, a) - 0.174).abs() < 1e-12);
    }

    #[test]
    fn bad_config_is_named() {
        let c = LearnConfig { alpha: 1.5, ..LearnConfig::default() };
        let e = QLearner::new(3, c).unwrap_err().to_string();
        assert!(e.contains("learning.alpha") && e.contains("1.5"), "{e}");
    }

    #[test]
    fn saved_state_continues_exactly() {
        let mut rng = StdRng::seed_from_u64(5);
        let mut a = QLearner::new(12, LearnConfig::default()).unwrap();
        a.set_slots(3);
        for k in 0..200 {
            let slot = k % 3;
            a.act_in(slot, (k * 7) % 12, 0.5, &mut rng);
            a.observe_in(slot, if k % 11 == 0 { 1.0 } else { -0.01 }, k % 13 == 0);
        }
        let mut b = QLearner::restore(&a.snapshot(), LearnConfig::default()).unwrap();
        let (mut ra, mut rb) = (rng.clone(), rng);
        for k in 0..200 {
            let slot = k % 3;
            let x = a.act_in(slot, (k * 5) % 12, 0.5, &mut ra);
            let y = b.act_in(slot, (k * 5) % 12, 0.5, &mut rb);
            assert_eq!(x, y, "step {k}");
            a.observe_in(slot, 0.1, k % 17 == 0);
            b.observe_in(slot, 0.1, k % 17 == 0);
        }
        assert_eq!(a.table, b.table);
        assert_eq!(a.updates(), b.updates());
    }

    #[test]
    fn a_damaged_state_is_refused() {
        let mut s = QLearner::new(4, LearnConfig::default()).unwrap().snapshot();
        s.body.pop();
        let e = QLearner::restore(&s, LearnConfig::default()).unwrap_err().to_string();
        assert!(e.contains("287 value bytes for 4 states × 9 actions"), "{e}");
    }
}
