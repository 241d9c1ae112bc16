//! Interoperability: export the simulated camera as a calibration file that
//! OpenCV (`cv::omnidir`), Kalibr and OCamCalib (Scaramuzza) read.
//!
//! The hyperbolic mirror with the pinhole at its second focus is a central
//! camera (SPEC §2), so the **unified (Mei) model** represents it exactly; the
//! OCamCalib polynomial model is a least-squares fit to it.
//!
//! # Frames
//!
//! All exported models take points relative to the single viewpoint, the
//! mirror focus `F_m = (0, 0, c)` of the mirror frame (`X` forward, `Y` left,
//! `Z` up, mm; SPEC §1). With `q = p_mirror − F_m`:
//!
//! - **Mei / OpenCV / Kalibr camera frame** (`x` right in the image, `y` down,
//!   `z` towards the image centre, which sees straight down):
//!   `x = −q_Y`, `y = −q_X`, `z = −q_Z`, i.e. `q_cam = R·q` with
//!   `R = [[0, −1, 0], [−1, 0, 0], [0, 0, −1]]` (a proper rotation, det +1:
//!   180° about the mirror-frame axis `(1, −1, 0)/√2`). See [`mirror_to_camera`].
//! - **OCamCalib frame** (its `x` along image rows, `y` along columns, `z`
//!   out of the image; a scene point below the mirror has `z < 0`):
//!   `x = −q_X`, `y = −q_Y`, `z = +q_Z` (180° about `Z`). See [`mirror_to_ocam`].
//!
//! With these frames every model has positive focal terms and no flip, and
//! reproduces SPEC §3's image `u = W/2 − r·sin ψ`, `v = H/2 − r·cos ψ`. (The
//! SPEC image is the left-right flip of what a physical camera under the mirror
//! records; that flip is what makes the frames above proper rotations. A real
//! camera's image would need a reflection, i.e. a negative `fx`.)
//!
//! # Pixel coordinates
//!
//! SPEC §3 coordinates are continuous with pixel `i` covering `[i, i+1)`, so
//! its centre is at `i + 0.5` and the principal point at `(W/2, H/2)`.
//! OpenCV, Kalibr and OCamCalib's C code put pixel centres at integers
//! (`u_file = u_spec − 0.5`), so **every file and every evaluator in this
//! module uses the integer-centre convention**: `cx = W/2 − 0.5`,
//! `cy = H/2 − 0.5` ([`spec_to_file_px`], [`file_to_spec_px`] convert).
//!
//! # The unified model of the hyperbolic mirror
//!
//! Write a scene direction seen from `F_m` by its elevation `α` (up positive)
//! and azimuth `ψ`. SPEC eq. 1 with `b² − c² = −a²` gives the image radius
//!
//! ```text
//! r = f / tan γ = f·a²·cos α / (2bc − (b² + c²)·sin α)
//!   = [f·a² / (b² + c²)] · cos α / (ξ − sin α),        ξ = 2bc / (b² + c²).
//! ```
//!
//! The unified model maps the unit vector `Xs` (here `z_s = −sin α`, radial
//! part `cos α`) to the normalised radius `cos α / (z_s + ξ)`: the same
//! function. Hence, exactly,
//!
//! - `ξ = 2bc / (b² + c²) = 2e / (1 + e²)` with the eccentricity `e = c/b`
//!   (the hyperboloid's transverse semi-axis is `b`, along `Z`);
//! - `γ = fx = fy = f·a² / ((b² + c²)·pitch)` px, skew 0, no distortion.
//!
//! These agree with Barreto–Araújo's parameters for a hyperbolic mirror with
//! focal distance `d = 2c` and latus rectum `4p = 2a²/b`:
//! `ξ = d/√(d² + 4p²)` and `γ = (ψ − ξ)·f/pitch`, `ψ = (d + 2p)/√(d² + 4p²)`.
//! Defaults (`a² = 233.3`, `b² = 1135.7` mm², 7.5 µm, f = 10 mm):
//! `ξ = 0.99565`, `γ = 124.19` px, horizon at `γ/ξ = 124.74` px (SPEC §3: 124.7).
//! `tests::mei_reproduces_eq1_*` check this against [`OmniCamera`].
//!
//! The Mei model has no mirror rim: it also projects directions the holder hides
//! (beyond [`OmniCamera::rim_radius_px`]).

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector, Vector3};

use crate::geometry::{Mirror, OmniCamera};
use crate::scene::{Scene, SceneError};

/// What can go wrong when exporting a camera model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// The requested focal length is outside the scene's zoom range.
    #[error("focal length {focal_mm} mm outside zoom range [{min_mm}, {max_mm}] mm")]
    FocalOutOfRange { focal_mm: f64, min_mm: f64, max_mm: f64 },
    /// The scene fails its own validation.
    #[error("invalid scene: {0}")]
    Scene(#[from] SceneError),
    /// The output file exists and overwriting was not allowed.
    #[error("output file {path} already exists (use --force to overwrite it)")]
    Exists { path: String },
    /// Creating, writing or renaming the output (or its temporary file) failed.
    #[error("cannot write {path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// An OCamCalib polynomial does not reproduce the exact model closely enough.
    #[error(
        "OCamCalib `{which}` fit: max reprojection error {max_px:.4} px exceeds {limit_px} px \
         (polynomial degree {degree})"
    )]
    FitInaccurate { which: &'static str, max_px: f64, limit_px: f64, degree: usize },
}

/// Offset (px) between SPEC §3 continuous pixel coordinates and the
/// integer-centre coordinates of OpenCV, Kalibr and OCamCalib:
/// `u_spec = u_file + 0.5`.
pub const PIXEL_CENTRE_OFFSET_PX: f64 = 0.5;

/// SPEC §3 continuous pixel coordinates (px) → integer-centre (file) ones.
pub fn spec_to_file_px(u: f64, v: f64) -> (f64, f64) {
    (u - PIXEL_CENTRE_OFFSET_PX, v - PIXEL_CENTRE_OFFSET_PX)
}

/// Integer-centre (file) pixel coordinates (px) → SPEC §3 continuous ones.
pub fn file_to_spec_px(u: f64, v: f64) -> (f64, f64) {
    (u + PIXEL_CENTRE_OFFSET_PX, v + PIXEL_CENTRE_OFFSET_PX)
}

