//! A user's calibrated camera (docs/design.md §10.1): a Kalibr, OpenCV or
//! OCamCalib model as the scene's camera, seen from one viewpoint on the
//! robot's axis, looking down or up. The models are central: every pixel's
//! ray leaves the viewpoint.
//!
//! # Frames and pixels
//!
//! Every model maps directions in the OpenCV camera frame (`x` image right,
//! `y` image down, `z` the optical axis) to pixels with integer centres, as
//! its file gives them. OCamCalib's own frame (`x` along rows, `y` along
//! columns, the optical axis `−z`) is turned into it: `x = y_o`, `y = x_o`,
//! `z = −z_o`. The camera frame sits in the robot frame (`X` heading, `Y`
//! left, `Z` up) with image-up = heading, as the mirror's virtual camera of
//! [`crate::calib`]: looking down `(x, y, z) = (−Y, −X, −Z)`, looking up
//! `(x, y, z) = (Y, −X, Z)` (both proper rotations).
//!
//! The file's intrinsics hold at the scene's `focal_mm` and the file's
//! resolution. At focal length `f` the focal terms scale by `f / focal_mm`
//! (the image scales about the principal point); at another resolution
//! (`--size`) the whole model scales by `width / file width`.

use std::sync::Arc;

use nalgebra::Vector3;

use super::Optics;
use super::{MeiModel, OcamModel, file_to_spec_px};
use crate::geometry::{ImagePoint, Pose, image_polar};

/// Pinhole intrinsics (px, integer pixel centres): `u = fx·x + skew·y + cx`,
/// `v = fy·y + cy` of normalised coordinates `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    /// `K[0][1]` (px).
    pub skew: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    fn pixel(self, x: f64, y: f64) -> (f64, f64) {
        (self.fx * x + self.skew * y + self.cx, self.fy * y + self.cy)
    }

    fn normalised(self, u: f64, v: f64) -> (f64, f64) {
        let y = (v - self.cy) / self.fy;
        ((u - self.cx - self.skew * y) / self.fx, y)
    }
}

/// How a calibrated model maps directions to pixels.
#[derive(Debug, Clone, PartialEq)]
pub enum LensModel {
    /// The unified (Mei) model with radial-tangential distortion: Kalibr
    /// `omni` + `radtan`/`none`, OpenCV `cv::omnidir`; with `ξ = 0` the
    /// pinhole (Kalibr `pinhole` + `radtan`/`none`).
    Unified(MeiModel),
    /// Double sphere (Usenko et al. 2018, Kalibr `ds`): `ξ`, `α` (unitless).
    DoubleSphere { k: Intrinsics, xi: f64, alpha: f64 },
    /// Enhanced unified (Khomutenko et al. 2016, Kalibr `eucm`): `α`, `β` (unitless).
    Eucm { k: Intrinsics, alpha: f64, beta: f64 },
    /// Kannala–Brandt equidistant (Kalibr `pinhole` + `equidistant`, OpenCV
    /// `cv::fisheye`): `θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)`, `θ`
    /// the angle from the optical axis (rad), taken with `atan2` so that a
    /// lens past 180° is served.
    KannalaBrandt {
        k: Intrinsics,
        coeffs: [f64; 4],
        /// Largest `θ` (rad) up to which `θ_d` grows.
        theta_max: f64,
    },
    /// OCamCalib's polynomial model, its C code's conventions.
    Ocam(OcamModel),
}

/// The file format a model came from (and `calib` re-exports it to).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// A Kalibr camchain YAML.
    Kalibr,
    /// An OpenCV `cv::FileStorage` YAML (`cv::omnidir` or `model: fisheye`).
    OpenCv,
    /// OCamCalib's `calib_results.txt`.
    OcamCalib,
}

impl FileFormat {
    /// `kalibr`, `opencv` or `ocamcalib`, as `calib --format` names it.
    pub fn name(self) -> &'static str {
        match self {
            FileFormat::Kalibr => "kalibr",
            FileFormat::OpenCv => "opencv",
            FileFormat::OcamCalib => "ocamcalib",
        }
    }
}

/// A calibrated camera model as read from its file (docs/design.md §10.1).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub lens: LensModel,
    /// The file's image size (px).
    pub width: u32,
    pub height: u32,
    /// Where it was read from, and its bytes (`calib` writes them back
    /// unchanged where the format and settings are the file's).
    pub format: FileFormat,
    pub path: String,
    pub bytes: Vec<u8>,
    /// The key that holds the model's shape terms, for messages.
    pub shape_key: &'static str,
    /// The model's name, as its file spells it (`omni-radtan`, `ds`, `fisheye`, `ocam`).
    pub name: String,
    /// The focal length (mm) at which the file's intrinsics hold: the
    /// scene's `focal_mm` when the scene was loaded (0 until then).
    pub focal_mm: f64,
}

