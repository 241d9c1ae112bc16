//! Scene configuration: every number of docs/design.md §2–§9, loaded from TOML.
//!
//! Each section has defaults equal to those of docs/design.md (so `Scene::default()` is the
//! paper's set-up); a scene file overrides any of them. Unknown keys are
//! rejected so that a typo is never silently ignored, and [`Scene::validate`]
//! rejects physically impossible values, naming the key and the value.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

mod calibration;
mod learn;
mod mirror;
mod overrides;
mod perception;
mod sense;
mod servo;
mod sim;
mod state;

pub use learn::{DecisionMode, LearnConfig};
pub use mirror::{EXAMPLE_SCENES, LensKind, MirrorConfig, MirrorShape};
pub use overrides::{CameraOverrides, Spelling};
pub use perception::{Channel, ColourRule, PerceptionConfig};
pub use servo::ServoConfig;
pub use sim::SimConfig;
pub use state::StateConfig;

use crate::geometry::{Mirror, OmniCamera, Pose, Sensor};
use crate::optics::{CalibrationFileError, CameraModel, Looking};

/// What can go wrong when loading or checking a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Read { path: String, source: std::io::Error },
    /// The file is not valid TOML or holds an unknown key or a wrong type.
    #[error("scene file {path}: {message}")]
    Parse { path: String, message: String },
    /// A value is physically impossible or out of its allowed range.
    #[error("scene key `{key}` = {value}: {reason}")]
    Invalid { key: &'static str, value: String, reason: String },
    /// A per-frame focal length outside the zoom range (or not finite): the
    /// one message for every command that takes a focal length.
    #[error("focal length {} mm outside zoom range [{}, {}] mm", num(*focal_mm), num(*min_mm), num(*max_mm))]
    FocalOutOfRange {
        /// The focal length asked for (mm).
        focal_mm: f64,
        /// `camera.zoom_min_mm` (mm).
        min_mm: f64,
        /// `camera.zoom_max_mm` (mm).
        max_mm: f64,
    },
    /// A stage that rests on eq. 1 asked of a camera it does not describe.
    #[error(
        "{what} rests on eq. 1, which describes a hyperbolic mirror coaxial with a perspective pinhole at its \
         lower focus; this scene's camera is {camera} (docs/design.md §10 lists what serves it)"
    )]
    NeedsEq1 { what: &'static str, camera: String },
    /// A stage that rests on a mirror asked of a calibrated camera.
    #[error(
        "{what} needs a mirror camera; this scene's camera is the calibrated {model} camera of {path} \
         (docs/design.md §10.1 lists what serves it)"
    )]
    NeedsMirror { what: &'static str, model: String, path: String },
    /// The calibration file (`camera.calibration`) could not be read or is refused.
    #[error(transparent)]
    Calibration(#[from] CalibrationFileError),
    /// A setting of one command (a command-line flag, a Python argument)
    /// that the scene cannot take: named as the user gave it.
    #[error("{setting}: {reason}")]
    Override {
        /// The setting as written: `--size 1x1`, `size=(1, 1)`.
        setting: String,
        reason: String,
    },
}

/// A number for a message: as Rust prints it, but in exponent form where
/// that would run past 16 digits (`1e308`, not 309 digits).
pub fn num(v: f64) -> String {
    let plain = v.to_string();
    if plain.trim_start_matches('-').len() > 16 { format!("{v:e}") } else { plain }
}

/// The one constructor of [`SceneError::Invalid`], for every section.
pub(crate) fn invalid(key: &'static str, value: impl std::fmt::Display, reason: impl Into<String>) -> SceneError {
    let value = value.to_string();
    // A float's full decimal expansion reads as its exponent form.
    let value = match value.parse::<f64>() {
        Ok(v) if value.len() > 16 => num(v),
        _ => value,
    };
    SceneError::Invalid { key, value, reason: reason.into() }
}

/// An sRGB colour, 0–255 per channel.
pub type Rgb = [u8; 3];

/// docs/design.md §3: the camera under the mirror.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Square pixel pitch (mm); 0.0075 is a 1/3" NTSC CCD.
    pub pixel_pitch_mm: f64,
    /// Start focal length (mm).
    pub focal_mm: f64,
    /// Zoom range, shortest focal length (mm).
    pub zoom_min_mm: f64,
    /// Zoom range, longest focal length (mm).
    pub zoom_max_mm: f64,
    /// Supersamples per pixel along each axis (2 → 2×2).
    pub supersampling: u32,
    /// Gaussian sensor noise, standard deviation in 8-bit levels (0 = none).
    pub noise_sigma: f64,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// The lens: a perspective pinhole, or a telecentric (orthographic) lens.
    #[serde(skip_serializing_if = "LensKind::is_perspective")]
    pub lens: LensKind,
    /// A telecentric lens's magnification per mm of focal length (1/mm):
    /// the sensor sees the mirror `focal_mm · this` times its size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub telecentric_magnification_per_mm: Option<f64>,
    /// A calibration file as the camera (docs/design.md §10.1): Kalibr,
    /// OpenCV or OCamCalib, relative to the scene file; held as the
    /// absolute path once loaded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration: Option<String>,
    /// A calibrated camera's direction: `down` (default) or `up`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub looking: Option<Looking>,
    /// A calibrated camera's field of view (degrees, full angle about the
    /// optical axis); rays beyond it are masked. No mask when not given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_deg: Option<f64>,
    /// A calibrated camera's viewpoint height above the floor (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera_height_mm: Option<f64>,
    /// The model read from `calibration`.
    #[serde(skip)]
    pub model: Option<Arc<CameraModel>>,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width_px: 640,
            height_px: 480,
            pixel_pitch_mm: 0.0075,
            focal_mm: 10.0,
            zoom_min_mm: 5.0,
            zoom_max_mm: 40.0,
            supersampling: 2,
            noise_sigma: 0.0,
            noise_seed: 0,
            lens: LensKind::Perspective,
            telecentric_magnification_per_mm: None,
            calibration: None,
            looking: None,
            fov_deg: None,
            camera_height_mm: None,
            model: None,
        }
    }
}

