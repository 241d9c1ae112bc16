//! The OCamCalib (Scaramuzza) polynomial model, least-squares fitted to the exact camera.

use nalgebra::{DMatrix, DVector, Vector3};

use super::{CalibError, OcamModel, file_to_spec_px, ocam_to_mirror, spec_to_file_px};
use crate::geometry::OmniCamera;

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

/// Pixels in the docs/design.md §3 convention `(u, v)` on which the OCamCalib residuals are measured:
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
