//! A command's own camera settings over a scene's ([`CameraOverrides`]),
//! and the messages that name them as the user gave them.

use super::{Scene, SceneError, num};

/// Camera settings that override a scene's for one command (`render`,
/// `servo`, `dataset`, the Python renderer); `None` keeps the scene's value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CameraOverrides {
    /// Image size (width, height) in px; the sensor keeps its physical size
    /// and the pixel-valued settings scale ([`Scene::resized`]).
    pub size: Option<(u32, u32)>,
    /// Supersamples per pixel along each axis.
    pub spp: Option<u32>,
    /// Gaussian sensor noise σ (8-bit levels).
    pub noise: Option<f64>,
    /// How messages name these settings.
    pub spelling: Spelling,
}

/// How a message names a command's own setting: as the command line or as
/// Python writes it, never as the scene key it overrides.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Spelling {
    /// `--size 1x1`, `--spp 0`, `--focal 55`.
    #[default]
    Flag,
    /// `size=(1, 1)`, `spp=0`, `focal=55`.
    Keyword,
}

impl Spelling {
    fn size(self, (w, h): (u32, u32)) -> String {
        match self {
            Spelling::Flag => format!("--size {w}x{h}"),
            Spelling::Keyword => format!("size=({w}, {h})"),
        }
    }

    fn value(self, name: &str, value: String) -> String {
        match self {
            Spelling::Flag => format!("--{name} {value}"),
            // The Python renderer's argument is `focal_mm`.
            Spelling::Keyword if name == "focal" => format!("focal_mm={value}"),
            Spelling::Keyword => format!("{name}={value}"),
        }
    }
}

/// Whether [`Scene::resized`] scales scene key `key` with the image width.
fn scales_with_size(key: &str) -> bool {
    key.starts_with("servo.") || key.starts_with("state.") || key == "perception.min_area_px"
}

impl Scene {
    /// This scene with the camera overrides applied and, when given, the
    /// start focal length `focal` (mm, checked against the zoom range),
    /// validated. A value the scene cannot take is named as the user gave it
    /// ([`SceneError::Override`]), not as the scene key it replaces.
    pub fn with_camera(mut self, camera: &CameraOverrides, focal: Option<f64>) -> Result<Scene, SceneError> {
        let spell = camera.spelling;
        let refuse = |setting: String, reason: String| SceneError::Override { setting, reason };
        if let Some((w, h)) = camera.size {
            if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
                return Err(refuse(spell.size((w, h)), "width and height must be in 1..=16384 px".into()));
            }
            let k = w as f64 / self.camera.width_px as f64;
            self = self.resized(w, h).map_err(|e| {
                // The scene was valid at its own size: what fails is a
                // pixel-valued check, stated without the key it was tried on
                // unless that key is one the size scales.
                let why = match &e {
                    SceneError::Invalid { key, value, reason } if scales_with_size(key) => {
                        format!("{key} scales to {value}: {reason}")
                    }
                    SceneError::Invalid { reason, .. } => reason.clone(),
                    other => other.to_string(),
                };
                let reason = format!(
                    "does not suit this scene, whose pixel-valued settings scale with the width (× {k:.4} from {} \
                     px): {why}",
                    self.camera.width_px
                );
                refuse(spell.size((w, h)), reason)
            })?;
        }
        if let Some(n) = camera.spp {
            if !(1..=8).contains(&n) {
                return Err(refuse(spell.value("spp", n.to_string()), "must be in 1..=8 (samples per axis)".into()));
            }
            self.camera.supersampling = n;
        }
        if let Some(s) = camera.noise {
            if !(s.is_finite() && s >= 0.0) {
                return Err(refuse(spell.value("noise", num(s)), "must be a finite number ≥ 0 (8-bit levels)".into()));
            }
            self.camera.noise_sigma = s;
        }
        if let Some(f) = focal {
            self.check_focal(f).map_err(|e| refuse(spell.value("focal", num(f)), e.to_string()))?;
            self.camera.focal_mm = f;
        }
        self.validate()?;
        Ok(self)
    }
}
