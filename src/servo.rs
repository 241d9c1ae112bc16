//! Zoom servo (attention control, docs/design.md §6, paper eq. 2).
//!
//! `u_f = K (r_d − r)`: from the ball's image radius `r` measured by the
//! segmenter on frame `k` (rendered with focal length `f_k`), the servo sets
//! the focal length of frame `k + 1`: `f_{k+1} = clamp(f_k + sat(u_f))`, with
//! `sat` the lens rate limit and `clamp` the zoom range. That is the one frame
//! of delay of the real robot: a command acts on the next frame.
//!
//! # Stability
//!
//! For a fixed ball the image radius is proportional to the focal length,
//! `r = g f` with `g = 1 / (pitch · tan γ(α))` px/mm (docs/design.md §2, eq. 1), so the
//! loop is `e_{k+1} = (1 − K g) e_k`: stable iff `0 < K g < 2`, monotone (no
//! overshoot) iff `K g ≤ 1`. `g` is largest for a point at the horizon
//! (`α → 0`; a ball on the floor is always below the mirror focus), so
//! [`ServoConfig::validate`] rejects `K ≥ 2 / g_max`. The default
//! `K = 0.06 mm/px` gives `K g_max = 0.75` on the default camera.
//!
//! # Lost ball
//!
//! When the segmenter does not see the ball (out of frame at high zoom,
//! hidden by the robot body), the servo zooms out at its rate limit until the
//! ball is found again, and reports [`ServoMode::Searching`].

use serde::{Deserialize, Serialize};

pub use crate::scene::ServoConfig;
use crate::scene::{Scene, SceneError};

/// Attention control: the zoom servo on or off. The one spelling of the
/// setting (`--attention on|off` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Attention {
    /// The servo holds the ball at the target image radius.
    On,
    /// The focal length stays at the scene's `camera.focal_mm`.
    Off,
}

impl Attention {
    /// Both settings, in the order `--help` lists them.
    pub const ALL: [Attention; 2] = [Attention::On, Attention::Off];

    /// Whether the servo is on.
    pub fn is_on(self) -> bool {
        self == Attention::On
    }

    /// `on` or `off`.
    pub fn name(self) -> &'static str {
        match self {
            Attention::On => "on",
            Attention::Off => "off",
        }
    }
}

impl From<bool> for Attention {
    fn from(on: bool) -> Self {
        if on { Attention::On } else { Attention::Off }
    }
}

crate::names::named_setting!(Attention, "attention");

/// What the servo is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ServoMode {
    /// Closing the loop on the measured ball radius.
    Tracking,
    /// Ball not seen: zooming out at the rate limit.
    Searching,
}

/// The focal-length controller with its lens limits.
#[derive(Debug, Clone)]
pub struct ZoomServo {
    config: ServoConfig,
    zoom: (f64, f64),
    focal: f64,
    mode: ServoMode,
}

impl ZoomServo {
    /// A servo for `scene`, starting at the scene's start focal length.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        scene.servo.validate(scene)?;
        Ok(Self {
            config: scene.servo.clone(),
            zoom: (scene.camera.zoom_min_mm, scene.camera.zoom_max_mm),
            focal: scene.camera.focal_mm,
            mode: ServoMode::Tracking,
        })
    }

    /// Focal length (mm) of the next frame.
    pub fn focal(&self) -> f64 {
        self.focal
    }

    pub fn mode(&self) -> ServoMode {
        self.mode
    }

    pub fn config(&self) -> &ServoConfig {
        &self.config
    }

    /// Continues from a saved focal length (mm) and mode (a checkpoint).
    pub fn restore(&mut self, focal: f64, mode: ServoMode) {
        self.focal = focal.clamp(self.zoom.0, self.zoom.1);
        self.mode = mode;
    }

    /// Restarts at focal length `f` (mm), clamped to the zoom range.
    pub fn reset(&mut self, focal: f64) {
        self.focal = focal.clamp(self.zoom.0, self.zoom.1);
        self.mode = ServoMode::Tracking;
    }

    /// Takes the ball radius (px) measured on the frame just rendered with
    /// [`ZoomServo::focal`], or `None` if the ball was not seen, and returns
    /// the focal length (mm) for the next frame.
    pub fn update(&mut self, measured_radius_px: Option<f64>) -> f64 {
        let rate = self.config.rate_limit_mm_per_frame;
        let step = match measured_radius_px {
            Some(r) => {
                self.mode = ServoMode::Tracking;
                (self.config.gain_mm_per_px * (self.config.target_radius_px - r)).clamp(-rate, rate)
            }
            None => {
                self.mode = ServoMode::Searching;
                -rate
            }
        };
        self.focal = (self.focal + step).clamp(self.zoom.0, self.zoom.1);
        self.focal
    }
}

/// The focal length of each next frame, the one attention loop of the
/// project: with attention control on it is a [`ZoomServo`] fed with the
/// ball's measured image radius; off, the scene's `camera.focal_mm`, fixed.
/// The `servo` command's camera ([`crate::camera::AttentionCamera`]) and
/// every environment of [`crate::env::VecEnv`] hold one.
#[derive(Debug, Clone)]
pub struct Zoom {
    servo: Option<ZoomServo>,
    fixed_mm: f64,
}