/// docs/design.md §1 and §4: the half field, its lines and colours.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FieldConfig {
    /// Field width along the goal line (mm); the field spans `x ∈ [−w/2, w/2]`.
    pub width_mm: f64,
    /// Field length from the goal line into the field (mm): `y ∈ [0, length]`.
    pub length_mm: f64,
    /// Width of the painted white lines (mm).
    pub line_width_mm: f64,
    /// Goal area (penalty box) width along the goal line (mm).
    pub goal_area_width_mm: f64,
    /// Goal area depth into the field (mm).
    pub goal_area_depth_mm: f64,
    pub carpet_color: Rgb,
    pub line_color: Rgb,
    /// Floor outside the field.
    pub floor_color: Rgb,
    /// Background: walls and sky beyond everything.
    pub sky_color: Rgb,
}

impl Default for FieldConfig {
    fn default() -> Self {
        Self {
            width_mm: 4575.0,
            length_mm: 4110.0,
            line_width_mm: 50.0,
            goal_area_width_mm: 2500.0,
            goal_area_depth_mm: 500.0,
            carpet_color: [40, 140, 50],
            line_color: [235, 235, 235],
            floor_color: [120, 120, 120],
            sky_color: [150, 150, 150],
        }
    }
}

/// docs/design.md §4: the goal, behind the goal line, mouth centred on `x = 0`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GoalConfig {
    /// Mouth width (mm).
    pub width_mm: f64,
    /// Height (mm).
    pub height_mm: f64,
    /// Depth behind the goal line (mm).
    pub depth_mm: f64,
    /// Inside of the goal (back wall, side walls, roof underside).
    pub color: Rgb,
    /// Outside faces of the goal walls.
    pub outer_color: Rgb,
}

impl Default for GoalConfig {
    fn default() -> Self {
        Self { width_mm: 1500.0, height_mm: 600.0, depth_mm: 450.0, color: [30, 60, 200], outer_color: [220, 220, 220] }
    }
}

/// docs/design.md §4 and §7: the ball.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BallConfig {
    /// Radius (mm); the ball rests on the floor, centre at this height.
    pub radius_mm: f64,
    pub color: Rgb,
    /// Rolling speed towards the goal (mm/s).
    pub speed_mm_s: f64,
}