/// A mirror-frame point (mm) in the Mei/OpenCV/Kalibr camera frame (mm,
/// origin at `F_m`): `(x, y, z) = (−Y, −X, −(Z − c))`.
pub fn mirror_to_camera(mirror: &Mirror, p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-p.y, -p.x, mirror.c() - p.z)
}

/// Inverse of [`mirror_to_camera`]: a camera-frame point (mm) in the mirror frame.
pub fn camera_to_mirror(mirror: &Mirror, q: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-q.y, -q.x, mirror.c() - q.z)
}

/// A mirror-frame point (mm) in the OCamCalib frame (mm, origin at `F_m`):
/// `(x, y, z) = (−X, −Y, Z − c)`.
pub fn mirror_to_ocam(mirror: &Mirror, p: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-p.x, -p.y, p.z - mirror.c())
}

/// Inverse of [`mirror_to_ocam`].
pub fn ocam_to_mirror(mirror: &Mirror, q: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(-q.x, -q.y, q.z + mirror.c())
}

/// The unified (Mei) camera model in OpenCV `cv::omnidir` / Kalibr `omni`
/// form, pixel centres at integers.
///
/// Projection of a camera-frame point `X` (see [`mirror_to_camera`]):
/// `Xs = X/|X|`; `x = xs/(zs + ξ)`, `y = ys/(zs + ξ)`; radial-tangential
/// distortion `(k1, k2, p1, p2)`; `u = fx·x + skew·y + cx`, `v = fy·y + cy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeiModel {
    /// Mirror parameter ξ (unitless); `2bc/(b² + c²)` for the hyperbolic mirror.
    pub xi: f64,
    /// Generalised focal length along `u` (px): `f·a²/((b² + c²)·pitch)`.
    pub fx: f64,
    /// Generalised focal length along `v` (px); equals `fx` (square pixels).
    pub fy: f64,
    /// Principal point column (px, integer-centre convention): `W/2 − 0.5`.
    pub cx: f64,
    /// Principal point row (px, integer-centre convention): `H/2 − 0.5`.
    pub cy: f64,
    /// Skew `K[0][1]` (px); 0.
    pub skew: f64,
    /// Radial distortion (unitless); 0: the model is exact.
    pub k1: f64,
    /// Radial distortion (unitless); 0.
    pub k2: f64,
    /// Tangential distortion (unitless); 0.
    pub p1: f64,
    /// Tangential distortion (unitless); 0.
    pub p2: f64,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
}

impl MeiModel {
    /// The exact unified model of `cam` (derivation in the module docs).
    pub fn from_camera(cam: &OmniCamera) -> Self {
        let m = &cam.mirror;
        let (b, c) = (m.b(), m.c());
        let b2c2 = m.b2 + c * c;
        let gamma = cam.focal * m.a2 / (b2c2 * cam.sensor.pitch);
        let (cu, cv) = cam.sensor.centre();
        let (cx, cy) = spec_to_file_px(cu, cv);
        Self {
            xi: 2.0 * b * c / b2c2,
            fx: gamma,
            fy: gamma,
            cx,
            cy,
            skew: 0.0,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            width: cam.sensor.width,
            height: cam.sensor.height,
        }
    }

    /// The 3×3 camera matrix `K` (px), row-major: `[fx, skew, cx; 0, fy, cy; 0, 0, 1]`.
    pub fn camera_matrix(&self) -> [[f64; 3]; 3] {
        [[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]
    }

    /// Distortion coefficients in OpenCV `omnidir` order `[k1, k2, p1, p2]`.
    pub fn distortion(&self) -> [f64; 4] {
        [self.k1, self.k2, self.p1, self.p2]
    }

    /// Projects a camera-frame point (any unit; only its direction counts) to
    /// integer-centre pixel coordinates `(u, v)` (px), as `cv::omnidir::projectPoints`
    /// does. `None` at the origin or where the model has no image: `zs ≤ −min(ξ, 1/ξ)`
    /// (Kalibr's validity test; for ξ ≤ 1 it is `zs + ξ ≤ 0`).
    pub fn project(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let n = p.norm();
        if !n.is_finite() || n <= 0.0 {
            return None;
        }
        let s = p / n;
        let fov = if self.xi <= 1.0 { self.xi } else { 1.0 / self.xi };
        if s.z <= -fov {
            return None;
        }
        let den = s.z + self.xi;
        let (x, y) = (s.x / den, s.y / den);
        let (xd, yd) = self.distort(x, y);
        Some((self.fx * xd + self.skew * yd + self.cx, self.fy * yd + self.cy))
    }

    /// Inverse of [`MeiModel::project`]: the unit camera-frame direction of
    /// integer-centre pixel `(u, v)` (px), as `cv::omnidir::undistortPoints` lifts
    /// it to the sphere (distortion removed by the same 20 fixed-point steps).
    /// `None` where the pixel has no preimage (possible only for ξ > 1).
    pub fn unproject(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let yp = (v - self.cy) / self.fy;
        let xp = (u - self.cx - self.skew * yp) / self.fx;
        let (mut x, mut y) = (xp, yp);
        if self.distortion().iter().any(|&k| k != 0.0) {
            for _ in 0..20 {
                let r2 = x * x + y * y;
                let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
                let nx = (xp - 2.0 * self.p1 * x * y - self.p2 * (r2 + 2.0 * x * x)) / radial;
                let ny = (yp - 2.0 * self.p2 * x * y - self.p1 * (r2 + 2.0 * y * y)) / radial;
                x = nx;
                y = ny;
            }
        }
        // Unit sphere point on the ray from (0, 0, −ξ) through (x, y, 1):
        // Xs = λ(x, y, 1) − (0, 0, ξ), λ = (ξ + √(1 + (1 − ξ²) r²)) / (1 + r²).
        let r2 = x * x + y * y;
        let disc = 1.0 + (1.0 - self.xi * self.xi) * r2;
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let lambda = (self.xi + disc.sqrt()) / (1.0 + r2);
        let s = Vector3::new(lambda * x, lambda * y, lambda - self.xi);
        let n = s.norm();
        (n.is_finite() && n > 0.0).then(|| s / n)
    }

    /// OpenCV's radial-tangential distortion of normalised coordinates.
    fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        (
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }
}

/// Scaramuzza's OCamCalib model as its C code (`ocam_functions.cpp`) reads it
/// from `calib_results.txt`.
///
/// Conventions (those of the C code): `point2D = [row, column]`, 0-based with
/// pixel centres at integers (the Matlab toolbox is 1-based; its export subtracts
/// 1); `xc` is the centre **row**, `yc` the centre **column**. `cam2world` lifts
/// a pixel to `(x, y, F(ρ))` normalised, `F(ρ) = Σ pol[i]·ρ^i`, ρ in px from the
/// centre; `world2cam` maps `θ = atan(z/√(x² + y²))` to `ρ = Σ invpol[i]·θ^i`.
/// Directions are in the OCamCalib frame of [`mirror_to_ocam`], so here `θ` is
/// the scene elevation α seen from `F_m`, and `F(ρ) = ρ·tan α < 0` below the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct OcamModel {
    /// `ss` coefficients of `F(ρ)`, ascending powers (px^(1−i)); `pol[1] = 0`.
    pub pol: Vec<f64>,
    /// Coefficients of `ρ(θ)` (px per rad^i), ascending powers.
    pub invpol: Vec<f64>,
    /// Centre row (px, 0-based, integer centres): `H/2 − 0.5`.
    pub xc: f64,
    /// Centre column (px, 0-based, integer centres): `W/2 − 0.5`.
    pub yc: f64,
    /// Affine parameter `c` (unitless); 1 (square pixels, no misalignment).
    pub c: f64,
    /// Affine parameter `d` (unitless); 0.
    pub d: f64,
    /// Affine parameter `e` (unitless); 0.
    pub e: f64,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
}

