//! Writing a calibration file for a scene's camera.

use std::path::{Path, PathBuf};

use super::formats::{FRAME_COMMENT, HYPERBOLIC};
use super::{
    CalibError, CalibFormat, MeiModel, OcamFit, fit_ocam, kalibr_yaml_of, ocamcalib_txt, opencv_yaml_of,
    source_description,
};
use super::{CentralFit, fit_central, spec_to_file_px};
use crate::optics::{Lens, MirrorCamera};
use crate::scene::{LensKind, MirrorShape, Scene};

/// What [`write_calibration`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibReport {
    pub format: CalibFormat,
    /// The file written.
    pub path: PathBuf,
    /// Focal length of the exported camera (mm).
    pub focal_mm: f64,
    /// The exact unified model (written for `opencv` and `kalibr`; none
    /// for a calibrated camera).
    pub mei: Option<MeiModel>,
    /// The OCamCalib fit and its residuals (for `ocamcalib` only).
    pub ocam: Option<OcamFit>,
    /// For a camera with no exact unified model: the best central fit
    /// written, with its residuals.
    pub central_fit: Option<CentralFit>,
    /// For a calibrated camera (docs/design.md §10.1): what was written of its file.
    pub imported: Option<String>,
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
    write_validated_calibration(scene, focal_mm, format, out, force)
}

/// [`write_calibration`] of a scene that has passed [`Scene::validate`]
/// already (`dataset` writes one file a frame; checking a calibrated
/// camera's file again each frame would cost tens of milliseconds).
pub fn write_validated_calibration(
    scene: &Scene,
    focal_mm: f64,
    format: CalibFormat,
    out: &Path,
    force: bool,
) -> Result<CalibReport, CalibError> {
    scene.check_focal(focal_mm)?;
    if scene.is_calibrated() {
        let (bytes, what) = super::imported::imported_file(scene, focal_mm, format)?;
        crate::io::check_overwrite(out, force)?;
        crate::io::write_atomic(out, &bytes)?;
        return Ok(CalibReport {
            format,
            path: out.to_path_buf(),
            focal_mm,
            mei: None,
            ocam: None,
            central_fit: None,
            imported: Some(what),
        });
    }
    let model = central_model(scene, focal_mm)?;
    if format == CalibFormat::OcamCalib {
        scene.require_eq1("OCamCalib's polynomial fit (calib --format ocamcalib)")?;
    }
    crate::io::check_overwrite(out, force)?;
    let Central { mei, source, what, frame, fit: central_fit } = model;
    let (text, ocam) = match format {
        CalibFormat::OpenCv => (opencv_yaml_of(&mei, &source, &what, &frame), None),
        CalibFormat::Kalibr => (kalibr_yaml_of(&mei, &source, &what, &frame), None),
        CalibFormat::OcamCalib => {
            let fit = fit_ocam(&scene.camera_at(focal_mm)?)?;
            (ocamcalib_txt(&fit, &source), Some(fit))
        }
    };
    crate::io::write_atomic(out, text.as_bytes())?;
    Ok(CalibReport { format, path: out.to_path_buf(), focal_mm, mei: Some(mei), ocam, central_fit, imported: None })
}

/// The para-catadioptric camera as the files' headers name it, and its frame.
const PARA: &str = "exact for the para-catadioptric camera (a paraboloid under a telecentric lens)";
const PARA_FRAME: &str = "# Camera frame: origin at the paraboloid's focus on the mirror axis (robot frame X forward,\n\
# Y left, Z up); x = -Y, y = -X, z = -(Z - z_focus): x image right, y image down,\n\
# z towards the image centre (straight down).\n";

/// Whether `scene`'s camera is central with a unified (Mei) model that
/// [`write_calibration`] writes exactly: eq. 1's, or a coaxial paraboloid
/// seen by a telecentric lens.
pub fn has_central_model(scene: &Scene) -> bool {
    scene.is_eq1() || is_para_catadioptric(scene) || scene.is_calibrated()
}

/// The format in which `dataset` writes a frame's calibration: OpenCV's
/// for the mirror cameras with an exact unified model, a calibrated
/// camera's own file's; `None` where there is no exact central model.
pub fn dataset_format(scene: &Scene) -> Option<CalibFormat> {
    if let Some(m) = &scene.camera.model {
        return Some(m.format.into());
    }
    has_central_model(scene).then_some(CalibFormat::OpenCv)
}

fn is_para_catadioptric(scene: &Scene) -> bool {
    let m = &scene.mirror;
    m.shape == MirrorShape::Parabolic
        && scene.camera.lens == LensKind::Telecentric
        && m.offset_mm == [0.0; 2]
        && m.tilt_deg == [0.0; 2]
}