impl Default for BallConfig {
    fn default() -> Self {
        Self { radius_mm: 100.0, color: [210, 30, 25], speed_mm_s: 600.0 }
    }
}

/// docs/design.md §4 and §7: the robot body and drive.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Body cylinder radius (mm).
    pub radius_mm: f64,
    /// Body cylinder height (mm).
    pub height_mm: f64,
    pub color: Rgb,
    /// Wheel speed when driven forward or backward (mm/s).
    pub wheel_speed_mm_s: f64,
    /// Distance between the two wheels (mm).
    pub track_mm: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self { radius_mm: 200.0, height_mm: 150.0, color: [45, 45, 50], wheel_speed_mm_s: 500.0, track_mm: 300.0 }
    }
}

/// docs/design.md §4: ambient plus one directional light, Lambertian.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LightConfig {
    /// Ambient fraction of the albedo (0–1).
    pub ambient: f64,
    /// Direct light strength (0–1).
    pub diffuse: f64,
    /// Direction towards the light, world frame (need not be unit length).
    pub direction: [f64; 3],
    /// Whether the ball and robot cast shadows.
    pub shadows: bool,
}

impl Default for LightConfig {
    fn default() -> Self {
        Self { ambient: 0.45, diffuse: 0.55, direction: [0.3, 0.5, 1.0], shadows: true }
    }
}

/// The whole scene: one TOML file, one section per table.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    pub mirror: MirrorConfig,
    pub camera: CameraConfig,
    pub field: FieldConfig,
    pub goal: GoalConfig,
    pub ball: BallConfig,
    pub robot: RobotConfig,
    pub light: LightConfig,
    pub perception: PerceptionConfig,
    pub servo: ServoConfig,
    pub sim: SimConfig,
    pub state: StateConfig,
    pub learning: LearnConfig,
}

/// The default scene file, shipped in `assets/scenes/default.toml`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../assets/scenes/default.toml");

/// Loads the scene file, or the built-in default scene when none is given.
pub fn load_scene(path: Option<&Path>) -> Result<Scene, SceneError> {
    match path {
        Some(p) => Scene::load(p),
        None => Scene::from_toml(DEFAULT_SCENE_TOML, "built-in default scene"),
    }
}

