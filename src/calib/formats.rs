//! The three file formats: OpenCV `cv::omnidir` YAML, Kalibr camchain YAML, OCamCalib text.

use std::fmt;

use super::{MeiModel, OcamFit, OcamModel};
use crate::geometry::OmniCamera;
use crate::optics::FileFormat;

/// Which calibration file to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibFormat {
    /// OpenCV `cv::FileStorage` YAML for `cv::omnidir` (unified model).
    OpenCv,
    /// Kalibr camchain YAML, `omni` camera with `radtan` distortion.
    Kalibr,
    /// OCamCalib (Scaramuzza) `calib_results.txt`.
    OcamCalib,
}

impl CalibFormat {
    /// Every format, in the order `--help` lists them.
    pub const ALL: [CalibFormat; 3] = [CalibFormat::OpenCv, CalibFormat::Kalibr, CalibFormat::OcamCalib];

    /// `opencv`, `kalibr` or `ocamcalib`: the command-line name.
    pub fn name(self) -> &'static str {
        match self {
            CalibFormat::OpenCv => "opencv",
            CalibFormat::Kalibr => "kalibr",
            CalibFormat::OcamCalib => "ocamcalib",
        }
    }
}

/// The format `calib` names a calibration file's format by.
impl From<FileFormat> for CalibFormat {
    fn from(f: FileFormat) -> Self {
        match f {
            FileFormat::Kalibr => CalibFormat::Kalibr,
            FileFormat::OpenCv => CalibFormat::OpenCv,
            FileFormat::OcamCalib => CalibFormat::OcamCalib,
        }
    }
}

impl fmt::Display for CalibFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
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

pub(super) const FRAME_COMMENT: &str = "# Camera frame: origin at the mirror focus F_m = (0, 0, c) of the mirror frame\n\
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
    opencv_yaml_of(m, source, HYPERBOLIC, FRAME_COMMENT)
}

/// What the default headers say of the model, and their frame.
pub(super) const HYPERBOLIC: &str = "exact for a central hyperbolic mirror";

/// [`opencv_yaml`] of another camera: `what` says what the model is of it
/// ("exact for …", or a fit and its residual), `frame` is its `#` lines on
/// the camera frame.
pub fn opencv_yaml_of(m: &MeiModel, source: &str, what: &str, frame: &str) -> String {
    let k = m.camera_matrix();
    let kflat: Vec<f64> = k.iter().flatten().copied().collect();
    format!(
        "%YAML:1.0\n---\n\
# cv::omnidir unified (Mei) camera model, {what}.\n\
# Source: {source}\n\
# Units: camera_matrix [fx, s, cx; 0, fy, cy; 0, 0, 1] in px; xi unitless;\n\
# distortion_coefficients [k1, k2, p1, p2] unitless ({zero});\n\
# image_width, image_height in px. Pixel centres at integer coordinates (OpenCV):\n\
# {centre}\n\
{frame}\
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
        zero = zero_note(what),
        centre = centre_note(m, "cx", "cy"),
    )
}

/// The header's line on the principal point `(cx, cy)` named `u`, `v`: the
/// image centre in integer-centre pixels, or a fitted point.
fn centre_note(m: &MeiModel, u: &str, v: &str) -> String {
    let (cu, cv) = super::spec_to_file_px(f64::from(m.width) / 2.0, f64::from(m.height) / 2.0);
    if m.cx == cu && m.cy == cv {
        format!("{u} = width/2 - 0.5, {v} = height/2 - 0.5.")
    } else {
        format!("{u}, {v} fitted (the image centre is at width/2 - 0.5, height/2 - 0.5).")
    }
}

/// Why the distortion terms are zero, as the header says it.
fn zero_note(what: &str) -> &'static str {
    if what.starts_with("exact") { "zero: the model is exact" } else { "zero: not fitted" }
}

/// Kalibr camchain YAML (`cam0`, `camera_model: omni`, `intrinsics: [xi, fu,
/// fv, pu, pv]`, `distortion_model: radtan`, `distortion_coeffs: [k1, k2, r1,
/// r2]`, `resolution: [W, H]`). Kalibr (aslam_cv) uses OpenCV's integer pixel
/// centres. `rostopic` is a placeholder that Kalibr's bag tools need.
pub fn kalibr_yaml(m: &MeiModel, source: &str) -> String {
    kalibr_yaml_of(m, source, HYPERBOLIC, FRAME_COMMENT)
}