impl CameraModel {
    /// The principal point (px, docs/design.md §3 continuous coordinates)
    /// in an image `width` px wide: the model scaled to that width.
    pub fn centre_at(&self, width: u32) -> (f64, f64) {
        let (pu, pv) = self.lens.principal_point();
        let (u, v) = file_to_spec_px(pu, pv);
        let k = f64::from(width) / f64::from(self.width);
        (u * k, v * k)
    }
}

impl LensModel {
    /// Pixel (px, integer centres) of a camera-frame direction; `None`
    /// where the model has no image of it.
    pub fn project(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let n = p.norm();
        if !n.is_finite() || n <= 0.0 {
            return None;
        }
        let (x, y, z) = (p.x / n, p.y / n, p.z / n);
        match self {
            LensModel::Unified(m) => m.project(p),
            LensModel::DoubleSphere { k, xi, alpha } => {
                let (xi, a) = (*xi, *alpha);
                let d1 = 1.0;
                let zx = xi * d1 + z;
                let d2 = (x * x + y * y + zx * zx).sqrt();
                let w1 = if a <= 0.5 { a / (1.0 - a) } else { (1.0 - a) / a };
                let w2 = (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt();
                if z <= -w2 * d1 {
                    return None;
                }
                let den = a * d2 + (1.0 - a) * zx;
                Some(k.pixel(x / den, y / den))
            }
            LensModel::Eucm { k, alpha, beta } => {
                let (a, b) = (*alpha, *beta);
                let rho = (b * (x * x + y * y) + z * z).sqrt();
                let w = if a <= 0.5 { a / (1.0 - a) } else { (1.0 - a) / a };
                if z <= -w * rho {
                    return None;
                }
                let den = a * rho + (1.0 - a) * z;
                Some(k.pixel(x / den, y / den))
            }
            LensModel::KannalaBrandt { k, coeffs, theta_max } => {
                let r = x.hypot(y);
                let theta = r.atan2(z);
                if theta > *theta_max {
                    return None;
                }
                let td = kb_theta_d(coeffs, theta);
                // On the axis θ_d / r → 1.
                let s = if r > 1e-15 { td / r } else { 1.0 };
                Some(k.pixel(x * s, y * s))
            }
            LensModel::Ocam(m) => {
                // Camera frame → OCamCalib frame: (x_o, y_o, z_o) = (y, x, −z).
                let [row, col] = m.world2cam([y, x, -z]);
                Some((col, row))
            }
        }
    }

    /// The unit camera-frame direction of pixel `(u, v)` (px, integer
    /// centres); `None` where the model has no ray.
    pub fn unproject(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let d = match self {
            LensModel::Unified(m) => return m.unproject(u, v),
            LensModel::DoubleSphere { k, xi, alpha } => {
                let (xi, a) = (*xi, *alpha);
                let (mx, my) = k.normalised(u, v);
                let r2 = mx * mx + my * my;
                if a > 0.5 && r2 > 1.0 / (2.0 * a - 1.0) {
                    return None;
                }
                let mz = (1.0 - a * a * r2) / (a * (1.0 - (2.0 * a - 1.0) * r2).sqrt() + 1.0 - a);
                let disc = mz * mz + (1.0 - xi * xi) * r2;
                if disc < 0.0 {
                    return None;
                }
                let s = (mz * xi + disc.sqrt()) / (mz * mz + r2);
                let d = Vector3::new(s * mx, s * my, s * mz - xi);
                // Only rays that the projection takes back (its domain).
                let w1 = if a <= 0.5 { a / (1.0 - a) } else { (1.0 - a) / a };
                let w2 = (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt();
                if d.z <= -w2 * d.norm() {
                    return None;
                }
                d
            }
            LensModel::Eucm { k, alpha, beta } => {
                let (a, b) = (*alpha, *beta);
                let (mx, my) = k.normalised(u, v);
                let r2 = mx * mx + my * my;
                if a > 0.5 && r2 > 1.0 / (b * (2.0 * a - 1.0)) {
                    return None;
                }
                let mz = (1.0 - b * a * a * r2) / (a * (1.0 - (2.0 * a - 1.0) * b * r2).sqrt() + 1.0 - a);
                let d = Vector3::new(mx, my, mz);
                let w = if a <= 0.5 { a / (1.0 - a) } else { (1.0 - a) / a };
                if d.z <= -w * (b * (mx * mx + my * my) + mz * mz).sqrt() {
                    return None;
                }
                d
            }
            LensModel::KannalaBrandt { k, coeffs, theta_max } => {
                let (mx, my) = k.normalised(u, v);
                let td = mx.hypot(my);
                let theta = kb_theta(coeffs, *theta_max, td)?;
                if td <= 1e-15 {
                    return Some(Vector3::z());
                }
                let s = theta.sin() / td;
                Vector3::new(mx * s, my * s, theta.cos())
            }
            LensModel::Ocam(m) => {
                let [xo, yo, zo] = m.cam2world([v, u]);
                Vector3::new(yo, xo, -zo)
            }
        };
        let n = d.norm();
        (n.is_finite() && n > 0.0).then(|| d / n)
    }

    /// The principal point (px, integer centres): where the optical axis is seen.
    pub fn principal_point(&self) -> (f64, f64) {
        match self {
            LensModel::Unified(m) => (m.cx, m.cy),
            LensModel::DoubleSphere { k, .. } | LensModel::Eucm { k, .. } | LensModel::KannalaBrandt { k, .. } => {
                (k.cx, k.cy)
            }
            LensModel::Ocam(m) => (m.yc, m.xc),
        }
    }
}

/// `θ_d(θ)` of the Kannala–Brandt model.
pub fn kb_theta_d(c: &[f64; 4], theta: f64) -> f64 {
    let t2 = theta * theta;
    theta * (1.0 + t2 * (c[0] + t2 * (c[1] + t2 * (c[2] + t2 * c[3]))))
}

/// The largest `θ ≤ π` (rad) up to which `θ_d` keeps growing.
pub fn kb_theta_max(c: &[f64; 4]) -> f64 {
    let slope = |t: f64| {
        let t2 = t * t;
        1.0 + t2 * (3.0 * c[0] + t2 * (5.0 * c[1] + t2 * (7.0 * c[2] + t2 * 9.0 * c[3])))
    };
    let n = 4096;
    let step = std::f64::consts::PI / n as f64;
    for i in 1..=n {
        let t = i as f64 * step;
        if slope(t) <= 0.0 {
            // The slope's zero, bisected in the last step.
            let (mut lo, mut hi) = (t - step, t);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if slope(mid) > 0.0 { lo = mid } else { hi = mid }
            }
            return lo;
        }
    }
    std::f64::consts::PI
}

/// `θ` (rad) with `θ_d(θ) = td` on `[0, θ_max]`, where `θ_d` grows:
/// bisection to the last bits; `None` past `θ_d(θ_max)`.
fn kb_theta(c: &[f64; 4], theta_max: f64, td: f64) -> Option<f64> {
    if !(td.is_finite() && td >= 0.0) || td > kb_theta_d(c, theta_max) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, theta_max);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if kb_theta_d(c, mid) < td { lo = mid } else { hi = mid }
    }
    Some(0.5 * (lo + hi))
}

