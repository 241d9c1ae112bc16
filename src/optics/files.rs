//! Readers of the calibration files a user hands in as the camera
//! (docs/design.md §10.1): Kalibr camchains, OpenCV `cv::FileStorage` YAML
//! (`cv::omnidir`, or `model: fisheye` for `cv::fisheye`) and OCamCalib's
//! `calib_results.txt`. Each check names the key it refuses.

use std::path::Path;

use yaml_rust2::{Yaml, YamlLoader};

use super::calibrated::{CameraModel, FileFormat, Intrinsics, LensModel, kb_theta_max};
use super::{MeiModel, OcamModel};

/// What can go wrong reading a calibration file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationFileError {
    /// The file could not be read.
    #[error("cannot read calibration file {path}: {source}")]
    Read { path: String, source: std::io::Error },
    /// The file is not YAML, or not in any of the three formats.
    #[error("calibration file {path}: {message}")]
    Parse { path: String, message: String },
    /// A key the model needs is missing.
    #[error("calibration file {path}: key `{key}` is missing ({why})")]
    Missing { path: String, key: String, why: String },
    /// A key holds an impossible or unknown value.
    #[error("calibration file {path}: key `{key}` = {value}: {reason}")]
    Invalid { path: String, key: String, value: String, reason: String },
}

type Result<T> = std::result::Result<T, CalibrationFileError>;

/// Reads the calibration file at `path`, its format told by its contents.
pub fn read_camera_file(path: &Path) -> Result<CameraModel> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CalibrationFileError::Read { path: name.clone(), source })?;
    parse_camera(&bytes, &name)
}

/// Parses calibration file contents; `path` names it in messages.
pub fn parse_camera(bytes: &[u8], path: &str) -> Result<CameraModel> {
    let parse = |message: String| CalibrationFileError::Parse { path: path.to_string(), message };
    let text = std::str::from_utf8(bytes).map_err(|_| parse("not UTF-8 text".into()))?;
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if first.starts_with("#polynomial coefficients") || !text.contains(':') {
        return read_ocam(text, bytes, path);
    }
    // OpenCV's `%YAML:1.0` is not a YAML 1.2 directive; its matrix tag is ours to read.
    let opencv = first.starts_with("%YAML:");
    let yaml_text: String = text
        .lines()
        .filter(|l| !l.starts_with("%YAML:"))
        .map(|l| l.replace("!!opencv-matrix", ""))
        .collect::<Vec<_>>()
        .join("\n");
    let docs = YamlLoader::load_from_str(&yaml_text).map_err(|e| parse(format!("not YAML: {e}")))?;
    let doc = docs.into_iter().next().ok_or_else(|| parse("empty file".into()))?;
    let f = Fields { path, doc: &doc, prefix: "" };
    if !opencv && !doc["cam0"].is_badvalue() {
        let cam = Fields { path, doc: &doc["cam0"], prefix: "cam0." };
        return read_kalibr(&cam, bytes);
    }
    if !doc["camera_matrix"].is_badvalue() {
        return read_opencv(&f, bytes);
    }
    Err(parse(
        "neither a Kalibr camchain (`cam0:`), an OpenCV file (`camera_matrix:`) nor OCamCalib's calib_results.txt"
            .into(),
    ))
}

/// Keys of one YAML mapping, their errors naming `prefix` + key.
struct Fields<'a> {
    path: &'a str,
    doc: &'a Yaml,
    prefix: &'static str,
}