impl OcamModel {
    /// `cam2world` of the OCamCalib C code: the unit OCamCalib-frame direction
    /// of `point2d = [row, column]` (px, 0-based).
    pub fn cam2world(&self, point2d: [f64; 2]) -> [f64; 3] {
        let invdet = 1.0 / (self.c - self.d * self.e);
        let xp = invdet * ((point2d[0] - self.xc) - self.d * (point2d[1] - self.yc));
        let yp = invdet * (-self.e * (point2d[0] - self.xc) + self.c * (point2d[1] - self.yc));
        let r = (xp * xp + yp * yp).sqrt();
        let mut zp = self.pol[0];
        let mut r_i = 1.0;
        for &a in &self.pol[1..] {
            r_i *= r;
            zp += r_i * a;
        }
        let invnorm = 1.0 / (xp * xp + yp * yp + zp * zp).sqrt();
        [invnorm * xp, invnorm * yp, invnorm * zp]
    }

    /// `world2cam` of the OCamCalib C code: `[row, column]` (px, 0-based) of an
    /// OCamCalib-frame point.
    pub fn world2cam(&self, point3d: [f64; 3]) -> [f64; 2] {
        let norm = (point3d[0] * point3d[0] + point3d[1] * point3d[1]).sqrt();
        if norm == 0.0 {
            return [self.xc, self.yc];
        }
        let theta = (point3d[2] / norm).atan();
        let invnorm = 1.0 / norm;
        let mut rho = self.invpol[0];
        let mut t_i = 1.0;
        for &a in &self.invpol[1..] {
            t_i *= theta;
            rho += t_i * a;
        }
        let x = point3d[0] * invnorm * rho;
        let y = point3d[1] * invnorm * rho;
        [x * self.c + y * self.d + self.xc, x * self.e + y + self.yc]
    }
}

/// Degree of the OCamCalib direct polynomial `pol` (OCamCalib's default: 4,
/// i.e. 5 coefficients with `a1 = 0`).
pub const OCAM_POL_DEGREE: usize = 4;
/// Highest degree tried for `invpol`.
pub const OCAM_INVPOL_MAX_DEGREE: usize = 20;
/// The `invpol` degree is raised until its max reprojection error is below this
/// (px); OCamCalib's own `findinvpoly` stops at 0.01 px, ten times looser.
pub const OCAM_INVPOL_TARGET_PX: f64 = 0.001;
/// Accuracy promised for both OCamCalib polynomials (max reprojection error, px);
/// a fit above it is an error.
pub const OCAM_MAX_ERROR_PX: f64 = 0.1;

/// Radii sampled from the centre to the rim for fitting and for the residuals.
const OCAM_FIT_SAMPLES: usize = 1000;
/// Azimuths over which the residuals are measured.
const OCAM_RESIDUAL_AZIMUTHS: usize = 16;

/// An OCamCalib model fitted to the exact camera, with its accuracy.
///
/// Residuals are reprojection errors (px) against [`OmniCamera`] over radii from
/// the centre to the mirror rim and 16 azimuths: `cam2world_*` lifts each pixel
/// with `pol` and projects the ray with eq. 1; `world2cam_*` projects the exact
/// back-projected ray of each pixel with `invpol`.
#[derive(Debug, Clone, PartialEq)]
pub struct OcamFit {
    pub model: OcamModel,
    /// RMS reprojection error of `cam2world` (`pol`), px.
    pub cam2world_rms_px: f64,
    /// Max reprojection error of `cam2world` (`pol`), px.
    pub cam2world_max_px: f64,
    /// RMS reprojection error of `world2cam` (`invpol`), px.
    pub world2cam_rms_px: f64,
    /// Max reprojection error of `world2cam` (`invpol`), px.
    pub world2cam_max_px: f64,
}

/// Least squares `Σ coef_j·x^powers[j] ≈ y`, solved on `x/scale` for conditioning.
fn poly_fit(xs: &[f64], ys: &[f64], powers: &[usize], scale: f64) -> Vec<f64> {
    let a = DMatrix::from_fn(xs.len(), powers.len(), |i, j| (xs[i] / scale).powi(powers[j] as i32));
    let b = DVector::from_column_slice(ys);
    let sol = a.svd(true, true).solve(&b, 1e-14).expect("SVD was computed with U and V");
    let mut coef = vec![0.0; powers.iter().max().map_or(0, |m| m + 1)];
    for (j, &p) in powers.iter().enumerate() {
        coef[p] = sol[j] / scale.powi(p as i32);
    }
    coef
}

/// RMS and max of a list of errors.
fn rms_max(errs: &[f64]) -> (f64, f64) {
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
    (rms, errs.iter().cloned().fold(0.0, f64::max))
}

