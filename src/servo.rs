//! Zoom servo (attention control, SPEC §6, paper eq. 2).

use serde::{Deserialize, Serialize};

/// Gains and limits of the focal-length servo.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// Gain `K` of `u_f = K (r_d − r)` (mm of focal length per px of error).
    pub gain_mm_per_px: f64,
    /// Desired ball image radius `r_d` (px).
    pub target_radius_px: f64,
    /// Largest focal-length change per frame (mm).
    pub rate_limit_mm_per_frame: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self { gain_mm_per_px: 0.06, target_radius_px: 120.0, rate_limit_mm_per_frame: 1.5 }
    }
}