impl Fields<'_> {
    fn key(&self, k: &str) -> String {
        format!("{}{k}", self.prefix)
    }

    fn missing(&self, k: &str, why: &str) -> CalibrationFileError {
        CalibrationFileError::Missing { path: self.path.into(), key: self.key(k), why: why.into() }
    }

    fn invalid(&self, k: &str, value: impl std::fmt::Debug, reason: impl Into<String>) -> CalibrationFileError {
        CalibrationFileError::Invalid {
            path: self.path.into(),
            key: self.key(k),
            value: format!("{value:?}").replace('"', "'"),
            reason: reason.into(),
        }
    }

    fn get(&self, k: &str, why: &str) -> Result<&Yaml> {
        let v = &self.doc[k];
        if v.is_badvalue() || v.is_null() { Err(self.missing(k, why)) } else { Ok(v) }
    }

    fn string(&self, k: &str, why: &str) -> Result<String> {
        let v = self.get(k, why)?;
        v.as_str().map(str::to_string).ok_or_else(|| self.invalid(k, v, "must be a name"))
    }

    fn real(&self, k: &str, v: &Yaml) -> Result<f64> {
        let x = match v {
            Yaml::Real(_) => v.as_f64(),
            Yaml::Integer(i) => Some(*i as f64),
            _ => None,
        };
        match x {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(self.invalid(k, v, "must be a finite number")),
        }
    }

    fn number(&self, k: &str, why: &str) -> Result<f64> {
        let v = self.get(k, why)?;
        // OpenCV may write a scalar as a 1×1 matrix.
        if let Some(data) = v["data"].as_vec().filter(|d| d.len() == 1) {
            return self.real(k, &data[0]);
        }
        self.real(k, v)
    }

    /// A list of exactly `n` numbers (a YAML list, or an OpenCV matrix's `data`).
    fn list(&self, k: &str, n: usize, why: &str) -> Result<Vec<f64>> {
        let v = self.get(k, why)?;
        let items = match v.as_vec() {
            Some(items) => items,
            None => v["data"].as_vec().ok_or_else(|| self.invalid(k, v, "must be a list of numbers"))?,
        };
        if items.len() != n {
            return Err(self.invalid(k, items.len(), format!("must hold {n} numbers ({why})")));
        }
        items.iter().map(|x| self.real(k, x)).collect()
    }

    fn size(&self, k: &str, v: f64) -> Result<u32> {
        if v.fract() == 0.0 && (1.0..=16384.0).contains(&v) {
            Ok(v as u32)
        } else {
            Err(self.invalid(k, v, "must be a whole number of pixels in 1..=16384"))
        }
    }

    fn positive(&self, k: &str, v: f64) -> Result<f64> {
        if v > 0.0 { Ok(v) } else { Err(self.invalid(k, v, "must be > 0")) }
    }
}

fn mei(xi: f64, k: Intrinsics, radtan: [f64; 4], (width, height): (u32, u32)) -> MeiModel {
    MeiModel {
        xi,
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        skew: k.skew,
        k1: radtan[0],
        k2: radtan[1],
        p1: radtan[2],
        p2: radtan[3],
        width,
        height,
    }
}

