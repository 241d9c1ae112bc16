//! Writing a calibration file for a scene's camera.

use std::path::{Path, PathBuf};

use super::{
    CalibError, CalibFormat, MeiModel, OcamFit, fit_ocam, kalibr_yaml, ocamcalib_txt, opencv_yaml, source_description,
};
use crate::scene::Scene;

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
    scene.check_focal(focal_mm)?;
    let cam = scene.camera_at(focal_mm)?;
    crate::io::check_overwrite(out, force)?;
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
    crate::io::write_atomic(out, text.as_bytes())?;
    Ok(CalibReport { format, path: out.to_path_buf(), focal_mm, mei, ocam })
}