/// Which way the calibrated camera looks (`[camera] looking`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Looking {
    /// Straight down at the floor, as a mirror's virtual camera.
    #[default]
    Down,
    /// Straight up (a fisheye facing the sky).
    Up,
}

/// A calibrated camera in the scene at one focal length and resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedCamera {
    pub model: Arc<CameraModel>,
    pub looking: Looking,
    /// Height of the viewpoint above the floor (mm).
    pub camera_height: f64,
    /// `cos` of half the field of view (`fov_deg`): rays farther from the
    /// optical axis are masked; `-1` (no mask) when not given.
    pub cos_half_fov: f64,
    /// File px per scene px: `1 / (k · s)`, `k` the resolution ratio, `s =
    /// f / focal_mm`.
    pub file_per_px: f64,
    /// Scene image size (px) and the resolution ratio `k` (scene / file).
    pub width: u32,
    pub height: u32,
    pub k: f64,
}

impl CalibratedCamera {
    /// The camera of `model` at focal length `focal` (mm) in an image of
    /// `width × height` px.
    pub fn new(
        model: Arc<CameraModel>,
        looking: Looking,
        camera_height: f64,
        fov_deg: Option<f64>,
        focal: f64,
        (width, height): (u32, u32),
    ) -> Self {
        let focal_ref = model.focal_mm;
        let k = width as f64 / model.width as f64;
        let cos_half_fov = fov_deg.map_or(-1.0, |d| (0.5 * d).to_radians().cos());
        CalibratedCamera {
            model,
            looking,
            camera_height,
            cos_half_fov,
            file_per_px: focal_ref / (k * focal),
            width,
            height,
            k,
        }
    }