/// Fits Scaramuzza's model to `cam`: `pol` (degree [`OCAM_POL_DEGREE`],
/// `a1 = 0`) by least squares on `F(ρ) = ρ·tan α(ρ)`, `invpol` by least squares
/// on `ρ(θ = α)`, the degree raised until its max error is under
/// [`OCAM_INVPOL_TARGET_PX`]. Samples: 1000 radii from the centre to the rim with
/// the exact ray of [`OmniCamera::back_project`] (plus `ρ(−π/2) = 0`).
pub fn fit_ocam(cam: &OmniCamera) -> Result<OcamFit, CalibError> {
    let rim = cam.rim_radius_px();
    let (cu, cv) = cam.sensor.centre();
    let mut rho = Vec::with_capacity(OCAM_FIT_SAMPLES + 1);
    let mut alpha = Vec::with_capacity(OCAM_FIT_SAMPLES + 1);
    for k in 1..=OCAM_FIT_SAMPLES {
        // Shrink the last radius by 1e-9 so that rounding keeps it inside the rim.
        let r = rim * (k as f64 / OCAM_FIT_SAMPLES as f64) * (1.0 - 1e-9);
        let d = cam.back_project(cu, cv - r).expect("a radius inside the rim back-projects");
        rho.push(r);
        alpha.push(d.z.atan2(d.x.hypot(d.y)));
    }
    let f_rho: Vec<f64> = rho.iter().zip(&alpha).map(|(r, a)| r * a.tan()).collect();
    let pol = poly_fit(&rho, &f_rho, &[0, 2, 3, 4], rim);
    debug_assert_eq!(pol.len(), OCAM_POL_DEGREE + 1);

    let (xc, yc) = {
        let (u, v) = spec_to_file_px(cu, cv);
        (v, u)
    };
    let mut model = OcamModel {
        pol,
        invpol: vec![0.0],
        xc,
        yc,
        c: 1.0,
        d: 0.0,
        e: 0.0,
        width: cam.sensor.width,
        height: cam.sensor.height,
    };
    let pixels = residual_pixels(cam);
    let (c2w_rms, c2w_max) = rms_max(&cam2world_errors(cam, &model, &pixels));
    if c2w_max.is_nan() || c2w_max > OCAM_MAX_ERROR_PX {
        return Err(CalibError::FitInaccurate {
            which: "pol",
            max_px: c2w_max,
            limit_px: OCAM_MAX_ERROR_PX,
            degree: OCAM_POL_DEGREE,
        });
    }

    let mut theta = alpha.clone();
    let mut rho_t = rho.clone();
    theta.insert(0, -std::f64::consts::FRAC_PI_2);
    rho_t.insert(0, 0.0);
    let mut best: Option<(Vec<f64>, f64, f64)> = None;
    for degree in 2..=OCAM_INVPOL_MAX_DEGREE {
        let powers: Vec<usize> = (0..=degree).collect();
        model.invpol = poly_fit(&theta, &rho_t, &powers, std::f64::consts::FRAC_PI_2);
        let (rms, max) = rms_max(&world2cam_errors(cam, &model, &pixels));
        if best.as_ref().is_none_or(|b| max < b.2) {
            best = Some((model.invpol.clone(), rms, max));
        }
        if max < OCAM_INVPOL_TARGET_PX {
            break;
        }
    }
    let (invpol, w2c_rms, w2c_max) = best.expect("at least one degree was tried");
    if w2c_max.is_nan() || w2c_max > OCAM_MAX_ERROR_PX {
        return Err(CalibError::FitInaccurate {
            which: "invpol",
            max_px: w2c_max,
            limit_px: OCAM_MAX_ERROR_PX,
            degree: invpol.len() - 1,
        });
    }
    model.invpol = invpol;
    Ok(OcamFit {
        model,
        cam2world_rms_px: c2w_rms,
        cam2world_max_px: c2w_max,
        world2cam_rms_px: w2c_rms,
        world2cam_max_px: w2c_max,
    })
}

/// SPEC-convention pixels `(u, v)` on which the OCamCalib residuals are measured:
/// radii from the centre to the rim times [`OCAM_RESIDUAL_AZIMUTHS`] azimuths.
fn residual_pixels(cam: &OmniCamera) -> Vec<(f64, f64)> {
    let rim = cam.rim_radius_px();
    let (cu, cv) = cam.sensor.centre();
    let n_r = OCAM_FIT_SAMPLES / 4;
    let mut out = Vec::with_capacity(n_r * OCAM_RESIDUAL_AZIMUTHS);
    for j in 0..OCAM_RESIDUAL_AZIMUTHS {
        let psi = (j as f64 + 0.25) * std::f64::consts::TAU / OCAM_RESIDUAL_AZIMUTHS as f64;
        for k in 1..=n_r {
            let r = rim * (k as f64 / n_r as f64) * (1.0 - 1e-9);
            out.push((cu - r * psi.sin(), cv - r * psi.cos()));
        }
    }
    out
}

/// Pixel errors of `cam2world`: lift each pixel with the model, project the ray
/// from `F_m` with eq. 1.
fn cam2world_errors(cam: &OmniCamera, model: &OcamModel, pixels: &[(f64, f64)]) -> Vec<f64> {
    pixels
        .iter()
        .map(|&(u, v)| {
            let (uf, vf) = spec_to_file_px(u, v);
            let d = model.cam2world([vf, uf]);
            let p = ocam_to_mirror(&cam.mirror, Vector3::new(d[0], d[1], d[2]) * 1000.0);
            cam.project_mirror(p).map_or(f64::INFINITY, |ip| (ip.u - u).hypot(ip.v - v))
        })
        .collect()
}

/// Pixel errors of `world2cam`: project each pixel's exact ray with the model.
fn world2cam_errors(cam: &OmniCamera, model: &OcamModel, pixels: &[(f64, f64)]) -> Vec<f64> {
    pixels
        .iter()
        .map(|&(u, v)| {
            let d = cam.back_project(u, v).expect("residual pixels lie inside the rim");
            // A direction from F_m: its OCamCalib coordinates are (−dX, −dY, dZ).
            let [row, col] = model.world2cam([-d.x, -d.y, d.z]);
            let (us, vs) = file_to_spec_px(col, row);
            (us - u).hypot(vs - v)
        })
        .collect()
}

/// Which calibration file to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibFormat {
    /// OpenCV `cv::FileStorage` YAML for `cv::omnidir` (unified model).
    #[value(name = "opencv")]
    OpenCv,
    /// Kalibr camchain YAML, `omni` camera with `radtan` distortion.
    #[value(name = "kalibr")]
    Kalibr,
    /// OCamCalib (Scaramuzza) `calib_results.txt`.
    #[value(name = "ocamcalib")]
    OcamCalib,
}