/// A Kalibr camchain's `cam0`: `camera_model`, `intrinsics`, `distortion_model`,
/// `distortion_coeffs`, `resolution`.
fn read_kalibr(f: &Fields<'_>, bytes: &[u8]) -> Result<CameraModel> {
    let model = f.string("camera_model", "pinhole, omni, ds or eucm")?;
    let distortion = match f.doc["distortion_model"].as_str() {
        Some(d) => d.to_string(),
        None if f.doc["distortion_model"].is_badvalue() => "none".into(),
        None => return Err(f.invalid("distortion_model", &f.doc["distortion_model"], "must be a name")),
    };
    let res = f.list("resolution", 2, "[width, height] in px")?;
    let size = (f.size("resolution", res[0])?, f.size("resolution", res[1])?);
    let n_intr = match model.as_str() {
        "pinhole" => 4,
        "omni" => 5,
        "ds" | "eucm" => 6,
        other => {
            return Err(f.invalid("camera_model", other, "unknown: pinhole, omni, ds and eucm are read"));
        }
    };
    let intr = f.list("intrinsics", n_intr, &format!("the {model} model's intrinsics"))?;
    let n_dist = match distortion.as_str() {
        "none" => 0,
        "radtan" | "equidistant" => 4,
        other => {
            return Err(f.invalid("distortion_model", other, "unknown: none, radtan and equidistant are read"));
        }
    };
    let coeffs = if n_dist == 0 {
        vec![0.0; 4]
    } else {
        f.list("distortion_coeffs", n_dist, &format!("the {distortion} distortion's coefficients"))?
    };
    let pin = |s: &[f64]| -> Result<Intrinsics> {
        Ok(Intrinsics {
            fx: f.positive("intrinsics", s[0])?,
            fy: f.positive("intrinsics", s[1])?,
            skew: 0.0,
            cx: s[2],
            cy: s[3],
        })
    };
    let radtan = [coeffs[0], coeffs[1], coeffs[2], coeffs[3]];
    let lens = match (model.as_str(), distortion.as_str()) {
        ("pinhole", "none" | "radtan") => LensModel::Unified(mei(0.0, pin(&intr)?, radtan, size)),
        ("pinhole", "equidistant") => {
            LensModel::KannalaBrandt { k: pin(&intr)?, coeffs: radtan, theta_max: kb_theta_max(&radtan) }
        }
        ("omni", "none" | "radtan") => {
            if intr[0] <= 0.0 {
                return Err(f.invalid("intrinsics", intr[0], "ξ must be > 0"));
            }
            LensModel::Unified(mei(intr[0], pin(&intr[1..])?, radtan, size))
        }
        ("ds", "none") => {
            let alpha = intr[1];
            if !(0.0..=1.0).contains(&alpha) {
                return Err(f.invalid("intrinsics", alpha, "the double sphere's α (second value) must be in [0, 1]"));
            }
            LensModel::DoubleSphere { k: pin(&intr[2..])?, xi: intr[0], alpha }
        }
        ("eucm", "none") => {
            let (alpha, beta) = (intr[0], intr[1]);
            if !(0.0..=1.0).contains(&alpha) {
                return Err(f.invalid("intrinsics", alpha, "the EUCM's α (first value) must be in [0, 1]"));
            }
            if beta <= 0.0 {
                return Err(f.invalid("intrinsics", beta, "the EUCM's β (second value) must be > 0"));
            }
            LensModel::Eucm { k: pin(&intr[2..])?, alpha, beta }
        }
        (m, d) => {
            return Err(f.invalid(
                "distortion_model",
                d,
                format!("not read with camera_model {m}: pinhole takes none, radtan or equidistant; omni none or radtan; ds and eucm none"),
            ));
        }
    };
    let shape_key = if n_dist == 0 { "cam0.intrinsics" } else { "cam0.distortion_coeffs" };
    Ok(CameraModel {
        lens,
        width: size.0,
        height: size.1,
        format: FileFormat::Kalibr,
        path: f.path.into(),
        bytes: bytes.to_vec(),
        shape_key,
        name: format!("{model}-{distortion}"),
        focal_mm: 0.0,
    })
}

/// An OpenCV file: `image_width`, `image_height`, `camera_matrix`,
/// `distortion_coefficients`, and `xi` (`cv::omnidir`) or `model: fisheye`.
fn read_opencv(f: &Fields<'_>, bytes: &[u8]) -> Result<CameraModel> {
    let size = (
        f.size("image_width", f.number("image_width", "the image width in px")?)?,
        f.size("image_height", f.number("image_height", "the image height in px")?)?,
    );
    let model = match f.doc["model"].as_str() {
        Some(m) => m.to_string(),
        None if f.doc["model"].is_badvalue() => "omnidir".into(),
        None => return Err(f.invalid("model", &f.doc["model"], "must be a name")),
    };
    let km = f.list("camera_matrix", 9, "3×3, row-major")?;
    if km[3] != 0.0 || km[6] != 0.0 || km[7] != 0.0 || km[8] != 1.0 {
        return Err(f.invalid("camera_matrix", &km, "must be [fx, s, cx; 0, fy, cy; 0, 0, 1]"));
    }
    let k = Intrinsics {
        fx: f.positive("camera_matrix", km[0])?,
        fy: f.positive("camera_matrix", km[4])?,
        skew: km[1],
        cx: km[2],
        cy: km[5],
    };
    let d = f.list("distortion_coefficients", 4, "k1, k2, p1, p2 (omnidir) or k1..k4 (fisheye)")?;
    let d = [d[0], d[1], d[2], d[3]];
    let lens = match model.as_str() {
        "omnidir" => {
            let xi = f.number("xi", "the unified model's ξ; a fisheye file says `model: fisheye`")?;
            if xi < 0.0 {
                return Err(f.invalid("xi", xi, "must be ≥ 0"));
            }
            LensModel::Unified(mei(xi, k, d, size))
        }
        "fisheye" => LensModel::KannalaBrandt { k, coeffs: d, theta_max: kb_theta_max(&d) },
        other => return Err(f.invalid("model", other, "unknown: omnidir and fisheye are read")),
    };
    Ok(CameraModel {
        lens,
        width: size.0,
        height: size.1,
        format: FileFormat::OpenCv,
        path: f.path.into(),
        bytes: bytes.to_vec(),
        shape_key: "distortion_coefficients",
        name: model,
        focal_mm: 0.0,
    })
}

