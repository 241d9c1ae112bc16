//! docs/design.md §2 and §10: the mirror (`[mirror]`) and the lens
//! (`[camera] lens`), as a scene file gives them, checked, and as the
//! [`MirrorCamera`] of [`crate::optics`].

use serde::{Deserialize, Serialize};

use nalgebra::Vector3;

use super::{CameraConfig, Scene, SceneError, invalid};
use crate::optics::{Lens, MAX_PROFILE_POINTS, MirrorCamera, Profile, Quadric, SceneCamera, Surface, tilt_matrix};

/// The scene files of every other camera (`assets/scenes/`), by name:
/// one per mirror shape and two misaligned mirrors.
pub const EXAMPLE_SCENES: [(&str, &str); 6] = [
    ("spherical", include_str!("../../assets/scenes/spherical.toml")),
    ("conic", include_str!("../../assets/scenes/conic.toml")),
    ("parabolic", include_str!("../../assets/scenes/parabolic.toml")),
    ("profile", include_str!("../../assets/scenes/profile.toml")),
    ("hyperbolic-tilted", include_str!("../../assets/scenes/hyperbolic-tilted.toml")),
    ("profile-tilted", include_str!("../../assets/scenes/profile-tilted.toml")),
];

/// The mirror's shape (`[mirror] shape`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MirrorShape {
    /// `a2_mm2`, `b2_mm2`, `height_mm` (its centre), `rim_radius_mm`.
    #[default]
    Hyperbolic,
    /// `radius_mm`, `centre_height_mm`: the sphere's lower cap.
    Spherical,
    /// `half_angle_deg` (surface to axis), `apex_height_mm`: apex down.
    Conic,
    /// `param_mm` h, `focus_height_mm`: `z − z_f = (ρ² − h²)/(2h)`, vertex down.
    Parabolic,
    /// `profile_mm`: points `[ρ, z]` of any turned mirror (z above the floor).
    Profile,
}

impl MirrorShape {
    /// Its name in a scene file.
    pub fn name(self) -> &'static str {
        match self {
            MirrorShape::Hyperbolic => "hyperbolic",
            MirrorShape::Spherical => "spherical",
            MirrorShape::Conic => "conic",
            MirrorShape::Parabolic => "parabolic",
            MirrorShape::Profile => "profile",
        }
    }

    fn is_hyperbolic(&self) -> bool {
        *self == MirrorShape::Hyperbolic
    }
}

/// The lens (`[camera] lens`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LensKind {
    #[default]
    Perspective,
    Telecentric,
}

impl LensKind {
    pub(crate) fn is_perspective(&self) -> bool {
        *self == LensKind::Perspective
    }
}

/// docs/design.md §2 and §10: the mirror. Keys not of the chosen shape are
/// refused; `rim_radius_mm`, `camera_height_mm`, `offset_mm` and `tilt_deg`
/// are of every shape.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MirrorConfig {
    #[serde(skip_serializing_if = "MirrorShape::is_hyperbolic")]
    pub shape: MirrorShape,
    /// a² of the hyperboloid (mm²).
    pub a2_mm2: f64,
    /// b² of the hyperboloid (mm²).
    pub b2_mm2: f64,
    /// Height of the hyperboloid centre above the floor (mm).
    pub height_mm: f64,
    /// Rim radius of the mirror (mm); beyond it the black holder is seen.
    pub rim_radius_mm: f64,
    /// Spherical: the sphere's radius (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_mm: Option<f64>,
    /// Spherical: its centre's height above the floor (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre_height_mm: Option<f64>,
    /// Conic: the angle between surface and axis (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_angle_deg: Option<f64>,
    /// Conic: the apex's height above the floor (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub apex_height_mm: Option<f64>,
    /// Parabolic: the parameter h (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param_mm: Option<f64>,
    /// Parabolic: the focus's height above the floor (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub focus_height_mm: Option<f64>,
    /// Profile: points `[ρ, z]` (mm; `z` above the floor) from the axis
    /// (`ρ = 0`, the vertex) outwards, ρ strictly increasing, z never
    /// falling; a monotone cubic through them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_mm: Option<Vec<[f64; 2]>>,
    /// Height of the camera (pinhole or lens) above the floor (mm); for the
    /// hyperbolic mirror its lower focus when not given (a central camera),
    /// needed for the others.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera_height_mm: Option<f64>,
    /// The mirror's shift against the camera, robot frame (mm).
    #[serde(skip_serializing_if = "is_zero")]
    pub offset_mm: [f64; 2],
    /// The mirror's tilt about its vertex: about `x` (the heading), then
    /// about `y` (degrees).
    #[serde(skip_serializing_if = "is_zero")]
    pub tilt_deg: [f64; 2],
}

