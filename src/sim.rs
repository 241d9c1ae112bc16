//! Field simulation (SPEC §7): ball rolling at the goal, two-wheel robot.

use serde::{Deserialize, Serialize};

/// Simulation timing and start distributions.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Time step (s); 1/30 is video rate.
    pub dt_s: f64,
    /// A trial ends after this long (s).
    pub time_limit_s: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self { dt_s: 1.0 / 30.0, time_limit_s: 10.0 }
    }
}