/// OCamCalib's `calib_results.txt`, read as its C code `get_ocam_model`
/// does: the five data lines after the `#` headers (pol, invpol, centre,
/// affine, size).
fn read_ocam(text: &str, bytes: &[u8], path: &str) -> Result<CameraModel> {
    let keys = ["pol", "invpol", "center", "affine", "image size"];
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).collect();
    let invalid = |key: &str, value: &str, reason: &str| CalibrationFileError::Invalid {
        path: path.into(),
        key: key.into(),
        value: value.into(),
        reason: reason.into(),
    };
    let numbers = |i: usize| -> Result<Vec<f64>> {
        let line = lines.get(i).ok_or_else(|| CalibrationFileError::Missing {
            path: path.into(),
            key: keys[i].into(),
            why: format!("OCamCalib's calib_results.txt has five data lines; this file has {}", lines.len()),
        })?;
        line.split_whitespace()
            .map(|w| w.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| invalid(keys[i], w, "not a number")))
            .collect()
    };
    let counted = |i: usize| -> Result<Vec<f64>> {
        let v = numbers(i)?;
        let n = v.first().copied().unwrap_or(0.0);
        if n.fract() != 0.0 || n < 1.0 || v.len() != n as usize + 1 {
            return Err(invalid(keys[i], lines[i], "a count, then that many coefficients"));
        }
        Ok(v[1..].to_vec())
    };
    let (pol, invpol) = (counted(0)?, counted(1)?);
    let pair = |i: usize, n: usize| -> Result<Vec<f64>> {
        let v = numbers(i)?;
        if v.len() != n {
            return Err(invalid(keys[i], lines[i], &format!("{n} numbers")));
        }
        Ok(v)
    };
    let (centre, affine, size) = (pair(2, 2)?, pair(3, 3)?, pair(4, 2)?);
    let dim = |x: f64| -> Result<u32> {
        if x.fract() == 0.0 && (1.0..=16384.0).contains(&x) {
            Ok(x as u32)
        } else {
            Err(invalid("image size", &x.to_string(), "whole pixels in 1..=16384 (height, then width)"))
        }
    };
    let (height, width) = (dim(size[0])?, dim(size[1])?);
    if (affine[0] - affine[1] * affine[2]).abs() < 1e-12 {
        return Err(invalid("affine", lines[3], "c − d·e must not be 0"));
    }
    if pol[0] >= 0.0 {
        return Err(invalid("pol", lines[0], "its first coefficient (F(0)) must be < 0: the optical axis is −z"));
    }
    let model = OcamModel {
        pol,
        invpol,
        xc: centre[0],
        yc: centre[1],
        c: affine[0],
        d: affine[1],
        e: affine[2],
        width,
        height,
    };
    Ok(CameraModel {
        lens: LensModel::Ocam(model),
        width,
        height,
        format: FileFormat::OcamCalib,
        path: path.into(),
        bytes: bytes.to_vec(),
        shape_key: "pol",
        name: "ocam".into(),
        focal_mm: 0.0,
    })
}