impl CalibFormat {
    /// A conventional file name for this format.
    pub fn default_file_name(self) -> &'static str {
        match self {
            CalibFormat::OpenCv => "omnidir.yml",
            CalibFormat::Kalibr => "camchain.yaml",
            CalibFormat::OcamCalib => "calib_results.txt",
        }
    }
}

impl fmt::Display for CalibFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CalibFormat::OpenCv => "opencv",
            CalibFormat::Kalibr => "kalibr",
            CalibFormat::OcamCalib => "ocamcalib",
        })
    }
}

/// What [`write_calibration`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibReport {
    pub format: CalibFormat,
    /// The file written.
    pub path: PathBuf,
    /// Focal length of the exported camera (mm).
    pub focal_mm: f64,
    /// The exact unified model (written for `opencv` and `kalibr`).
    pub mei: MeiModel,
    /// The OCamCalib fit and its residuals (for `ocamcalib` only).
    pub ocam: Option<OcamFit>,
}

impl fmt::Display for CalibReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.mei;
        write!(
            f,
            "wrote {} calibration to {} (f = {} mm): xi = {:.6}, fx = fy = {:.4} px, \
             cx = {} px, cy = {} px, {}x{} px",
            self.format,
            self.path.display(),
            self.focal_mm,
            m.xi,
            m.fx,
            m.cx,
            m.cy,
            m.width,
            m.height
        )?;
        if let Some(o) = &self.ocam {
            write!(
                f,
                "; OCamCalib residuals: cam2world RMS {:.2e} / max {:.2e} px, \
                 world2cam RMS {:.2e} / max {:.2e} px (invpol degree {})",
                o.cam2world_rms_px,
                o.cam2world_max_px,
                o.world2cam_rms_px,
                o.world2cam_max_px,
                o.model.invpol.len() - 1
            )?;
        }
        Ok(())
    }
}

/// A real number for the files: shortest round-trip decimal, always with a
/// decimal point and never an exponent (OpenCV's parser takes a number as real
/// only if it has `.` or `e`; PyYAML, which Kalibr uses, reads `1e5` as a string).
fn real(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x }; // no "-0"
    let s = format!("{x}");
    if s.contains('.') { s } else { s + ".0" }
}

fn join(xs: &[f64]) -> String {
    xs.iter().map(|&x| real(x)).collect::<Vec<_>>().join(", ")
}

/// One line describing the source camera, for the files' comments (ASCII).
pub fn source_description(cam: &OmniCamera) -> String {
    format!(
        "omni-keeper scene: hyperbolic mirror a^2 = {} mm^2, b^2 = {} mm^2, rim {} mm; \
         sensor {}x{} px, pitch {} mm; focal length f = {} mm",
        cam.mirror.a2,
        cam.mirror.b2,
        cam.mirror.rim_radius,
        cam.sensor.width,
        cam.sensor.height,
        cam.sensor.pitch,
        cam.focal
    )
}

const FRAME_COMMENT: &str = "# Camera frame: origin at the mirror focus F_m = (0, 0, c) of the mirror frame\n\
# (X robot forward, Y left, Z up); x = -Y, y = -X, z = -(Z - c): x image right,\n\
# y image down, z towards the image centre (straight down).\n";

/// OpenCV `cv::FileStorage` YAML of a unified model (`cv::omnidir`).
///
/// Keys as the `cv::omnidir` calibration sample (`omni_calibration.cpp`) writes
/// them: `camera_matrix` (3×3, `dt: d`), `distortion_coefficients` (1×4,
/// `[k1, k2, p1, p2]`), `xi` as a **real scalar** (the sample writes
/// `fs << "xi" << double`; read it with `double xi = fs["xi"];`, and make the
/// 1×1 `Mat` that `omnidir` functions take with `Mat(1, 1, CV_64F, Scalar(xi))`),
/// plus `image_width`, `image_height`. Pixel centres at integers.
pub fn opencv_yaml(m: &MeiModel, source: &str) -> String {
    let k = m.camera_matrix();
    let kflat: Vec<f64> = k.iter().flatten().copied().collect();
    format!(
        "%YAML:1.0\n---\n\
# cv::omnidir unified (Mei) camera model, exact for a central hyperbolic mirror.\n\
# Source: {source}\n\
# Units: camera_matrix [fx, s, cx; 0, fy, cy; 0, 0, 1] in px; xi unitless;\n\
# distortion_coefficients [k1, k2, p1, p2] unitless (zero: the model is exact);\n\
# image_width, image_height in px. Pixel centres at integer coordinates (OpenCV):\n\
# cx = width/2 - 0.5, cy = height/2 - 0.5.\n\
{FRAME_COMMENT}\
image_width: {w}\n\
image_height: {h}\n\
camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {kd} ]\n\
distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ {dd} ]\n\
xi: {xi}\n",
        w = m.width,
        h = m.height,
        kd = join(&kflat),
        dd = join(&m.distortion()),
        xi = real(m.xi),
    )
}

/// Kalibr camchain YAML (`cam0`, `camera_model: omni`, `intrinsics: [xi, fu,
/// fv, pu, pv]`, `distortion_model: radtan`, `distortion_coeffs: [k1, k2, r1,
/// r2]`, `resolution: [W, H]`). Kalibr (aslam_cv) uses OpenCV's integer pixel
/// centres. `rostopic` is a placeholder that Kalibr's bag tools need.
pub fn kalibr_yaml(m: &MeiModel, source: &str) -> String {
    // Built line by line: a `\` continuation in a string literal would eat the
    // indentation that makes these keys children of `cam0`.
    let lines = [
        "# Kalibr camchain: unified (Mei) camera model, exact for a central hyperbolic mirror.".to_string(),
        format!("# Source: {source}"),
        "# Units: intrinsics [xi (unitless), fu (px), fv (px), pu (px), pv (px)];".into(),
        "# distortion_coeffs [k1, k2, r1, r2] unitless (zero: the model is exact);".into(),
        "# resolution [width, height] in px. Pixel centres at integer coordinates:".into(),
        "# pu = width/2 - 0.5, pv = height/2 - 0.5.".into(),
        FRAME_COMMENT.trim_end().into(),
        "cam0:".into(),
        "  camera_model: omni".into(),
        format!("  intrinsics: [{}]", join(&[m.xi, m.fx, m.fy, m.cx, m.cy])),
        "  distortion_model: radtan".into(),
        format!("  distortion_coeffs: [{}]", join(&[m.k1, m.k2, m.p1, m.p2])),
        format!("  resolution: [{}, {}]", m.width, m.height),
        "  # Placeholder: the image topic of your bag.".into(),
        "  rostopic: /cam0/image_raw".into(),
    ];
    lines.join("\n") + "\n"
}