/// [`kalibr_yaml`] of another central camera (as [`opencv_yaml_of`]).
pub fn kalibr_yaml_of(m: &MeiModel, source: &str, what: &str, frame: &str) -> String {
    // Built line by line: a `\` continuation in a string literal would eat the
    // indentation that makes these keys children of `cam0`.
    let lines = [
        format!("# Kalibr camchain: unified (Mei) camera model, {what}."),
        format!("# Source: {source}"),
        "# Units: intrinsics [xi (unitless), fu (px), fv (px), pu (px), pv (px)];".into(),
        format!("# distortion_coeffs [k1, k2, r1, r2] unitless ({});", zero_note(what)),
        "# resolution [width, height] in px. Pixel centres at integer coordinates:".into(),
        format!("# {}", centre_note(m, "pu", "pv")),
        frame.trim_end().into(),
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
    let footer = format!(
        "# Frame: x = -X, y = -Y, z = Z - c (mirror frame, origin at the mirror focus F_m).\n\
# Fit to the exact model (centre to mirror rim): cam2world RMS {:.3e} px, max {:.3e} px;\n\
# world2cam RMS {:.3e} px, max {:.3e} px.\n",
        fit.cam2world_rms_px, fit.cam2world_max_px, fit.world2cam_rms_px, fit.world2cam_max_px,
    );
    ocamcalib_txt_of(&fit.model, source, &footer)
}

/// [`ocamcalib_txt`] of any OCamCalib model: `footer` is its `#` lines
/// after the units (its frame, where it came from).
pub fn ocamcalib_txt_of(m: &OcamModel, source: &str, footer: &str) -> String {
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
{footer}",
        pol = list(&m.pol),
        invpol = list(&m.invpol),
        xc = real(m.xc),
        yc = real(m.yc),
        c = real(m.c),
        d = real(m.d),
        e = real(m.e),
        h = m.height,
        w = m.width,
    )
}

/// A Kalibr camchain of any camera model it names: `cam0` with
/// `camera_model`, `intrinsics`, `distortion_model`, `distortion_coeffs`
/// and `resolution`, after the `#` lines of `header`.
pub fn kalibr_camchain(
    header: &[String],
    (camera_model, intrinsics): (&str, &[f64]),
    (distortion_model, coeffs): (&str, &[f64]),
    (width, height): (u32, u32),
) -> String {
    let mut lines: Vec<String> = header.iter().map(|l| format!("# {l}")).collect();
    lines.extend([
        "cam0:".into(),
        format!("  camera_model: {camera_model}"),
        format!("  intrinsics: [{}]", join(intrinsics)),
        format!("  distortion_model: {distortion_model}"),
        format!("  distortion_coeffs: [{}]", join(coeffs)),
        format!("  resolution: [{width}, {height}]"),
        "  # Placeholder: the image topic of your bag.".into(),
        "  rostopic: /cam0/image_raw".into(),
    ]);
    lines.join("\n") + "\n"
}

/// An OpenCV `cv::fisheye` file (`model: fisheye`, docs/design.md §10.1):
/// `camera_matrix` (`[fx, s, cx; 0, fy, cy; 0, 0, 1]`, px, integer pixel
/// centres) and `distortion_coefficients` `[k1, k2, k3, k4]`.
pub fn opencv_fisheye_yaml(
    header: &[String],
    k: [[f64; 3]; 3],
    coeffs: [f64; 4],
    (width, height): (u32, u32),
) -> String {
    let kflat: Vec<f64> = k.iter().flatten().copied().collect();
    let head: String = header.iter().map(|l| format!("# {l}\n")).collect();
    format!(
        "%YAML:1.0\n---\n{head}model: fisheye\nimage_width: {width}\nimage_height: {height}\n\
camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {kd} ]\n\
distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ {dd} ]\n",
        kd = join(&kflat),
        dd = join(&coeffs),
    )
}