fn is_zero(v: &[f64; 2]) -> bool {
    v[0] == 0.0 && v[1] == 0.0
}

impl Default for MirrorConfig {
    fn default() -> Self {
        Self {
            shape: MirrorShape::Hyperbolic,
            a2_mm2: 233.3,
            b2_mm2: 1135.7,
            height_mm: 250.0,
            rim_radius_mm: 9.0,
            radius_mm: None,
            centre_height_mm: None,
            half_angle_deg: None,
            apex_height_mm: None,
            param_mm: None,
            focus_height_mm: None,
            profile_mm: None,
            camera_height_mm: None,
            offset_mm: [0.0; 2],
            tilt_deg: [0.0; 2],
        }
    }
}

/// A mirror and where it sits: its surface, its vertex height (mm) and the
/// camera height (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorGeometry {
    pub surface: Surface,
    pub vertex_height: f64,
    pub camera_height: f64,
}

impl MirrorConfig {
    /// Whether eq. 1 describes this mirror with `camera`: the hyperboloid,
    /// coaxial, seen by a perspective pinhole at its lower focus.
    pub fn is_eq1(&self, camera: &CameraConfig) -> bool {
        let c = (self.a2_mm2 + self.b2_mm2).sqrt();
        self.shape == MirrorShape::Hyperbolic
            && is_zero(&self.offset_mm)
            && is_zero(&self.tilt_deg)
            && camera.lens == LensKind::Perspective
            && self.camera_height_mm.is_none_or(|h| h == self.height_mm - c)
    }

