//! Interoperability: export the simulated camera as a calibration file that
//! OpenCV (`cv::omnidir`), Kalibr and OCamCalib (Scaramuzza) read.
//!
//! The hyperbolic mirror with the pinhole at its second focus is a central
//! camera (docs/design.md §2), so the **unified (Mei) model** represents it exactly; the
//! OCamCalib polynomial model is a least-squares fit to it.
//!
//! # Frames
//!
//! All exported models take points relative to the single viewpoint, the
//! mirror focus `F_m = (0, 0, c)` of the mirror frame (`X` forward, `Y` left,
//! `Z` up, mm; docs/design.md §1). With `q = p_mirror − F_m`:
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
//! reproduces docs/design.md §3's image `u = W/2 − r·sin ψ`, `v = H/2 − r·cos ψ`. (The
//! image of docs/design.md §3 is the left-right flip of what a physical camera under the mirror
//! records; that flip is what makes the frames above proper rotations. A real
//! camera's image would need a reflection, i.e. a negative `fx`.)
//!
//! # Pixel coordinates
//!
//! docs/design.md §3 coordinates are continuous with pixel `i` covering `[i, i+1)`, so
//! its centre is at `i + 0.5` and the principal point at `(W/2, H/2)`.
//! OpenCV, Kalibr and OCamCalib's C code put pixel centres at integers
//! (`u_file = u_spec − 0.5`), so **every file and every evaluator in this
//! module uses the integer-centre convention**: `cx = W/2 − 0.5`,
//! `cy = H/2 − 0.5` ([`spec_to_file_px`], [`file_to_spec_px`] convert).
//!
//! # The unified model of the hyperbolic mirror
//!
//! Write a scene direction seen from `F_m` by its elevation `α` (up positive)
//! and azimuth `ψ`. docs/design.md §2 eq. 1 with `b² − c² = −a²` gives the image radius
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
//! `ξ = 0.99565`, `γ = 124.19` px, horizon at `γ/ξ = 124.74` px (docs/design.md §3: 124.7).
//! `tests::mei_reproduces_eq1_*` check this against [`OmniCamera`](crate::geometry::OmniCamera).
//!
//! The Mei model has no mirror rim: it also projects directions the holder hides
//! (beyond [`OmniCamera::rim_radius_px`](crate::geometry::OmniCamera::rim_radius_px)).

mod fit;
mod formats;
mod frames;
mod imported;
mod ocam;
mod writer;

pub use fit::{CentralFit, fit_central};
pub use formats::{
    CalibFormat, kalibr_yaml, kalibr_yaml_of, ocamcalib_txt, opencv_yaml, opencv_yaml_of, source_description,
};
pub use frames::{camera_to_mirror, mirror_to_camera, mirror_to_ocam, ocam_to_mirror};
pub use ocam::{OCAM_INVPOL_MAX_DEGREE, OCAM_INVPOL_TARGET_PX, OCAM_MAX_ERROR_PX, OCAM_POL_DEGREE, OcamFit, fit_ocam};
// The models themselves are the optics' (a calibrated camera reads them too).
pub use crate::optics::{MeiModel, OcamModel, PIXEL_CENTRE_OFFSET_PX, file_to_spec_px, spec_to_file_px};
pub use writer::{CalibReport, dataset_format, has_central_model, write_calibration, write_validated_calibration};

use crate::scene::SceneError;

/// What can go wrong when exporting a camera model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// The scene fails its own validation.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The output file exists and overwriting was not allowed, or writing it
    /// (or its temporary sibling) failed.
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// An OCamCalib polynomial does not reproduce the exact model closely enough.
    #[error(
        "OCamCalib `{which}` fit: max reprojection error {max_px:.4} px exceeds {limit_px} px \
         (polynomial degree {degree})"
    )]
    FitInaccurate { which: &'static str, max_px: f64, limit_px: f64, degree: usize },
    /// A non-central camera that sees too few of the central fit's sample
    /// points.
    #[error(
        "calib's central fit: the {shape} mirror's camera sees fewer than 20 of the sample points 0.3-6 m away, \
         0-0.9 m high; check the scene's mirror and camera"
    )]
    NoCentralFit { shape: &'static str },
    /// A calibrated camera's model that the format asked for cannot hold.
    #[error(
        "calib --format {format}: the calibrated camera's {model} model has no exact {format} form; \
         --format {native} writes it"
    )]
    NotExact { model: String, format: CalibFormat, native: CalibFormat },
}

#[cfg(test)]
mod tests;
