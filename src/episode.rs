//! The one episode loop of the crate: observe → quantize → act → step →
//! reset, over every environment of a [`VecEnv`].
//!
//! Training, evaluation, `replay`, `bench` and the tests differ only in how
//! they act and what they do after a step; they say so through
//! [`Episodes`], and [`EpisodeRunner::round`] does the rest: one observation
//! of all environments, then for each active one the quantized state (with
//! the previous frame's features for the change substates), the action, the
//! step, and at the end of a trial the previous features forgotten.

use serde::{Deserialize, Serialize};

use crate::env::{EnvError, Observation, VecEnv};
use crate::learn::{N_ACTIONS, Percept};
use crate::quantize::{ImageFeatures, QuantizeError, Quantizer};
use crate::sim::{Action, Step};

/// What happens to an environment after a step ([`Episodes::stepped`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// Keep stepping it (a finished trial has been reset by the caller).
    Continue,
    /// Leave it idle from now on (no more trials for it).
    Retire,
    /// End the round here: the other environments are not stepped.
    Stop,
}

/// How a loop acts and what it does after each step.
pub trait Episodes {
    /// Errors of the hooks; environment errors convert into it.
    type Error: From<EnvError>;

    /// The action index (< [`N_ACTIONS`]) for environment `i` having seen
    /// `frame` (its features, the previous frame's, its quantized state);
    /// `env` shows the world as it was observed.
    fn act(&mut self, env: &VecEnv, i: usize, frame: &Percept) -> usize;

    /// Environment `i` took `step`. After a terminal step the runner has
    /// forgotten its previous features; start the next trial
    /// ([`VecEnv::reset`]) and return [`Next::Continue`], or return
    /// [`Next::Retire`].
    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, Self::Error>;
}

/// An [`EpisodeRunner`]'s state between rounds ([`EpisodeRunner::snapshot`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunnerSnapshot {
    prev: Vec<Option<ImageFeatures>>,
    active: Vec<bool>,
}

/// The loop's state: the quantizer, each environment's previous features and
/// which environments are still running trials.
#[derive(Debug, Clone)]
pub struct EpisodeRunner {
    quantizer: Quantizer,
    prev: Vec<Option<ImageFeatures>>,
    active: Vec<bool>,
    obs: Vec<Observation>,
}

impl EpisodeRunner {
    /// A runner for `env`'s state space (its scene's `[state]` section and
    /// attention setting), every environment active. The caller has reset
    /// the environments.
    pub fn new(env: &VecEnv) -> Result<Self, QuantizeError> {
        let n = env.len();
        Ok(Self {
            quantizer: Quantizer::new(&env.scene().state, env.attention())?,
            prev: vec![None; n],
            active: vec![true; n],
            obs: Vec::with_capacity(n),
        })
    }

    /// The quantizer in use.
    pub fn quantizer(&self) -> &Quantizer {
        &self.quantizer
    }

    /// Leaves environment `i` idle (e.g. fewer starts than environments).
    pub fn retire(&mut self, i: usize) {
        self.active[i] = false;
    }

    /// Each environment's previous features and whether it is active, for a
    /// checkpoint between rounds.
    pub fn snapshot(&self) -> RunnerSnapshot {
        RunnerSnapshot { prev: self.prev.clone(), active: self.active.clone() }
    }

    /// Continues from `state` (of a runner over as many environments).
    pub fn restore(&mut self, state: &RunnerSnapshot) -> Result<(), QuantizeError> {
        if state.prev.len() != self.prev.len() || state.active.len() != self.active.len() {
            return Err(QuantizeError::SavedShape { expected: self.prev.len(), found: state.prev.len() });
        }
        self.prev.clone_from(&state.prev);
        self.active.clone_from(&state.active);
        Ok(())
    }

    /// Whether any environment is still running a trial.
    pub fn any_active(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// One frame of every active environment: observe all, then quantize,
    /// act, step and hand the step to `hooks`, environment by environment.
    pub fn round<E: Episodes>(&mut self, env: &mut VecEnv, hooks: &mut E) -> Result<(), E::Error> {
        self.obs.clear();
        self.obs.extend_from_slice(env.observe()?);
        for i in 0..env.len() {
            if !self.active[i] {
                continue;
            }
            let obs = self.obs[i];
            let prev = self.prev[i];
            let state = self.quantizer.quantize(&obs.features, prev.as_ref());
            self.prev[i] = Some(obs.features);
            let a = hooks.act(env, i, &Percept { state, features: obs.features, prev, focal_mm: obs.focal_mm });
            let action = Action::from_index(a).unwrap_or_else(|| panic!("action index {a} ≥ {N_ACTIONS}"));
            let step = env.step(i, action)?;
            if step.outcome.is_terminal() {
                self.prev[i] = None;
            }
            match hooks.stepped(env, i, &step)? {
                Next::Continue => {}
                Next::Retire => self.active[i] = false,
                Next::Stop => return Ok(()),
            }
        }
        Ok(())
    }
}