/// OCamCalib `calib_results.txt`, laid out line for line as the toolbox's export
/// (five `#` headers, each followed by a blank line, its data line and a blank
/// line), which the C reader `get_ocam_model` parses with `fgets`/`fscanf`:
/// `pol` (count, then `F(ρ)` coefficients ascending), `invpol` (count, then
/// ascending), centre `xc yc` (row, column, 0-based, integer centres), affine
/// `c d e`, size `height width`. Coefficients are written at full precision.
/// Units and the fit's residuals follow as `#` lines after the data, where
/// readers stop.
pub fn ocamcalib_txt(fit: &OcamFit, source: &str) -> String {
    let m = &fit.model;
    let list = |v: &[f64]| {
        let mut s = v.len().to_string();
        for &x in v {
            s.push(' ');
            s.push_str(&real(x));
        }
        s
    };
    format!(
        "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n\n\
{pol}\n\n\
#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n\n\
{invpol}\n\n\
#center: \"row\" and \"column\", starting from 0 (C convention)\n\n\
{xc} {yc}\n\n\
#affine parameters \"c\", \"d\", \"e\"\n\n\
{c} {d} {e}\n\n\
#image size: \"height\" and \"width\"\n\n\
{h} {w}\n\n\
# Source: {source}\n\
# Units: rho in px from the centre; F(rho) = sum pol[i] rho^i in px; theta in rad;\n\
# rho(theta) = sum invpol[i] theta^i in px; centre in px (0-based, pixel centres at\n\
# integers: xc = height/2 - 0.5, yc = width/2 - 0.5); c, d, e unitless; size in px.\n\
# Frame: x = -X, y = -Y, z = Z - c (mirror frame, origin at the mirror focus F_m).\n\
# Fit to the exact model (centre to mirror rim): cam2world RMS {c2wr:.3e} px, max {c2wm:.3e} px;\n\
# world2cam RMS {w2cr:.3e} px, max {w2cm:.3e} px.\n",
        pol = list(&m.pol),
        invpol = list(&m.invpol),
        xc = real(m.xc),
        yc = real(m.yc),
        c = real(m.c),
        d = real(m.d),
        e = real(m.e),
        h = m.height,
        w = m.width,
        c2wr = fit.cam2world_rms_px,
        c2wm = fit.cam2world_max_px,
        w2cr = fit.world2cam_rms_px,
        w2cm = fit.world2cam_max_px,
    )
}

/// Exports `scene`'s camera at focal length `focal_mm` (mm) to `out` in `format`.
///
/// Checks the scene and the focal length against the zoom range
/// ([`Scene::check_focal`]); refuses to replace an existing `out` unless
/// `force`; writes a temporary file in the same directory and renames it over
/// `out`, so a reader never sees a partial file.
pub fn write_calibration(
    scene: &Scene,
    focal_mm: f64,
    format: CalibFormat,
    out: &Path,
    force: bool,
) -> Result<CalibReport, CalibError> {
    scene.validate()?;
    scene.check_focal(focal_mm).map_err(|_| CalibError::FocalOutOfRange {
        focal_mm,
        min_mm: scene.camera.zoom_min_mm,
        max_mm: scene.camera.zoom_max_mm,
    })?;
    let cam = scene.camera_at(focal_mm)?;
    if !force && out.symlink_metadata().is_ok() {
        return Err(CalibError::Exists { path: out.display().to_string() });
    }
    let mei = MeiModel::from_camera(&cam);
    let source = source_description(&cam);
    let (text, ocam) = match format {
        CalibFormat::OpenCv => (opencv_yaml(&mei, &source), None),
        CalibFormat::Kalibr => (kalibr_yaml(&mei, &source), None),
        CalibFormat::OcamCalib => {
            let fit = fit_ocam(&cam)?;
            (ocamcalib_txt(&fit, &source), Some(fit))
        }
    };
    write_atomically(out, text.as_bytes())?;
    Ok(CalibReport { format, path: out.to_path_buf(), focal_mm, mei, ocam })
}