/// The exact unified model of `scene`'s camera at focal length `focal`
/// (mm) and the file header's description of it. The paraboloid
/// `z − z_f = (ρ² − h²)/(2h)` under a telecentric lens of magnification
/// `m = f k` sees a direction of elevation `α` from its focus at image
/// radius `m h (1 + sin α) / cos α`: the unified model with `ξ = 1` and
/// `γ = m h / pitch` (docs/calibration.md).
fn central_model(scene: &Scene, focal: f64) -> Result<Central, CalibError> {
    if scene.is_eq1() {
        let cam = scene.camera_at(focal)?;
        return Ok(Central {
            mei: MeiModel::from_camera(&cam),
            source: source_description(&cam),
            what: HYPERBOLIC.into(),
            frame: FRAME_COMMENT.into(),
            fit: None,
        });
    }
    let cam = scene.mirror_camera(focal)?;
    let (cu, cv) = spec_to_file_px(cam.width as f64 / 2.0, cam.height as f64 / 2.0);
    let model = |xi: f64, gamma: f64| MeiModel {
        xi,
        fx: gamma,
        fy: gamma,
        cx: cu,
        cy: cv,
        skew: 0.0,
        k1: 0.0,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        width: cam.width,
        height: cam.height,
    };
    if !is_para_catadioptric(scene) {
        let Some(fit) = fit_central(&cam) else {
            return Err(CalibError::NoCentralFit { shape: scene.mirror.shape.name() });
        };
        let mut mei = model(fit.xi, fit.gamma_px);
        (mei.cx, mei.cy) = spec_to_file_px(fit.principal_px.0, fit.principal_px.1);
        if !cam.aligned() {
            return Ok(misaligned_fit(scene, &cam, focal, mei, fit));
        }
        let source = format!(
            "omni-keeper scene: {} mirror (non-central), best central fit; sensor {}x{} px, pitch {} mm; \
             focal length f = {focal} mm",
            scene.mirror.shape.name(),
            cam.width,
            cam.height,
            cam.pitch
        );
        let frame = format!(
            "# Camera frame: origin at the fitted viewpoint on the mirror axis, {:.3} mm above the floor\n\
             # (robot frame X forward, Y left, Z up); x = -Y, y = -X, z = -(Z - z_view): x image right,\n\
             # y image down, z towards the image centre (straight down).\n",
            fit.viewpoint_height_mm
        );
        let what = format!(
            "the best central fit to a non-central camera (image-radius residual RMS {:.3} px, max {:.3} px over \
             {} points 0.3-6 m away, 0-0.9 m high)",
            fit.rms_px, fit.max_px, fit.points
        );
        return Ok(Central { mei, source, what, frame, fit: Some(fit) });
    }
    // Both present: the scene validated them for this shape and lens.
    let k = match cam.lens {
        Lens::Telecentric { magnification_per_mm } => magnification_per_mm,
        Lens::Perspective => 0.0,
    };
    let h = scene.mirror.param_mm.unwrap_or_default();
    let gamma = focal * k * h / cam.pitch;
    let mei = model(1.0, gamma);
    let source = format!(
        "omni-keeper scene: parabolic mirror h = {h} mm, rim {} mm, telecentric lens {k} per mm of focal length; \
         sensor {}x{} px, pitch {} mm; focal length f = {focal} mm",
        scene.mirror.rim_radius_mm, cam.width, cam.height, cam.pitch
    );
    Ok(Central { mei, source, what: PARA.into(), frame: PARA_FRAME.into(), fit: None })
}

/// The header of a misaligned mirror's best central fit `fit` (its model
/// `mei`, principal point fitted) of `cam` at focal length `focal` (mm).
fn misaligned_fit(scene: &Scene, cam: &MirrorCamera, focal: f64, mei: MeiModel, fit: CentralFit) -> Central {
    let m = &scene.mirror;
    let source = format!(
        "omni-keeper scene: {} mirror offset {:?} mm, tilted {:?} deg (non-central), best central fit with its \
         principal point; sensor {}x{} px, pitch {} mm; focal length f = {focal} mm",
        m.shape.name(),
        m.offset_mm,
        m.tilt_deg,
        cam.width,
        cam.height,
        cam.pitch
    );
    let frame = format!(
        "# Camera frame: origin at the fitted viewpoint on the camera's axis, {:.3} mm above the floor\n\
         # (robot frame X forward, Y left, Z up); x = -Y, y = -X, z = -(Z - z_view): x image right,\n\
         # y image down, z straight down (seen at the fitted principal point).\n",
        fit.viewpoint_height_mm
    );
    let what = format!(
        "the best central fit to a non-central camera, principal point fitted (image residual RMS {:.3} px, \
         max {:.3} px over {} points at 12 azimuths, 0.3-6 m away, 0-0.9 m high)",
        fit.rms_px, fit.max_px, fit.points
    );
    Central { mei, source, what, frame, fit: Some(fit) }
}

/// The unified model a calibration file holds, the description its header
/// gives of it (`what` it is of the camera, its `frame`), and the fit where
/// it is not exact.
struct Central {
    mei: MeiModel,
    source: String,
    what: String,
    frame: String,
    fit: Option<CentralFit>,
}
