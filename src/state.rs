//! State quantizer (SPEC §8): image features → discrete state.

use serde::{Deserialize, Serialize};

/// Quantization thresholds.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StateConfig {
    /// Number of direction sectors (SPEC §8: 8).
    pub sectors: u32,
}

impl Default for StateConfig {
    fn default() -> Self {
        Self { sectors: 8 }
    }
}
