//! The `[learning]` section: Q-learning parameters (docs/design.md §9).

use serde::{Deserialize, Serialize};

use super::{SceneError, invalid};

/// How often the learner decides.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DecisionMode {
    /// An action is held until the quantized state changes (or the trial
    /// ends); one update and one discount per decision (the 1996 work's remedy
    /// for state–action deviation). The default.
    #[default]
    Hold,
    /// A decision and an update every frame.
    PerFrame,
}

/// Learning parameters (docs/design.md §9). Dimensionless unless stated.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// Learning rate α, default 0.25.
    pub alpha: f64,
    /// Discount γ per decision, default 0.99.
    pub gamma: f64,
    /// Exploration rate ε at the first trial, default 0.3.
    pub epsilon_start: f64,
    /// Exploration rate ε after the decay, default 0.02.
    pub epsilon_end: f64,
    /// Fraction of the trials over which ε falls linearly from start to end,
    /// default 0.6.
    pub epsilon_decay_fraction: f64,
    /// Initial value of every Q entry, default 0.
    pub q_init: f64,
    /// Decision mode, default `hold`.
    pub decision: DecisionMode,
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self {
            alpha: 0.25,
            gamma: 0.99,
            epsilon_start: 0.3,
            epsilon_end: 0.02,
            epsilon_decay_fraction: 0.6,
            q_init: 0.0,
            decision: DecisionMode::Hold,
        }
    }
}

impl LearnConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(invalid("learning.alpha", self.alpha, "must be in (0, 1]"));
        }
        for (key, v) in [
            ("learning.gamma", self.gamma),
            ("learning.epsilon_start", self.epsilon_start),
            ("learning.epsilon_end", self.epsilon_end),
            ("learning.epsilon_decay_fraction", self.epsilon_decay_fraction),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(invalid(key, v, "must be in [0, 1]"));
            }
        }
        if !self.q_init.is_finite() {
            return Err(invalid("learning.q_init", self.q_init, "must be finite"));
        }
        Ok(())
    }
}
