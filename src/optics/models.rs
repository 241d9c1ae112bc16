//! The calibration models that both directions share (docs/design.md §10.1,
//! docs/calibration.md): the unified (Mei) model, exact for the hyperbolic
//! mirror, and OCamCalib's polynomial model, as OpenCV, Kalibr and the
//! OCamCalib C code evaluate them, and the files' pixel convention (pixel
//! centres at integers). `calib` writes them; a calibrated camera reads them.

use nalgebra::Vector3;

use crate::geometry::OmniCamera;

/// Offset (px) between docs/design.md §3 continuous pixel coordinates and the
/// integer-centre coordinates of OpenCV, Kalibr and OCamCalib:
/// `u_spec = u_file + 0.5`.
pub const PIXEL_CENTRE_OFFSET_PX: f64 = 0.5;

/// docs/design.md §3 continuous pixel coordinates (px) → integer-centre (file) ones.
pub fn spec_to_file_px(u: f64, v: f64) -> (f64, f64) {
    (u - PIXEL_CENTRE_OFFSET_PX, v - PIXEL_CENTRE_OFFSET_PX)
}

/// Integer-centre (file) pixel coordinates (px) → docs/design.md §3 continuous ones.
pub fn file_to_spec_px(u: f64, v: f64) -> (f64, f64) {
    (u + PIXEL_CENTRE_OFFSET_PX, v + PIXEL_CENTRE_OFFSET_PX)
}

/// The unified (Mei) camera model in OpenCV `cv::omnidir` / Kalibr `omni`
/// form, pixel centres at integers.
///
/// Projection of a camera-frame point `X` (see `calib::mirror_to_camera`):
/// `Xs = X/|X|`; `x = xs/(zs + ξ)`, `y = ys/(zs + ξ)`; radial-tangential
/// distortion `(k1, k2, p1, p2)`; `u = fx·x + skew·y + cx`, `v = fy·y + cy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeiModel {
    /// Mirror parameter ξ (unitless); `2bc/(b² + c²)` for the hyperbolic mirror.
    pub xi: f64,
    /// Generalised focal length along `u` (px): `f·a²/((b² + c²)·pitch)` for the mirror.
    pub fx: f64,
    /// Generalised focal length along `v` (px); equals `fx` for the mirror (square pixels).
    pub fy: f64,
    /// Principal point column (px, integer-centre convention): `W/2 − 0.5` for the mirror.
    pub cx: f64,
    /// Principal point row (px, integer-centre convention): `H/2 − 0.5` for the mirror.
    pub cy: f64,
    /// Skew `K[0][1]` (px); 0 for the mirror.
    pub skew: f64,
    /// Radial distortion (unitless); 0 for the mirror: the model is exact.
    pub k1: f64,
    /// Radial distortion (unitless); 0 for the mirror.
    pub k2: f64,
    /// Tangential distortion (unitless); 0 for the mirror.
    pub p1: f64,
    /// Tangential distortion (unitless); 0 for the mirror.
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
/// Directions are in the OCamCalib frame of `calib::mirror_to_ocam`, so here `θ` is
/// the scene elevation α seen from `F_m`, and `F(ρ) = ρ·tan α < 0` below the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct OcamModel {
    /// `ss` coefficients of `F(ρ)`, ascending powers (px^(1−i)); `pol[1] = 0`.
    pub pol: Vec<f64>,
    /// Coefficients of `ρ(θ)` (px per rad^i), ascending powers.
    pub invpol: Vec<f64>,
    /// Centre row (px, 0-based, integer centres): `H/2 − 0.5` for the mirror.
    pub xc: f64,
    /// Centre column (px, 0-based, integer centres): `W/2 − 0.5` for the mirror.
    pub yc: f64,
    /// Affine parameter `c` (unitless); 1 for the mirror (square pixels, no misalignment).
    pub c: f64,
    /// Affine parameter `d` (unitless); 0 for the mirror.
    pub d: f64,
    /// Affine parameter `e` (unitless); 0 for the mirror.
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
