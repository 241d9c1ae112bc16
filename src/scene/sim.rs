//! The `[sim]` section: timing and start distribution of the simulation.

use serde::{Deserialize, Serialize};

/// Simulation timing and start distributions.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Time step (s), default 1/30: video rate, one perception and control
    /// cycle per frame (SPEC §7).
    pub dt_s: f64,
    /// A trial ends after this long (s), default 10. The longest default roll
    /// (corner of the start circle to the far post, ≈ 3.0 m at 600 mm/s) takes
    /// ≈ 5.1 s, so with the defaults this limit only catches a stalled set-up.
    pub time_limit_s: f64,
    /// Radius (mm) of the start circle around the goal centre: the ball starts
    /// on its half with `y > 0`, the robot anywhere inside it. `None` (default)
    /// means half the field width (2287.5 mm at the defaults), the circle through
    /// the two field corners on the goal line (SPEC §7).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_radius_mm: Option<f64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self { dt_s: 1.0 / 30.0, time_limit_s: 10.0, start_radius_mm: None }
    }
}