/// Writes `bytes` to a fresh temporary file beside `out`, syncs it and renames
/// it to `out`. The temporary file is removed if any step fails.
fn write_atomically(out: &Path, bytes: &[u8]) -> Result<(), CalibError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| CalibError::Io { path, source }
    };
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = out
        .file_name()
        .ok_or_else(|| io(out)(std::io::Error::new(std::io::ErrorKind::InvalidInput, "the output path names no file")))?
        .to_string_lossy();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
        drop(f);
        std::fs::rename(&tmp, out).map_err(io(out))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Pose, Sensor};

    fn camera(a2: f64, b2: f64, focal: f64) -> OmniCamera {
        OmniCamera {
            mirror: Mirror { a2, b2, height: 250.0, rim_radius: 9.0 },
            sensor: Sensor { width: 640, height: 480, pitch: 0.0075 },
            focal,
        }
    }

    /// Max pixel distance between the Mei model and eq. 1 over the mirror:
    /// (1) a polar grid of image radii from 0.5 px to the rim, 72 azimuths, each
    /// back-projected and re-projected at three ranges; (2) world points on the
    /// floor and at ball-centre height (100 mm) from 150 mm to 8 m, and points
    /// above the horizon up to the rim elevation, seen by a posed robot.
    fn mei_max_error(cam: &OmniCamera) -> (f64, usize) {
        let mei = MeiModel::from_camera(cam);
        let mut worst: f64 = 0.0;
        let mut n = 0;
        let mut check = |p_mirror: Vector3<f64>, want: (f64, f64)| {
            let got = mei.project(mirror_to_camera(&cam.mirror, p_mirror)).expect("every mirror point has a Mei image");
            let (gu, gv) = file_to_spec_px(got.0, got.1);
            worst = worst.max((gu - want.0).hypot(gv - want.1));
            n += 1;
        };
        let rim = cam.rim_radius_px();
        let (cu, cv) = cam.sensor.centre();
        let f_m = Vector3::new(0.0, 0.0, cam.mirror.c());
        for i in 0..=200 {
            let r = 0.5 + (rim - 0.5) * (i as f64 / 200.0) * (1.0 - 1e-9);
            for j in 0..72 {
                let psi = (j as f64) * 5f64.to_radians();
                let (u, v) = (cu - r * psi.sin(), cv - r * psi.cos());
                let d = cam.back_project(u, v).expect("inside the rim");
                for t in [50.0, 1000.0, 20000.0] {
                    check(f_m + d * t, (u, v));
                }
            }
        }
        let pose = Pose::new(300.0, 1200.0, 0.9);
        let focus = cam.focus_world(&pose);
        let max_el = cam.mirror.max_elevation();
        for j in 0..72 {
            let psi = (j as f64) * 5f64.to_radians() + 0.01;
            for k in 0..=100 {
                let dist = 150.0 * (8000.0f64 / 150.0).powf(k as f64 / 100.0);
                let q = Vector3::new(dist * psi.cos(), dist * psi.sin(), 0.0);
                let mut pts = vec![q, Vector3::new(q.x, q.y, 100.0)];
                // Above the horizon of F_m, up to the rim elevation.
                let el = max_el * (k as f64 / 100.0) * (1.0 - 1e-9);
                pts.push(Vector3::new(q.x, q.y, focus.z + dist * el.tan()));
                for p in pts {
                    let w = pose.robot_to_world(p);
                    let want = cam.project_world(&pose, w).expect("eq. 1 image");
                    let pm = pose.world_to_robot(w);
                    check(Vector3::new(pm.x, pm.y, pm.z - cam.mirror.height), (want.u, want.v));
                }
            }
        }
        (worst, n)
    }

    #[test]
    fn mei_reproduces_eq1_over_the_whole_mirror() {
        for f in [6.0, 10.0, 20.0] {
            let cam = camera(233.3, 1135.7, f);
            let (err, n) = mei_max_error(&cam);
            println!("f = {f} mm: Mei vs eq. 1 max error {err:.2e} px over {n} points");
            // The model is exact; 0.01 px is the export's promise, the rest is
            // f64 rounding (observed ~1e-11 px).
            assert!(err < 0.01, "f = {f} mm: {err} px");
        }
    }

    #[test]
    fn mei_reproduces_eq1_for_another_mirror() {
        for f in [6.0, 10.0, 20.0] {
            let cam = camera(400.0, 900.0, f);
            let (err, n) = mei_max_error(&cam);
            println!("a2 = 400, b2 = 900, f = {f} mm: max error {err:.2e} px over {n} points");
            assert!(err < 0.01, "f = {f} mm: {err} px");
        }
    }

    #[test]
    fn mei_parameters_match_closed_forms_and_spec_numbers() {
        let cam = camera(233.3, 1135.7, 10.0);
        let m = MeiModel::from_camera(&cam);
        let e = cam.mirror.c() / cam.mirror.b();
        assert!((m.xi - 2.0 * e / (1.0 + e * e)).abs() < 1e-15);
        assert!((m.xi - 0.995652).abs() < 1e-6, "xi {}", m.xi);
        assert!((m.fx - 124.1935).abs() < 1e-3, "fx {}", m.fx);
        assert_eq!((m.cx, m.cy), (319.5, 239.5));
        // Horizon (zs = 0) at fx/xi: SPEC §3 says about 125 px, table 124.7.
        assert!((m.fx / m.xi - cam.horizon_radius_px()).abs() < 1e-9);
        // Straight ahead (mirror +X) is image-up; left (+Y) is image-left.
        let c = cam.mirror.c();
        let (u, v) = m.project(mirror_to_camera(&cam.mirror, Vector3::new(1000.0, 0.0, c - 500.0))).unwrap();
        assert!((u - 319.5).abs() < 1e-9 && v < 239.5, "({u}, {v})");
        let (u, v) = m.project(mirror_to_camera(&cam.mirror, Vector3::new(0.0, 1000.0, c - 500.0))).unwrap();
        assert!(u < 319.5 && (v - 239.5).abs() < 1e-9, "({u}, {v})");
    }

    #[test]
    fn mei_unproject_inverts_project() {
        let cam = camera(233.3, 1135.7, 10.0);
        let mut models = vec![MeiModel::from_camera(&cam)];
        // Also with distortion, to exercise OpenCV's fixed-point undistortion.
        models.push(MeiModel { k1: -0.02, k2: 0.003, p1: 1e-4, p2: -2e-4, skew: 0.3, ..models[0] });
        for (m, tol) in models.into_iter().zip([1e-9, 1e-3]) {
            for &(u, v) in &[(10.0, 20.0), (319.5, 100.0), (500.0, 400.0), (330.0, 250.0)] {
                let d = m.unproject(u, v).unwrap();
                assert!((d.norm() - 1.0).abs() < 1e-12);
                let (u2, v2) = m.project(d).unwrap();
                // Distortion-free: exact up to rounding. With distortion, OpenCV's
                // 20 fixed-point steps leave ~3e-5 px at the image corner.
                assert!((u2 - u).hypot(v2 - v) < tol, "({u}, {v}) -> ({u2}, {v2})");
            }
        }
        // The mirror's back-projection agrees with Mei's unprojection.
        let m = MeiModel::from_camera(&cam);
        let (u, v) = (250.25, 180.75);
        let d_spec = cam.back_project(u, v).unwrap();
        let (uf, vf) = spec_to_file_px(u, v);
        let d_cam = m.unproject(uf, vf).unwrap();
        let d = camera_to_mirror(&cam.mirror, d_cam) - Vector3::new(0.0, 0.0, cam.mirror.c());
        assert!((d - d_spec).norm() < 1e-12, "{d} vs {d_spec}");
    }

    #[test]
    fn ocam_fit_is_within_a_tenth_of_a_pixel() {
        for (a2, b2) in [(233.3, 1135.7), (400.0, 900.0)] {
            for f in [6.0, 10.0, 20.0] {
                let cam = camera(a2, b2, f);
                let fit = fit_ocam(&cam).unwrap();
                println!(
                    "a2 {a2} b2 {b2} f {f} mm: rim {:.1} px; cam2world RMS {:.2e} max {:.2e} px; \
                     world2cam RMS {:.2e} max {:.2e} px (invpol degree {})",
                    cam.rim_radius_px(),
                    fit.cam2world_rms_px,
                    fit.cam2world_max_px,
                    fit.world2cam_rms_px,
                    fit.world2cam_max_px,
                    fit.model.invpol.len() - 1
                );
                // OCAM_MAX_ERROR_PX is the export's promise.
                assert!(fit.cam2world_max_px < OCAM_MAX_ERROR_PX);
                assert!(fit.world2cam_max_px < OCAM_MAX_ERROR_PX);
                assert!(fit.cam2world_rms_px <= fit.cam2world_max_px);
                assert_eq!(fit.model.pol.len(), 5);
                assert_eq!(fit.model.pol[1], 0.0);
                // Below the horizon F < 0 (a ray through the centre looks down).
                assert!(fit.model.pol[0] < 0.0);
                assert_eq!((fit.model.xc, fit.model.yc), (239.5, 319.5));

                // Independent check on a 2-D pixel grid (not the fit's samples):
                // cam2world then eq. 1, and back_project then world2cam.
                let (mut w1, mut w2): (f64, f64) = (0.0, 0.0);
                let rim = cam.rim_radius_px();
                for row in (0..480).step_by(7) {
                    for col in (0..640).step_by(7) {
                        let (u, v) = file_to_spec_px(col as f64, row as f64);
                        let Some(d) = cam.back_project(u, v) else {
                            continue;
                        };
                        let [r2, c2] = fit.model.world2cam([-d.x, -d.y, d.z]);
                        w2 = w2.max((r2 - row as f64).hypot(c2 - col as f64));
                        let o = fit.model.cam2world([row as f64, col as f64]);
                        let p = ocam_to_mirror(&cam.mirror, Vector3::from(o) * 500.0);
                        let ip = cam.project_mirror(p).unwrap();
                        w1 = w1.max((ip.u - u).hypot(ip.v - v));
                        assert!(((u - 320.0).hypot(v - 240.0)) <= rim);
                    }
                }
                assert!(w1 < OCAM_MAX_ERROR_PX && w2 < OCAM_MAX_ERROR_PX, "{w1} {w2}");
            }
        }
    }

    #[test]
    fn ocam_evaluators_follow_the_c_code_on_a_published_file() {
        // The example values of OCamCalib's documentation (1024x768 fisheye);
        // expected numbers computed by hand from the C formulas.
        let m = OcamModel {
            pol: vec![-107.5233, 0.0, 2.671208e-03, -3.801683e-06, 1.290190e-08],
            invpol: vec![162.766580, 99.389923, 2.418123],
            xc: 384.990498,
            yc: 505.958777,
            c: 1.000235,
            d: -0.000102,
            e: 0.000022,
            width: 1024,
            height: 768,
        };
        let p = m.cam2world([m.xc, m.yc]);
        assert!((p[2] + 1.0).abs() < 1e-12 && p[0].abs() < 1e-12);
        // world2cam of a horizon direction lands at rho = invpol[0] from the centre.
        let q = m.world2cam([1.0, 0.0, 0.0]);
        assert!((q[0] - (m.xc + 162.766580 * m.c)).abs() < 1e-9);
        assert!((q[1] - (m.yc + 162.766580 * m.e)).abs() < 1e-9);
    }

    #[test]
    fn ocamcalib_file_has_the_c_reader_layout_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("calib_results.txt");
        let rep = write_calibration(&Scene::default(), 10.0, CalibFormat::OcamCalib, &out, false).unwrap();
        let fit = rep.ocam.expect("ocamcalib reports its fit");
        let text = std::fs::read_to_string(&out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        // get_ocam_model: fgets a header, fscanf the data; line-based readers
        // take the data from lines 3, 7, 11, 15, 19 (1-based).
        for (i, l) in lines.iter().enumerate().take(20) {
            match i % 4 {
                0 => assert!(l.starts_with('#'), "line {}: {l}", i + 1),
                1 | 3 => assert!(l.is_empty(), "line {}: {l}", i + 1),
                _ => assert!(!l.is_empty() && !l.starts_with('#')),
            }
        }
        let row = |i: usize| -> Vec<f64> { lines[i].split_whitespace().map(|x| x.parse().unwrap()).collect() };
        let pol = row(2);
        assert_eq!(pol[0] as usize, pol.len() - 1);
        assert_eq!(&pol[1..], &fit.model.pol[..]);
        let invpol = row(6);
        assert_eq!(invpol[0] as usize, invpol.len() - 1);
        assert_eq!(&invpol[1..], &fit.model.invpol[..]);
        assert_eq!(row(10), vec![239.5, 319.5]);
        assert_eq!(row(14), vec![1.0, 0.0, 0.0]);
        assert_eq!(row(18), vec![480.0, 640.0]);
        assert!(lines[20..].iter().all(|l| l.starts_with('#')));
        assert!(text.contains("in px") && text.contains("rad"));
        println!("{text}");
    }

    #[test]
    fn bad_focal_length_is_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x.yml");
        for f in [4.0, 55.0, f64::NAN] {
            let err = write_calibration(&Scene::default(), f, CalibFormat::OpenCv, &out, true).unwrap_err();
            assert!(matches!(err, CalibError::FocalOutOfRange { .. }), "{err}");
            if f == 55.0 {
                assert_eq!(err.to_string(), "focal length 55 mm outside zoom range [5, 40] mm");
            }
        }
        assert!(!out.exists());
    }

    #[test]
    fn existing_output_is_kept_without_force() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("calib_results.txt");
        std::fs::write(&out, "precious").unwrap();
        for format in [CalibFormat::OpenCv, CalibFormat::Kalibr, CalibFormat::OcamCalib] {
            let err = write_calibration(&Scene::default(), 10.0, format, &out, false).unwrap_err();
            assert!(matches!(err, CalibError::Exists { .. }), "{err}");
            assert!(err.to_string().contains("calib_results.txt"));
            assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
        }
        write_calibration(&Scene::default(), 10.0, CalibFormat::Kalibr, &out, true).unwrap();
        assert!(std::fs::read_to_string(&out).unwrap().contains("cam0:"));
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn format_names_are_the_cli_values() {
        use clap::ValueEnum;
        let names: Vec<String> = CalibFormat::value_variants()
            .iter()
            .map(|v| v.to_possible_value().unwrap().get_name().to_string())
            .collect();
        assert_eq!(names, ["opencv", "kalibr", "ocamcalib"]);
        for v in CalibFormat::value_variants() {
            assert_eq!(v.to_string(), v.to_possible_value().unwrap().get_name());
        }
    }
}
