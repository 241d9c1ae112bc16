//! The `[state]` section: the quantizer's thresholds.

use serde::{Deserialize, Serialize};

use super::{SceneError, invalid};

/// Quantization thresholds (docs/design.md §8). Pixel thresholds are radii from the image
/// centre in the image as perceived; without attention control the focal length
/// stays at its start value (10 mm), at which the distances quoted hold.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StateConfig {
    /// Number of direction sectors for ball and goal, default 8 (45° each,
    /// docs/design.md §8), sector 0 centred on image-up (ahead).
    pub sectors: u32,
    /// Ball is "near" when its image radius is below this (px), default 100:
    /// ground distance below ≈ 0.84 m at f = 10 mm (docs/design.md §3: 103.5 px at 1 m).
    pub ball_near_below_px: f64,
    /// Ball is "far" when its image radius is above this (px), default 112:
    /// ground distance above ≈ 1.75 m at f = 10 mm (113.6 px at 2 m).
    pub ball_far_above_px: f64,
    /// No-change band of the ball's direction, as the arc its centroid moves
    /// through per frame, `|Δθ|·r` (px), default 0.48. With
    /// [`StateConfig::ball_radial_band_px`] it follows one criterion: three
    /// standard deviations of the centroid's pixel-sampling jitter at the
    /// default training size, 160×120, where it is largest (0.16 px on
    /// either axis, less at 320×240 and 640×480; `examples/state_jitter`
    /// measures it), so a change registers only when the
    /// ball really moved. Not scaled by [`super::Scene::resized`], since the
    /// jitter hardly is.
    pub ball_turn_band_px: f64,
    /// No-change band of the ball image radius (px, per frame), default 0.48:
    /// 3 sd of the centroid jitter (see `ball_turn_band_px`). A ball rolling
    /// straight at the robot at 600 mm/s (20 mm per frame) changes r by
    /// ≈ 0.7 px/frame at 1 m and ≈ 1.7 px/frame at 0.5 m at 640 px and
    /// f = 10 mm, a quarter of that at 160 px. Not scaled by `resized`.
    pub ball_radial_band_px: f64,
    /// Goal is "far" when its distance measure, the smallest image radius of
    /// its blue pixels (see [`crate::oracle`]), is above this (px), default
    /// 103: the goal's nearest blue point (the inside bottom of a post) more
    /// than ≈ 1.5 m away at f = 10 mm.
    pub goal_far_above_px: f64,
}

impl Default for StateConfig {
    fn default() -> Self {
        Self {
            sectors: 8,
            ball_near_below_px: 100.0,
            ball_far_above_px: 112.0,
            ball_turn_band_px: 0.48,
            ball_radial_band_px: 0.48,
            goal_far_above_px: 103.0,
        }
    }
}

impl StateConfig {
    /// Checks the thresholds.
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(1..=360).contains(&self.sectors) {
            return Err(invalid("state.sectors", self.sectors, "must be in 1..=360"));
        }
        for (key, v) in [
            ("state.ball_near_below_px", self.ball_near_below_px),
            ("state.ball_far_above_px", self.ball_far_above_px),
            ("state.ball_turn_band_px", self.ball_turn_band_px),
            ("state.ball_radial_band_px", self.ball_radial_band_px),
            ("state.goal_far_above_px", self.goal_far_above_px),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(invalid(key, v, "must be a finite number ≥ 0"));
            }
        }
        if self.ball_near_below_px > self.ball_far_above_px {
            return Err(invalid(
                "state.ball_near_below_px",
                self.ball_near_below_px,
                format!("greater than state.ball_far_above_px = {}", self.ball_far_above_px),
            ));
        }
        Ok(())
    }
}