impl Zoom {
    /// The zoom of `scene`, starting at its `camera.focal_mm`. Checks the
    /// servo settings with attention on (only then are they used).
    pub fn new(scene: &Scene, attention: Attention) -> Result<Self, SceneError> {
        let servo = if attention.is_on() { Some(ZoomServo::new(scene)?) } else { None };
        Ok(Self { servo, fixed_mm: scene.camera.focal_mm })
    }

    /// Whether the servo is on.
    pub fn attention(&self) -> Attention {
        self.servo.is_some().into()
    }

    /// Focal length (mm) the next frame is to be rendered with.
    pub fn focal(&self) -> f64 {
        self.servo.as_ref().map_or(self.fixed_mm, ZoomServo::focal)
    }

    /// The servo's mode; `None` with attention off.
    pub fn mode(&self) -> Option<ServoMode> {
        self.servo.as_ref().map(ZoomServo::mode)
    }

    /// The servo; `None` with attention off.
    pub fn servo(&self) -> Option<&ZoomServo> {
        self.servo.as_ref()
    }

    /// Restarts the servo at focal length `focal` (mm, clamped to the zoom
    /// range), e.g. at the start of a trial. With attention off it does nothing.
    pub fn reset(&mut self, focal: f64) {
        if let Some(s) = &mut self.servo {
            s.reset(focal);
        }
    }

    /// Takes the ball radius (px) measured on a frame rendered at
    /// [`Zoom::focal`] (`None`: not seen) and returns the focal length (mm)
    /// of the next frame: one frame of delay, as on the robot.
    pub fn feed(&mut self, ball_radius_px: Option<f64>) -> f64 {
        match &mut self.servo {
            Some(s) => s.update(ball_radius_px),
            None => self.fixed_mm,
        }
    }

    /// The servo's focal length (mm) and mode, for a checkpoint; `None`
    /// with attention off.
    pub fn state(&self) -> Option<(f64, ServoMode)> {
        self.servo.as_ref().map(|s| (s.focal(), s.mode()))
    }

    /// Continues from a [`Zoom::state`]; with attention off it does nothing.
    pub fn restore(&mut self, focal: f64, mode: ServoMode) {
        if let Some(s) = &mut self.servo {
            s.restore(focal, mode);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unstable_gain_is_rejected_with_its_limit() {
        let mut scene = Scene::default();
        let g = ServoConfig::plant_gain_max(&scene);
        // docs/design.md §3: horizon at 124.7 px for f = 10 mm → g_max = 12.47 px/mm.
        assert!((g - 12.47).abs() < 0.01, "{g}");
        scene.servo.gain_mm_per_px = 2.0 / g + 1e-6;
        let e = ZoomServo::new(&scene).unwrap_err().to_string();
        assert!(e.contains("unstable") && e.contains("K <"), "{e}");
        scene.servo.gain_mm_per_px = 2.0 / g - 1e-3;
        assert!(ZoomServo::new(&scene).is_ok());
    }

    #[test]
    fn linear_plant_converges_at_the_predicted_rate() {
        let scene = Scene::default();
        let mut s = ZoomServo::new(&scene).unwrap();
        // A plant r = g f with g = 8 px/mm: the error shrinks by 1 − K g = 0.52 per frame.
        let g = 8.0;
        let mut errors = vec![];
        for _ in 0..40 {
            let r = g * s.focal();
            errors.push(120.0 - r);
            s.update(Some(r));
        }
        assert!((s.focal() - 15.0).abs() < 1e-6, "{}", s.focal());
        // Past the rate-limited start, each error is 0.52 × the previous.
        let k = errors.iter().position(|e| e.abs() < 1.5 / 0.06).unwrap() + 1;
        for w in errors[k..k + 5].windows(2) {
            assert!((w[1] / w[0] - 0.52).abs() < 1e-9, "{w:?}");
        }
    }

    #[test]
    fn rate_limit_and_range_hold_and_lost_ball_zooms_out() {
        let scene = Scene::default();
        let mut s = ZoomServo::new(&scene).unwrap();
        let f0 = s.focal();
        s.update(Some(0.0)); // huge error: rate-limited step
        assert!((s.focal() - (f0 + 1.5)).abs() < 1e-12);
        for _ in 0..100 {
            s.update(Some(0.0));
        }
        assert_eq!(s.focal(), scene.camera.zoom_max_mm);
        s.update(None);
        assert_eq!(s.mode(), ServoMode::Searching);
        assert!((s.focal() - (scene.camera.zoom_max_mm - 1.5)).abs() < 1e-12);
        for _ in 0..100 {
            s.update(None);
        }
        assert_eq!(s.focal(), scene.camera.zoom_min_mm);
    }

    #[test]
    fn rescaled_servo_keeps_the_loop_gain() {
        let scene = Scene::default();
        let small = scene.resized(320, 240).unwrap();
        assert_eq!(small.servo.target_radius_px, 60.0);
        assert!((small.servo.gain_mm_per_px - 0.12).abs() < 1e-12);
        let k_g = |s: &Scene| s.servo.gain_mm_per_px * ServoConfig::plant_gain_max(s);
        assert!((k_g(&small) - k_g(&scene)).abs() < 1e-9);
        assert!(ZoomServo::new(&small).is_ok());
    }
}