    /// The keys of each shape besides the common ones.
    fn own_keys(&self) -> [(&'static str, Option<f64>, MirrorShape); 6] {
        [
            ("mirror.radius_mm", self.radius_mm, MirrorShape::Spherical),
            ("mirror.centre_height_mm", self.centre_height_mm, MirrorShape::Spherical),
            ("mirror.half_angle_deg", self.half_angle_deg, MirrorShape::Conic),
            ("mirror.apex_height_mm", self.apex_height_mm, MirrorShape::Conic),
            ("mirror.param_mm", self.param_mm, MirrorShape::Parabolic),
            ("mirror.focus_height_mm", self.focus_height_mm, MirrorShape::Parabolic),
        ]
    }

    /// The value of a key the shape needs, refused when missing or not a
    /// finite number > 0.
    fn need(&self, key: &'static str, v: Option<f64>) -> Result<f64, SceneError> {
        match v {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(invalid(key, x, "must be a finite number > 0")),
            None => Err(invalid(key, "(missing)", format!("shape {} needs it", self.shape.name()))),
        }
    }

    /// The mirror's surface and placement, every key checked: the keys of
    /// another shape refused, the camera below the mirror's vertex.
    pub fn geometry(&self) -> Result<MirrorGeometry, SceneError> {
        let defaults = MirrorConfig::default();
        for (key, v, shape) in self.own_keys() {
            if v.is_some() && shape != self.shape {
                return Err(invalid(
                    key,
                    v.unwrap_or_default(),
                    format!("a key of shape {}, not of shape {}", shape.name(), self.shape.name()),
                ));
            }
        }
        if self.shape != MirrorShape::Hyperbolic {
            for (key, v, d) in [
                ("mirror.a2_mm2", self.a2_mm2, defaults.a2_mm2),
                ("mirror.b2_mm2", self.b2_mm2, defaults.b2_mm2),
                ("mirror.height_mm", self.height_mm, defaults.height_mm),
            ] {
                if v != d {
                    return Err(invalid(
                        key,
                        v,
                        format!("a key of shape hyperbolic, not of shape {}", self.shape.name()),
                    ));
                }
            }
        }
        let rim = self.rim_radius_mm;
        if !(rim.is_finite() && rim > 0.0) {
            return Err(invalid("mirror.rim_radius_mm", rim, "must be a finite number > 0"));
        }
        if self.profile_mm.is_some() && self.shape != MirrorShape::Profile {
            return Err(invalid(
                "mirror.profile_mm",
                "[…]",
                format!("a key of shape profile, not of shape {}", self.shape.name()),
            ));
        }
        let (surface, vertex_height, central_camera) = match self.shape {
            MirrorShape::Hyperbolic => {
                let (a2, b2) = (self.a2_mm2, self.b2_mm2);
                let q = Quadric::hyperbolic(a2, b2, rim);
                (q, self.height_mm + b2.sqrt(), Some(self.height_mm - (a2 + b2).sqrt()))
            }
            MirrorShape::Profile => {
                let (profile, vertex) = self.profile(rim)?;
                return self.placed(Surface::Profile(profile), vertex, None);
            }
            MirrorShape::Spherical => {
                let r = self.need("mirror.radius_mm", self.radius_mm)?;
                let zc = self.need("mirror.centre_height_mm", self.centre_height_mm)?;
                if rim >= r {
                    return Err(invalid(
                        "mirror.rim_radius_mm",
                        rim,
                        format!("must be smaller than the sphere (mirror.radius_mm = {r})"),
                    ));
                }
                (Quadric::spherical(r, rim), zc - r, None)
            }
            MirrorShape::Conic => {
                let deg = self.need("mirror.half_angle_deg", self.half_angle_deg)?;
                if deg >= 90.0 {
                    return Err(invalid("mirror.half_angle_deg", deg, "must be below 90 (a cone, not a plane)"));
                }
                let apex = self.need("mirror.apex_height_mm", self.apex_height_mm)?;
                (Quadric::conic(deg.to_radians(), rim), apex, None)
            }
            MirrorShape::Parabolic => {
                let h = self.need("mirror.param_mm", self.param_mm)?;
                let zf = self.need("mirror.focus_height_mm", self.focus_height_mm)?;
                (Quadric::parabolic(h, rim), zf - h / 2.0, None)
            }
        };
        self.placed(Surface::Quadric(surface), vertex_height, central_camera)
    }

    /// The profile of shape `profile`, checked, and its vertex height (mm).
    fn profile(&self, rim: f64) -> Result<(Profile, f64), SceneError> {
        let key = "mirror.profile_mm";
        let Some(p) = &self.profile_mm else {
            return Err(invalid(key, "(missing)", "shape profile needs it"));
        };
        let bad = |reason: String| Err(invalid(key, format!("{} points", p.len()), reason));
        if p.len() < 3 || p.len() > MAX_PROFILE_POINTS {
            return bad(format!("needs 3 to {MAX_PROFILE_POINTS} points [ρ, z]"));
        }
        if p.iter().flatten().any(|v| !v.is_finite()) {
            return bad("every value must be finite".into());
        }
        if p[0][0] != 0.0 {
            return bad(format!("must start on the axis (ρ = 0, not {})", p[0][0]));
        }
        for (k, w) in p.windows(2).enumerate() {
            if w[1][0] <= w[0][0] {
                return bad(format!(
                    "ρ must increase strictly (point {} at {} after {}): the profile must be single-valued",
                    k + 1,
                    w[1][0],
                    w[0][0]
                ));
            }
            if w[1][1] < w[0][1] {
                return bad(format!(
                    "z must not fall outwards (point {} at {} mm after {} mm)",
                    k + 1,
                    w[1][1],
                    w[0][1]
                ));
            }
        }
        let last = p[p.len() - 1][0];
        if rim > last {
            return Err(invalid(
                "mirror.rim_radius_mm",
                rim,
                format!("lies beyond the profile's last point (ρ = {last} mm)"),
            ));
        }
        Ok((Profile::new(p, rim), p[0][1]))
    }

    /// The checks every shape shares: the camera below the vertex, offset and tilt bounds.
    fn placed(
        &self,
        surface: Surface,
        vertex_height: f64,
        central_camera: Option<f64>,
    ) -> Result<MirrorGeometry, SceneError> {
        let rim = self.rim_radius_mm;
        let camera_height = match (self.camera_height_mm, central_camera) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => {
                return Err(invalid(
                    "mirror.camera_height_mm",
                    "(missing)",
                    format!("shape {} needs the camera's height", self.shape.name()),
                ));
            }
        };
        // A derived camera under the floor is refused with the key that put it there.
        if self.camera_height_mm.is_some() && !(camera_height.is_finite() && camera_height > 0.0) {
            return Err(invalid(
                "mirror.camera_height_mm",
                camera_height,
                "puts the camera on or under the floor: it must be a finite number > 0",
            ));
        }
        if camera_height >= vertex_height {
            return Err(invalid(
                "mirror.camera_height_mm",
                camera_height,
                format!(
                    "puts the camera at or above the mirror's lowest point ({vertex_height:.1} mm): it must look up at \
                     the mirror from below"
                ),
            ));
        }
        for (key, v, most) in [("mirror.offset_mm", self.offset_mm, rim), ("mirror.tilt_deg", self.tilt_deg, 30.0)] {
            if !v.iter().all(|x| x.is_finite() && x.abs() < most) {
                return Err(invalid(key, format!("{v:?}"), format!("each must be finite and under {most} in size")));
            }
        }
        Ok(MirrorGeometry { surface, vertex_height, camera_height })
    }