    /// This camera at another focal length (mm).
    pub fn at_focal(&self, focal: f64) -> Self {
        CalibratedCamera { file_per_px: self.model.focal_mm / (self.k * focal), ..self.clone() }
    }

    /// Principal point (px, docs/design.md §3 continuous coordinates, this resolution).
    pub fn centre(&self) -> (f64, f64) {
        self.model.centre_at(self.width)
    }

    /// Scene pixel (continuous) → file pixel (integer centres) of the model:
    /// offsets from the principal point are the same in both conventions.
    pub fn to_file(&self, u: f64, v: f64) -> (f64, f64) {
        let (cu, cv) = self.centre();
        let (fu, fv) = self.model.lens.principal_point();
        (fu + (u - cu) * self.file_per_px, fv + (v - cv) * self.file_per_px)
    }

    /// File pixel → scene pixel (inverse of [`Self::to_file`]).
    pub fn from_file(&self, fu: f64, fv: f64) -> (f64, f64) {
        let (cu, cv) = self.centre();
        let (pu, pv) = self.model.lens.principal_point();
        (cu + (fu - pu) / self.file_per_px, cv + (fv - pv) / self.file_per_px)
    }

    /// A camera-frame direction in the robot frame.
    pub fn camera_to_robot(&self, q: Vector3<f64>) -> Vector3<f64> {
        match self.looking {
            Looking::Down => Vector3::new(-q.y, -q.x, -q.z),
            Looking::Up => Vector3::new(-q.y, q.x, q.z),
        }
    }

    /// A robot-frame direction in the camera frame (inverse of [`Self::camera_to_robot`]).
    pub fn robot_to_camera(&self, d: Vector3<f64>) -> Vector3<f64> {
        match self.looking {
            Looking::Down => Vector3::new(-d.y, -d.x, -d.z),
            Looking::Up => Vector3::new(d.y, -d.x, d.z),
        }
    }

    /// The largest image radius (px, this resolution and focal length)
    /// from the principal point at which the camera has rays (model and
    /// field of view), along image-right; at most `4 (W + H)`.
    pub fn reach_px(&self) -> f64 {
        let (cu, cv) = self.centre();
        let cap = 4.0 * f64::from(self.width + self.height);
        let step = 0.25;
        let mut r = step;
        while r < cap && self.camera_ray(cu + r, cv).is_some() {
            r += step;
        }
        r - step
    }

    /// The viewpoint in the robot frame (mm).
    pub fn viewpoint(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.camera_height)
    }

    /// The unit camera-frame ray of scene pixel `(u, v)` (px), `None`
    /// outside the model or the field of view.
    pub fn camera_ray(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        self.unmasked_ray(u, v).filter(|q| q.z >= self.cos_half_fov)
    }

    /// [`Self::camera_ray`] without the field-of-view mask.
    pub fn unmasked_ray(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let (fu, fv) = self.to_file(u, v);
        self.model.lens.unproject(fu, fv)
    }

    /// Scene pixel of a robot-frame point (mm); `None` where it is not seen.
    pub fn project_robot(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let q = self.robot_to_camera(p - self.viewpoint());
        let n = q.norm();
        if n.is_nan() || n <= 0.0 || q.z / n < self.cos_half_fov {
            return None;
        }
        let (fu, fv) = self.model.lens.project(q)?;
        Some(self.from_file(fu, fv))
    }
}

impl Optics for CalibratedCamera {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn centre(&self) -> (f64, f64) {
        CalibratedCamera::centre(self)
    }

    fn robot_ray(&self, u: f64, v: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        Some((self.viewpoint(), self.camera_to_robot(self.camera_ray(u, v)?)))
    }

    fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<(ImagePoint, Vector3<f64>)> {
        let (u, v) = self.project_robot(pose.world_to_robot(p))?;
        let (cx, cy) = CalibratedCamera::centre(self);
        let (r_px, theta) = image_polar(u - cx, v - cy);
        Some((ImagePoint { u, v, r_px, theta, within_rim: true }, pose.robot_to_world(self.viewpoint())))
    }
}
