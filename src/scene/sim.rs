//! The `[sim]` section: timing and start distribution of the simulation.

use serde::{Deserialize, Serialize};

use super::{Scene, SceneError, invalid};

/// Simulation timing and start distributions.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Time step (s), default 1/30: video rate, one perception and control
    /// cycle per frame (docs/design.md §7).
    pub dt_s: f64,
    /// A trial ends after this long (s), default 10. The longest default roll
    /// (corner of the start circle to the far post, ≈ 3.0 m at 600 mm/s) takes
    /// ≈ 5.1 s, so with the defaults this limit only catches a stalled set-up.
    pub time_limit_s: f64,
    /// Radius (mm) of the start circle around the goal centre: the ball starts
    /// on its half with `y > 0`, the robot anywhere inside it. `None` (default)
    /// means half the field width (2287.5 mm at the defaults), the circle through
    /// the two field corners on the goal line (docs/design.md §7).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_radius_mm: Option<f64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self { dt_s: 1.0 / 30.0, time_limit_s: 10.0, start_radius_mm: None }
    }
}

impl SimConfig {
    /// Rejects a time step, time limit or start radius that is not a finite
    /// number > 0, a limit of more than 2³² steps, and a robot body that does
    /// not fit in `scene`'s field.
    pub fn validate(&self, scene: &Scene) -> Result<(), SceneError> {
        let pos = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(v) } else { Err(invalid(key, v, "must be a finite number > 0")) }
        };
        let dt = pos("sim.dt_s", self.dt_s)?;
        let limit = pos("sim.time_limit_s", self.time_limit_s)?;
        if let Some(r) = self.start_radius_mm {
            pos("sim.start_radius_mm", r)?;
        }
        let (width, length, r) = (scene.field.width_mm, scene.field.length_mm, scene.robot.radius_mm);
        if 2.0 * r >= width.min(length) {
            return Err(invalid(
                "robot.radius_mm",
                r,
                format!("the body does not fit in the field ({width} × {length} mm)"),
            ));
        }
        if (limit / dt - 1e-9).ceil() > u32::MAX as f64 {
            return Err(invalid("sim.time_limit_s", limit, format!("more than 2³² steps of {dt} s")));
        }
        Ok(())
    }

    /// Steps of one trial before its time limit (at least 1).
    pub fn max_steps(&self) -> u32 {
        ((self.time_limit_s / self.dt_s - 1e-9).ceil() as u32).max(1)
    }
}
