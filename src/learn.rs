//! Tabular Q-learning (SPEC §9).

use serde::{Deserialize, Serialize};

/// Learning parameters.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// Learning rate α.
    pub alpha: f64,
    /// Discount γ per decision.
    pub gamma: f64,
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self { alpha: 0.25, gamma: 0.99 }
    }
}
