//! `omnikeeper calib`: export the simulated camera at one focal length as a
//! calibration file (OpenCV `cv::omnidir`, Kalibr, OCamCalib). No GPU needed.

use std::path::PathBuf;

use crate::app::{AppError, load_scene, parse_size};
use crate::calib::{CalibFormat, CalibReport, write_calibration};

/// Options of `omnikeeper calib`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Focal length (mm), inside the scene's zoom range (default [5, 40] mm).
    #[arg(long, allow_hyphen_values = true)]
    pub focal: f64,
    /// File format: opencv (cv::omnidir YAML), kalibr (camchain YAML) or
    /// ocamcalib (calib_results.txt).
    #[arg(long, value_parser = crate::app::args::named(&CalibFormat::ALL, CalibFormat::name))]
    pub format: CalibFormat,
    /// Image size WxH (px); the sensor keeps its physical size (pitch scales).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Output file; an existing one is kept unless --force.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Writes the calibration file `args` asks for.
pub fn calib(args: &CalibArgs) -> Result<CalibReport, AppError> {
    let inputs: Vec<(&str, &std::path::Path)> = args.scene.as_deref().map(|s| ("--scene", s)).into_iter().collect();
    crate::io::check_outputs(&inputs, &[("--output", &args.output)], args.force)?;
    let mut scene = load_scene(args.scene.as_deref())?;
    if let Some((w, h)) = args.size {
        scene = scene.resized(w, h)?;
    }
    Ok(write_calibration(&scene, args.focal, args.format, &args.output, args.force)?)
}

/// One line naming the model written and its key numbers; for OCamCalib the
/// fit's RMS and max reprojection residuals (px) against the exact model.
pub fn summary(r: &CalibReport) -> String {
    let Some(m) = &r.mei else {
        let what = r.imported.as_deref().unwrap_or("the camera");
        return format!("wrote {} ({}, f = {} mm): {what}", r.path.display(), r.format, r.focal_mm);
    };
    let head = format!("wrote {} ({}, f = {} mm, {}x{} px)", r.path.display(), r.format, r.focal_mm, m.width, m.height);
    if let Some(c) = r.central_fit.as_ref().filter(|c| c.principal_fitted) {
        return format!(
            "{head}: unified (Mei) model, best central fit to a non-central camera, principal point fitted: \
             xi = {:.6}, fx = fy = {:.4} px, cx = {:.3} px, cy = {:.3} px, viewpoint {:.2} mm above the floor; \
             image residual RMS {:.3} px, max {:.3} px over {} points",
            m.xi, m.fx, m.cx, m.cy, c.viewpoint_height_mm, c.rms_px, c.max_px, c.points
        );
    }
    if let Some(c) = &r.central_fit {
        return format!(
            "{head}: unified (Mei) model, best central fit to a non-central camera: xi = {:.6}, fx = fy = {:.4} px, \
             viewpoint {:.2} mm above the floor; image-radius residual RMS {:.3} px, max {:.3} px over {} points",
            m.xi, m.fx, c.viewpoint_height_mm, c.rms_px, c.max_px, c.points
        );
    }
    match &r.ocam {
        None => format!(
            "{head}: unified (Mei) model, exact: xi = {:.6}, fx = fy = {:.4} px, cx = {} px, cy = {} px",
            m.xi, m.fx, m.cx, m.cy
        ),
        Some(o) => format!(
            "{head}: OCamCalib polynomial model (pol degree {}, invpol degree {}) fitted to the exact one: \
             cam2world RMS {:.2e} px, max {:.2e} px; world2cam RMS {:.2e} px, max {:.2e} px",
            o.model.pol.len() - 1,
            o.model.invpol.len() - 1,
            o.cam2world_rms_px,
            o.cam2world_max_px,
            o.world2cam_rms_px,
            o.world2cam_max_px
        ),
    }
}