impl Scene {
    /// Loads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| SceneError::Read { path: path.display().to_string(), source })?;
        Self::from_toml_in(&text, &path.display().to_string(), path.parent())
    }

    /// Parses and validates scene TOML; `origin` names the source in
    /// messages; a calibration file's relative path is taken from the
    /// working directory.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, SceneError> {
        Self::from_toml_in(text, origin, None)
    }

    /// [`Scene::from_toml`] of a file in `dir`: relative paths in it
    /// (`camera.calibration`) are taken from there.
    pub fn from_toml_in(text: &str, origin: &str, dir: Option<&Path>) -> Result<Self, SceneError> {
        let mut scene = Self::parse(text, origin)?;
        scene.load_calibration(dir)?;
        scene.validate()?;
        Ok(scene)
    }

    /// Scene TOML as written, not yet checked nor its files read.
    fn parse(text: &str, origin: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Parse {
            path: origin.to_string(),
            message: e.message().to_string() + &span_hint(text, e.span()),
        })
    }

    /// The mirror geometry of this scene.
    pub fn mirror(&self) -> Mirror {
        Mirror {
            a2: self.mirror.a2_mm2,
            b2: self.mirror.b2_mm2,
            height: self.mirror.height_mm,
            rim_radius: self.mirror.rim_radius_mm,
        }
    }

    /// The sensor of this scene.
    pub fn sensor(&self) -> Sensor {
        Sensor { width: self.camera.width_px, height: self.camera.height_px, pitch: self.camera.pixel_pitch_mm }
    }

    /// The omni camera at focal length `focal` (mm), checked against the zoom range.
    pub fn camera_at(&self, focal: f64) -> Result<OmniCamera, SceneError> {
        self.require_eq1("eq. 1's closed-form projection")?;
        self.check_focal(focal)?;
        Ok(OmniCamera { mirror: self.mirror(), sensor: self.sensor(), focal })
    }

    /// Rejects a focal length (mm) outside the zoom range: the one check of a
    /// per-frame focal length, with one message.
    pub fn check_focal(&self, focal: f64) -> Result<(), SceneError> {
        let (lo, hi) = (self.camera.zoom_min_mm, self.camera.zoom_max_mm);
        if !focal.is_finite() || focal < lo || focal > hi {
            return Err(SceneError::FocalOutOfRange { focal_mm: focal, min_mm: lo, max_mm: hi });
        }
        Ok(())
    }

    /// The same camera at another resolution, keeping the sensor's physical
    /// size (so the same field of view): the pixel pitch scales by the width
    /// ratio, as binning does. The settings given in pixels scale with it, so
    /// the same image content maps to the same states and the zoom loop
    /// behaves the same: servo target radius (and its gain inversely,
    /// [`ServoConfig::rescaled`]), state radius thresholds, smallest blob
    /// area. The no-change bands stay: they are set by the centroid's
    /// pixel jitter, which does not scale (see [`StateConfig`]).
    pub fn resized(&self, width: u32, height: u32) -> Result<Scene, SceneError> {
        let mut s = self.clone();
        let k = width.max(1) as f64 / self.camera.width_px as f64;
        s.camera.pixel_pitch_mm = self.camera.pixel_pitch_mm / k;
        s.servo = self.servo.rescaled(k);
        s.state.ball_near_below_px *= k;
        s.state.ball_far_above_px *= k;
        s.state.goal_far_above_px *= k;
        s.perception.min_area_px = ((self.perception.min_area_px as f64 * k * k).round() as u32).max(1);
        s.camera.width_px = width;
        s.camera.height_px = height;
        s.validate()?;
        Ok(s)
    }

    /// Half the field width (mm).
    pub fn half_width(&self) -> f64 {
        self.field.width_mm / 2.0
    }

    /// Rejects a ball position (mm) that is off the field or inside the robot.
    pub fn check_ball(&self, pose: &Pose, ball: [f64; 2]) -> Result<(), SceneError> {
        let hw = self.half_width();
        if !ball[0].is_finite()
            || !ball[1].is_finite()
            || ball[0].abs() > hw
            || ball[1] < 0.0
            || ball[1] > self.field.length_mm
        {
            return Err(invalid(
                "ball",
                format!("({}, {})", ball[0], ball[1]),
                format!("ball outside the field x ∈ [{}, {hw}], y ∈ [0, {}] mm", -hw, self.field.length_mm),
            ));
        }
        let d = pose.ground_distance(nalgebra::Vector2::new(ball[0], ball[1]));
        let min = self.robot.radius_mm + self.ball.radius_mm;
        if d < min - 1e-9 {
            return Err(invalid(
                "ball",
                format!("({}, {})", ball[0], ball[1]),
                format!("ball overlaps the robot body: centre distance {d:.1} mm < {min} mm"),
            ));
        }
        Ok(())
    }

    /// Rejects a robot pose (mm, rad) that is not finite or off the floor area.
    pub fn check_robot(&self, pose: &Pose) -> Result<(), SceneError> {
        let hw = self.half_width();
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.heading.is_finite()) {
            return Err(invalid("robot", format!("({}, {}, {})", pose.x, pose.y, pose.heading), "pose must be finite"));
        }
        if pose.x.abs() > hw || pose.y < 0.0 || pose.y > self.field.length_mm {
            return Err(invalid(
                "robot",
                format!("({}, {})", pose.x, pose.y),
                format!("robot outside the field x ∈ [{}, {hw}], y ∈ [0, {}] mm", -hw, self.field.length_mm),
            ));
        }
        Ok(())
    }

    /// Checks every value for physical sense.
    pub fn validate(&self) -> Result<(), SceneError> {
        fn pos(key: &'static str, v: f64) -> Result<(), SceneError> {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(invalid(key, v, "must be a finite number > 0")) }
        }
        fn unit(key: &'static str, v: f64) -> Result<(), SceneError> {
            if v.is_finite() && (0.0..=1.0).contains(&v) { Ok(()) } else { Err(invalid(key, v, "must be in [0, 1]")) }
        }
        let m = &self.mirror;
        let hyperbolic = m.shape == MirrorShape::Hyperbolic;
        if hyperbolic {
            pos("mirror.a2_mm2", m.a2_mm2)?;
            pos("mirror.b2_mm2", m.b2_mm2)?;
            pos("mirror.height_mm", m.height_mm)?;
        }
        pos("mirror.rim_radius_mm", m.rim_radius_mm)?;
        // Every shape's keys, the camera below the mirror (docs/design.md §10).
        let geometry = m.geometry()?;
        // The rim must leave the horizon in view, else the mirror sees no field edge
        // and eq. 1 is undefined above the rim.
        let mirror = self.mirror();
        if self.is_eq1() && mirror.max_elevation() <= 0.0 {
            return Err(invalid(
                "mirror.rim_radius_mm",
                m.rim_radius_mm,
                format!(
                    "the rim must lie above the mirror focus (elevation {:.2}° ≤ 0)",
                    mirror.max_elevation().to_degrees()
                ),
            ));
        }
        let c = &self.camera;
        if c.width_px == 0 || c.width_px > 16384 {
            return Err(invalid("camera.width_px", c.width_px, "must be in 1..=16384"));
        }
        if c.height_px == 0 || c.height_px > 16384 {
            return Err(invalid("camera.height_px", c.height_px, "must be in 1..=16384"));
        }
        pos("camera.pixel_pitch_mm", c.pixel_pitch_mm)?;
        pos("camera.zoom_min_mm", c.zoom_min_mm)?;
        pos("camera.zoom_max_mm", c.zoom_max_mm)?;
        if c.zoom_min_mm > c.zoom_max_mm {
            return Err(invalid(
                "camera.zoom_min_mm",
                c.zoom_min_mm,
                format!("greater than camera.zoom_max_mm = {}", c.zoom_max_mm),
            ));
        }
        // In a scene file the key is named too.
        self.check_focal(c.focal_mm).map_err(|e| invalid("camera.focal_mm", c.focal_mm, e.to_string()))?;
        if c.supersampling == 0 || c.supersampling > 8 {
            return Err(invalid("camera.supersampling", c.supersampling, "must be in 1..=8 (samples per axis)"));
        }
        if !c.noise_sigma.is_finite() || c.noise_sigma < 0.0 {
            return Err(invalid("camera.noise_sigma", c.noise_sigma, "must be a finite number ≥ 0"));
        }
        let f = &self.field;
        pos("field.width_mm", f.width_mm)?;
        pos("field.length_mm", f.length_mm)?;
        if !f.line_width_mm.is_finite() || f.line_width_mm < 0.0 {
            return Err(invalid("field.line_width_mm", f.line_width_mm, "must be a finite number ≥ 0"));
        }
        if !(f.goal_area_width_mm.is_finite() && f.goal_area_width_mm >= 0.0 && f.goal_area_width_mm <= f.width_mm) {
            return Err(invalid("field.goal_area_width_mm", f.goal_area_width_mm, "must be in [0, field.width_mm]"));
        }
        if !(f.goal_area_depth_mm.is_finite() && f.goal_area_depth_mm >= 0.0 && f.goal_area_depth_mm <= f.length_mm) {
            return Err(invalid("field.goal_area_depth_mm", f.goal_area_depth_mm, "must be in [0, field.length_mm]"));
        }
        let g = &self.goal;
        pos("goal.width_mm", g.width_mm)?;
        pos("goal.height_mm", g.height_mm)?;
        pos("goal.depth_mm", g.depth_mm)?;
        if g.width_mm > f.width_mm {
            return Err(invalid("goal.width_mm", g.width_mm, format!("wider than the field ({} mm)", f.width_mm)));
        }
        let b = &self.ball;
        pos("ball.radius_mm", b.radius_mm)?;
        if !b.speed_mm_s.is_finite() || b.speed_mm_s < 0.0 {
            return Err(invalid("ball.speed_mm_s", b.speed_mm_s, "must be a finite number ≥ 0"));
        }
        let r = &self.robot;
        pos("robot.radius_mm", r.radius_mm)?;
        pos("robot.height_mm", r.height_mm)?;
        pos("robot.track_mm", r.track_mm)?;
        if !r.wheel_speed_mm_s.is_finite() || r.wheel_speed_mm_s < 0.0 {
            return Err(invalid("robot.wheel_speed_mm_s", r.wheel_speed_mm_s, "must be a finite number ≥ 0"));
        }
        self.validate_calibration()?;
        let calibrated = self.is_calibrated();
        if hyperbolic && !calibrated && r.height_mm >= m.height_mm {
            return Err(invalid(
                "robot.height_mm",
                r.height_mm,
                format!("the body must stay below the mirror (mirror.height_mm = {})", m.height_mm),
            ));
        }
        if !hyperbolic && !calibrated && r.height_mm >= geometry.camera_height {
            return Err(invalid(
                "robot.height_mm",
                r.height_mm,
                format!("the body must stay below the camera (at {:.1} mm)", geometry.camera_height),
            ));
        }
        let l = &self.light;
        unit("light.ambient", l.ambient)?;
        unit("light.diffuse", l.diffuse)?;
        let d = l.direction;
        if d.iter().any(|v| !v.is_finite()) || d[2] <= 0.0 {
            return Err(invalid("light.direction", format!("{d:?}"), "must be finite and point upwards (z > 0)"));
        }
        self.check_physical_sense()?;
        // Every section, also those a command does not use: a scene file is
        // right or refused as a whole.
        self.servo.validate(self)?;
        self.sim.validate(self)?;
        self.perception.validate()?;
        self.state.validate()?;
        self.learning.validate()
    }
}

