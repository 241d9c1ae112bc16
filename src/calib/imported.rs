//! Re-exporting a calibrated camera (docs/design.md §10.1): the file it was
//! read from, unchanged, where the format is that file's and the focal
//! length and size are those the file holds at; else its model rescaled
//! (the zoom and `--size` scale the image about the principal point), in
//! any format that holds the model exactly.

use super::formats::{kalibr_camchain, ocamcalib_txt_of, opencv_fisheye_yaml, opencv_yaml_of};
use super::{CalibError, CalibFormat, MeiModel};
use crate::optics::{CalibratedCamera, Intrinsics, LensModel, Looking};
use crate::scene::Scene;

/// The bytes of `scene`'s calibrated camera at focal length `focal` (mm)
/// in `format`, and what they are.
pub(super) fn imported_file(scene: &Scene, focal: f64, format: CalibFormat) -> Result<(Vec<u8>, String), CalibError> {
    let cam = scene.calibrated_camera(focal)?;
    let m = &cam.model;
    let native = CalibFormat::from(m.format);
    // Image offsets from the principal point grow by s: zoom × size.
    let s = 1.0 / cam.file_per_px;
    if native == format && s == 1.0 && (cam.width, cam.height) == (m.width, m.height) {
        return Ok((m.bytes.clone(), format!("the file {} unchanged", m.path)));
    }
    let text = rescaled(&cam, (focal, s), format).ok_or_else(|| CalibError::NotExact {
        model: m.name.clone(),
        format,
        native,
    })?;
    Ok((text.into_bytes(), format!("the {} model of {}, its image scaled by {s}", m.name, m.path)))
}

/// The model's file in `format` at focal length `focal` (mm), its image
/// scaled by `s` about the principal point, at the scene's size; `None`
/// where `format` cannot hold the model exactly.
fn rescaled(cam: &CalibratedCamera, (focal, s): (f64, f64), format: CalibFormat) -> Option<String> {
    let m = &cam.model;
    let k = cam.k;
    // Integer-centre pixels: the principal point scales with the size in
    // continuous coordinates (+0.5), not with the zoom.
    let centre = |c: f64| (c + 0.5) * k - 0.5;
    let size = (cam.width, cam.height);
    let intr = |i: &Intrinsics| Intrinsics {
        fx: i.fx * s,
        fy: i.fy * s,
        skew: i.skew * s,
        cx: centre(i.cx),
        cy: centre(i.cy),
    };
    let looking = match cam.looking {
        Looking::Down => "down (x = -Y, y = -X, z = -Z)",
        Looking::Up => "up (x = Y, y = -X, z = Z)",
    };
    let header = vec![
        format!("{} camera model, as read from {}.", m.name, m.path),
        format!(
            "Its image scaled by {s} about the principal point (focal length {focal} mm, {}x{} px).",
            cam.width, cam.height
        ),
        format!(
            "Camera frame: viewpoint {} mm above the floor on the robot axis (X forward, Y left, Z up), looking {looking}.",
            cam.camera_height
        ),
    ];
    match (&m.lens, format) {
        (LensModel::Unified(u), CalibFormat::OpenCv | CalibFormat::Kalibr) => {
            let i = intr(&Intrinsics { fx: u.fx, fy: u.fy, skew: u.skew, cx: u.cx, cy: u.cy });
            let mei =
                MeiModel { fx: i.fx, fy: i.fy, skew: i.skew, cx: i.cx, cy: i.cy, width: size.0, height: size.1, ..*u };
            if format == CalibFormat::OpenCv {
                let frame: String = header[1..].iter().map(|l| format!("# {l}\n")).collect();
                return Some(opencv_yaml_of(&mei, &header[0], "from a calibration file", &frame));
            }
            // Kalibr's omni and pinhole take no skew.
            if mei.skew != 0.0 {
                return None;
            }
            let radtan = [mei.k1, mei.k2, mei.p1, mei.p2];
            let (model, intrinsics) = if mei.xi == 0.0 {
                ("pinhole", vec![mei.fx, mei.fy, mei.cx, mei.cy])
            } else {
                ("omni", vec![mei.xi, mei.fx, mei.fy, mei.cx, mei.cy])
            };
            Some(kalibr_camchain(&header, (model, &intrinsics), ("radtan", &radtan), size))
        }
        (LensModel::KannalaBrandt { k: i, coeffs, .. }, CalibFormat::OpenCv) => {
            let i = intr(i);
            let km = [[i.fx, i.skew, i.cx], [0.0, i.fy, i.cy], [0.0, 0.0, 1.0]];
            Some(opencv_fisheye_yaml(&header, km, *coeffs, size))
        }
        (LensModel::KannalaBrandt { k: i, coeffs, .. }, CalibFormat::Kalibr) if i.skew == 0.0 => {
            let i = intr(i);
            Some(kalibr_camchain(&header, ("pinhole", &[i.fx, i.fy, i.cx, i.cy]), ("equidistant", coeffs), size))
        }
        (LensModel::DoubleSphere { k: i, xi, alpha }, CalibFormat::Kalibr) if i.skew == 0.0 => {
            let i = intr(i);
            Some(kalibr_camchain(&header, ("ds", &[*xi, *alpha, i.fx, i.fy, i.cx, i.cy]), ("none", &[]), size))
        }
        (LensModel::Eucm { k: i, alpha, beta }, CalibFormat::Kalibr) if i.skew == 0.0 => {
            let i = intr(i);
            Some(kalibr_camchain(&header, ("eucm", &[*alpha, *beta, i.fx, i.fy, i.cx, i.cy]), ("none", &[]), size))
        }
        (LensModel::Ocam(o), CalibFormat::OcamCalib) => {
            // Offsets × s: F(ρ) → s F(ρ / s), ρ(θ) → s ρ(θ).
            let mut o = o.clone();
            for (i, a) in o.pol.iter_mut().enumerate() {
                *a *= s.powi(1 - i as i32);
            }
            for a in o.invpol.iter_mut() {
                *a *= s;
            }
            (o.xc, o.yc) = (centre(o.xc), centre(o.yc));
            (o.width, o.height) = size;
            let footer: String = header[1..].iter().map(|l| format!("# {l}\n")).collect();
            Some(ocamcalib_txt_of(&o, &header[0], &footer))
        }
        _ => None,
    }
}
