//! The `[servo]` section: gains and limits of the zoom servo. Checked only
//! where a servo is built (with attention off its settings are not used).

use serde::{Deserialize, Serialize};

use super::{Scene, SceneError, invalid};

/// Gains and limits of the focal-length servo.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// Gain `K` of `u_f = K (r_d − r)` (mm of focal length per px of error).
    pub gain_mm_per_px: f64,
    /// Desired ball image radius `r_d` (px, at the scene's resolution).
    pub target_radius_px: f64,
    /// Largest focal-length change per frame (mm); also the zoom-out speed
    /// while searching for a lost ball.
    pub rate_limit_mm_per_frame: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self { gain_mm_per_px: 0.06, target_radius_px: 120.0, rate_limit_mm_per_frame: 1.5 }
    }
}

impl ServoConfig {
    /// Largest image-radius-per-focal-length gain `g_max` (px/mm) of the
    /// scene's camera: that of the horizon.
    pub fn plant_gain_max(scene: &Scene) -> f64 {
        if scene.is_eq1() {
            1.0 / (scene.camera.pixel_pitch_mm * scene.mirror().tan_gamma_from_alpha(0.0))
        } else if scene.is_calibrated() {
            // The image scales with f about the principal point: the largest
            // r / f of the ball anywhere on the floor the camera sees.
            let f = scene.camera.focal_mm;
            let Ok(cam) = scene.calibrated_camera(f) else { return f64::INFINITY };
            let (cx, cy) = cam.centre();
            let far = scene.field.width_mm.hypot(scene.field.length_mm);
            let z = scene.ball.radius_mm;
            (0..=256)
                .flat_map(|k| (0..8).map(move |a| (k, a)))
                .filter_map(|(k, a)| {
                    let d = scene.robot.radius_mm + (far - scene.robot.radius_mm) * k as f64 / 256.0;
                    let (s, c) = (a as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
                    let (u, v) = cam.project_robot(nalgebra::Vector3::new(d * c, d * s, z))?;
                    Some((u - cx).hypot(v - cy) / f)
                })
                .fold(0.0, f64::max)
        } else {
            // Every lens here images at radii proportional to f; nothing
            // images beyond the rim.
            let f = scene.camera.focal_mm;
            scene.mirror_camera(f).map_or(f64::INFINITY, |c| c.rim_radius_px() / f)
        }
    }

    /// Rejects gains that make the loop unstable with the one-frame delay,
    /// a target radius the mirror cannot show, and bad limits.
    pub fn validate(&self, scene: &Scene) -> Result<(), SceneError> {
        let bad = |key, value: f64, reason: String| Err(invalid(key, value, reason));
        let g = Self::plant_gain_max(scene);
        let k = self.gain_mm_per_px;
        if !(k.is_finite() && k > 0.0) {
            return bad("servo.gain_mm_per_px", k, "must be a finite number > 0".into());
        }
        if k * g >= 2.0 {
            return bad(
                "servo.gain_mm_per_px",
                k,
                format!(
                    "unstable with the one-frame delay: K·g_max = {:.2} ≥ 2 (g_max = {g:.2} px/mm at the horizon); use K < {:.4}",
                    k * g,
                    2.0 / g
                ),
            );
        }
        let r = self.target_radius_px;
        let (w, h) = (scene.camera.width_px as f64, scene.camera.height_px as f64);
        if !(r.is_finite() && r > 0.0 && r < w.min(h) / 2.0) {
            return bad(
                "servo.target_radius_px",
                r,
                format!("must be in (0, {}) px to stay in the frame", w.min(h) / 2.0),
            );
        }
        let rate = self.rate_limit_mm_per_frame;
        if !(rate.is_finite() && rate > 0.0) {
            return bad("servo.rate_limit_mm_per_frame", rate, "must be a finite number > 0".into());
        }
        Ok(())
    }

    /// The same servo for an image `ratio` times as wide (same sensor, pixel
    /// pitch divided by `ratio`, as [`Scene::resized`](super::Scene::resized) does): the target
    /// radius scales by `ratio` (px), the gain by `1 / ratio` (mm/px), the
    /// rate limit (mm) is unchanged. The loop then behaves the same in mm
    /// whatever the resolution: `K g` is unchanged since `g` (px/mm) also
    /// scales by `ratio`.
    pub fn rescaled(&self, ratio: f64) -> Self {
        Self {
            gain_mm_per_px: self.gain_mm_per_px / ratio,
            target_radius_px: self.target_radius_px * ratio,
            rate_limit_mm_per_frame: self.rate_limit_mm_per_frame,
        }
    }
}