/// " (line L)" for a TOML error span, so a message points into the file.
fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(s) => format!(" (line {})", text[..s.start.min(text.len())].lines().count().max(1)),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_file_equals_builtin_defaults() {
        let s = Scene::from_toml(DEFAULT_SCENE_TOML, "default.toml").unwrap();
        assert_eq!(s, Scene::default());
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-2.5e-300), "-2.5e-300");
        assert_eq!(num(55.0), "55");
        assert_eq!(num(0.0075), "0.0075");
        let text = DEFAULT_SCENE_TOML.replace("focal_mm = 10.0 ", "focal_mm = 1e308 ");
        let e = Scene::from_toml(&text, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("scene key `camera.focal_mm` = 1e308: focal length 1e308 mm"), "{e}");
    }

    #[test]
    fn a_field_imaged_onto_nothing_or_a_mirror_above_the_roof_is_refused() {
        let at = |h: &str| DEFAULT_SCENE_TOML.replace("height_mm = 250.0 ", &format!("height_mm = {h} "));
        let e = Scene::from_toml(&at("100000.0"), "t.toml").unwrap_err().to_string();
        assert!(e.contains("`mirror.height_mm` = 100000") && e.contains("frames would show next to no field"), "{e}");
        // Focus at 600 + 37 mm, the roof at 600 mm; 560 mm puts it 3 mm under.
        let e = Scene::from_toml(&at("600.0"), "t.toml").unwrap_err().to_string();
        assert!(e.contains("not below the goal's roof (goal.height_mm = 600)"), "{e}");
        assert!(Scene::from_toml(&at("560.0"), "t.toml").is_ok());
    }

    /// Each stage section is checked once, when the scene
    /// is loaded, with the one error naming the key; the servo's too, though
    /// with attention off it is unused (a scene file is right or refused as
    /// a whole).
    #[test]
    fn stage_sections_are_checked_at_load() {
        for (from, to, key) in [
            ("min_area_px = 4 ", "min_area_px = 0 ", "perception.min_area_px"),
            ("sectors = 8 ", "sectors = 0 ", "state.sectors"),
            ("alpha = 0.25", "alpha = 2.0", "learning.alpha"),
            ("dt_s = 0.03333333333333333", "dt_s = -1.0", "sim.dt_s"),
        ] {
            assert!(DEFAULT_SCENE_TOML.contains(from), "{from}");
            let e = Scene::from_toml(&DEFAULT_SCENE_TOML.replace(from, to), "t.toml").unwrap_err();
            assert!(matches!(&e, SceneError::Invalid { key: k, .. } if *k == key), "{key}: {e}");
        }
        let unstable = DEFAULT_SCENE_TOML.replace("gain_mm_per_px = 0.06", "gain_mm_per_px = 1.0");
        let e = Scene::from_toml(&unstable, "t.toml").unwrap_err();
        assert!(matches!(&e, SceneError::Invalid { key: "servo.gain_mm_per_px", .. }), "{e}");
    }
}