    /// The camera of this mirror at focal length `focal` (mm) with the
    /// `camera` settings (lens, sensor).
    pub fn camera(&self, camera: &CameraConfig, focal: f64) -> Result<MirrorCamera, SceneError> {
        let g = self.geometry()?;
        let lens = match camera.lens {
            LensKind::Perspective => {
                if let Some(k) = camera.telecentric_magnification_per_mm {
                    return Err(invalid(
                        "camera.telecentric_magnification_per_mm",
                        k,
                        "a key of lens telecentric, not of lens perspective",
                    ));
                }
                Lens::Perspective
            }
            LensKind::Telecentric => {
                let k = camera.telecentric_magnification_per_mm;
                match k {
                    Some(k) if k.is_finite() && k > 0.0 => Lens::Telecentric { magnification_per_mm: k },
                    Some(k) => {
                        return Err(invalid(
                            "camera.telecentric_magnification_per_mm",
                            k,
                            "must be a finite number > 0",
                        ));
                    }
                    None => {
                        return Err(invalid(
                            "camera.telecentric_magnification_per_mm",
                            "(missing)",
                            "lens telecentric needs it",
                        ));
                    }
                }
            }
        };
        let tilt = [self.tilt_deg[0].to_radians(), self.tilt_deg[1].to_radians()];
        Ok(MirrorCamera {
            surface: g.surface,
            rot: tilt_matrix(tilt),
            shift: Vector3::new(self.offset_mm[0], self.offset_mm[1], g.vertex_height),
            lens,
            camera_height: g.camera_height,
            focal,
            pitch: camera.pixel_pitch_mm,
            width: camera.width_px,
            height: camera.height_px,
        })
    }
}

/// The camera of a scene, whichever it is (docs/design.md §10).
impl Scene {
    /// Whether eq. 1 describes this scene's camera: the hyperbolic mirror,
    /// coaxial, seen by a perspective pinhole at its lower focus
    /// (docs/design.md §10).
    pub fn is_eq1(&self) -> bool {
        !self.is_calibrated() && self.mirror.is_eq1(&self.camera)
    }

    /// Refuses a camera that eq. 1 does not describe, for `what` (a stage
    /// that rests on eq. 1), naming the camera.
    pub fn require_eq1(&self, what: &'static str) -> Result<(), SceneError> {
        if self.is_eq1() {
            return Ok(());
        }
        if let Some(model) = &self.camera.model {
            return Err(SceneError::NeedsEq1 {
                what,
                camera: format!("the calibrated {} camera of {}", model.name, model.path),
            });
        }
        let m = &self.mirror;
        let mut camera = format!("a {} mirror", m.shape.name());
        if m.offset_mm != [0.0; 2] || m.tilt_deg != [0.0; 2] {
            camera += ", offset or tilted";
        }
        if self.camera.lens == LensKind::Telecentric {
            camera += ", seen by a telecentric lens";
        } else if m.shape == MirrorShape::Hyperbolic && m.camera_height_mm.is_some() {
            camera += ", the pinhole off its focus";
        }
        Err(SceneError::NeedsEq1 { what, camera })
    }

    /// Refuses a calibrated camera for `what` (a stage that rests on a mirror).
    pub fn require_mirror(&self, what: &'static str) -> Result<(), SceneError> {
        match &self.camera.model {
            Some(m) => Err(SceneError::NeedsMirror { what, model: m.name.clone(), path: m.path.clone() }),
            None => Ok(()),
        }
    }

    /// The ray-traced camera of this scene at focal length `focal` (mm,
    /// checked): any mirror and lens ([`crate::optics`]).
    pub fn mirror_camera(&self, focal: f64) -> Result<MirrorCamera, SceneError> {
        self.require_mirror("the traced mirror camera")?;
        self.check_focal(focal)?;
        self.mirror.camera(&self.camera, focal)
    }

    /// The camera at focal length `focal` (mm, checked): eq. 1's closed form
    /// where it holds, the traced mirror elsewhere.
    pub fn optics(&self, focal: f64) -> Result<SceneCamera, SceneError> {
        if self.is_calibrated() {
            Ok(SceneCamera::Calibrated(self.calibrated_camera(focal)?))
        } else if self.is_eq1() {
            Ok(SceneCamera::Eq1(self.camera_at(focal)?))
        } else {
            Ok(SceneCamera::Traced(self.mirror_camera(focal)?))
        }
    }
}
