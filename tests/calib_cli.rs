//! `omnikeeper calib` through the real binary: the three formats parse back to
//! the closed-form model and name their units; bad input fails with one line
//! and leaves files alone. No GPU needed.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

use omni_keeper::calib::MeiModel;
use omni_keeper::scene::Scene;

/// docs/design.md §2 and §3 defaults, for the closed forms the files are checked against.
const A2: f64 = 233.3;
const B2: f64 = 1135.7;
const PITCH_MM: f64 = 0.0075;

fn omnikeeper(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_omnikeeper")).args(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "failed: {}{}", stdout(o), stderr(o));
    let s = stdout(o);
    assert_eq!(s.lines().count(), 1, "one-line summary expected: {s}");
    s
}

/// A failure with a one-line message on stderr.
fn fails(o: &Output) -> String {
    assert!(!o.status.success(), "unexpected success: {}", stdout(o));
    let e = stderr(o);
    assert_eq!(e.trim_end().lines().count(), 1, "one-line error expected: {e}");
    e
}

/// Tiny YAML reader for these files: `key: value` nested by indentation,
/// `#` comments, `%`/`---` headers, `!!tag` parents; keys joined with `.`.
fn mini_yaml(text: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let mut stack: Vec<(usize, String)> = Vec::new();
    for line in text.lines() {
        let t = line.trim_start();
        if t.is_empty() || t.starts_with('#') || t.starts_with('%') || t == "---" {
            continue;
        }
        let indent = line.len() - t.len();
        let (k, v) = t.split_once(':').unwrap_or_else(|| panic!("not `key: value`: {line}"));
        while stack.last().is_some_and(|(i, _)| *i >= indent) {
            stack.pop();
        }
        let mut path: Vec<&str> = stack.iter().map(|(_, k)| k.as_str()).collect();
        path.push(k);
        let v = v.trim();
        if v.is_empty() || v.starts_with("!!") {
            stack.push((indent, k.to_string()));
        } else {
            out.insert(path.join("."), v.to_string());
        }
    }
    out
}

fn nums(v: &str) -> Vec<f64> {
    v.trim_start_matches('[').trim_end_matches(']').split(',').map(|x| x.trim().parse().unwrap()).collect()
}

/// Closed forms of the unified model (see `src/calib/mod.rs`): ξ = 2bc/(b² + c²),
/// γ = f·a²/((b² + c²)·pitch) px.
fn mei_closed_form(f_mm: f64) -> (f64, f64) {
    let (b, c) = (B2.sqrt(), (A2 + B2).sqrt());
    (2.0 * b * c / (B2 + c * c), f_mm * A2 / ((B2 + c * c) * PITCH_MM))
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn opencv_file_parses_back_to_the_exact_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("omnidir.yml");
    let s = ok(&omnikeeper(&["calib", "--focal", "12.5", "--format", "opencv", "-o", out.to_str().unwrap()]));
    assert!(s.contains("unified (Mei) model") && s.contains("f = 12.5 mm"), "{s}");
    let text = read(&out);
    // Units named in the file.
    assert!(text.contains("in px") && text.contains("xi unitless"), "{text}");
    // What OpenCV's FileStorage wants: its own header, ASCII, a final newline.
    assert!(text.starts_with("%YAML:1.0\n---\n") && text.is_ascii() && text.ends_with('\n'), "{text}");
    let y = mini_yaml(&text);
    assert_eq!((y["image_width"].as_str(), y["image_height"].as_str()), ("640", "480"));
    assert_eq!((y["camera_matrix.rows"].as_str(), y["camera_matrix.dt"].as_str()), ("3", "d"));
    assert_eq!(y["distortion_coefficients.cols"], "4");
    // OpenCV reads a number as real only with '.' or 'e' in it.
    assert!(y["xi"].contains('.') && y["camera_matrix.data"].contains("1.0"), "{text}");
    // The written numbers are the library's model to the last digit.
    let m = MeiModel::from_camera(&Scene::default().camera_at(12.5).unwrap());
    assert_eq!(nums(&y["camera_matrix.data"]), vec![m.fx, m.skew, m.cx, 0.0, m.fy, m.cy, 0.0, 0.0, 1.0]);
    assert_eq!(y["xi"].parse::<f64>().unwrap(), m.xi);
    let (xi, gamma) = mei_closed_form(12.5);
    let k = nums(&y["camera_matrix.data"]);
    assert_eq!(k.len(), 9);
    // Closed form vs file: only decimal rounding of the written numbers.
    assert!((k[0] - gamma).abs() < 1e-9 && (k[4] - gamma).abs() < 1e-9, "{k:?} vs {gamma}");
    assert_eq!([k[1], k[3], k[6], k[7], k[8]], [0.0, 0.0, 0.0, 0.0, 1.0]);
    // Integer pixel centres: cx = W/2 − 0.5, cy = H/2 − 0.5.
    assert_eq!((k[2], k[5]), (319.5, 239.5));
    let x: f64 = y["xi"].parse().unwrap();
    assert!((x - xi).abs() < 1e-12, "{x} vs {xi}");
    assert_eq!(nums(&y["distortion_coefficients.data"]), vec![0.0; 4]);
    // docs/design.md §3: the horizon at f = 10 mm is at 124.7 px; it scales with f.
    assert!((k[0] / x - 124.7 * 1.25).abs() < 0.1, "horizon {} px", k[0] / x);

    // --size rescales the pitch, so the principal point and γ follow the width.
    let small = dir.path().join("small.yml");
    let s = ok(&omnikeeper(&[
        "calib",
        "--focal",
        "12.5",
        "--format",
        "opencv",
        "--size",
        "160x120",
        "-o",
        small.to_str().unwrap(),
    ]));
    assert!(s.contains("160x120"), "{s}");
    let k = nums(&mini_yaml(&read(&small))["camera_matrix.data"]);
    assert_eq!((k[2], k[5]), (79.5, 59.5));
    assert!((k[0] - gamma / 4.0).abs() < 1e-9);
}

#[test]
fn kalibr_file_parses_back_to_the_exact_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("camchain.yaml");
    let s = ok(&omnikeeper(&["calib", "--focal", "10", "--format", "kalibr", "--output", out.to_str().unwrap()]));
    assert!(s.contains("kalibr") && s.contains("unified (Mei) model"), "{s}");
    let text = read(&out);
    assert!(text.contains("xi (unitless), fu (px)") && text.contains("in px"), "{text}");
    assert!(text.contains("\ncam0:\n  camera_model: omni\n"), "{text}");
    let y = mini_yaml(&text);
    assert_eq!(y["cam0.camera_model"], "omni");
    assert_eq!(y["cam0.distortion_model"], "radtan");
    // PyYAML floats need a '.' (and a signed exponent): never write "1e5".
    assert!(!y["cam0.intrinsics"].contains('e'), "{text}");
    let m = MeiModel::from_camera(&Scene::default().camera_at(10.0).unwrap());
    assert_eq!(nums(&y["cam0.intrinsics"]), vec![m.xi, m.fx, m.fy, m.cx, m.cy]);
    let v = nums(&y["cam0.intrinsics"]);
    let (xi, gamma) = mei_closed_form(10.0);
    assert!((v[0] - xi).abs() < 1e-12 && (v[1] - gamma).abs() < 1e-9 && (v[2] - gamma).abs() < 1e-9, "{v:?}");
    assert_eq!((v[3], v[4]), (319.5, 239.5));
    assert_eq!(nums(&y["cam0.distortion_coeffs"]), vec![0.0; 4]);
    assert_eq!(nums(&y["cam0.resolution"]), vec![640.0, 480.0]);
}

#[test]
fn ocamcalib_file_parses_back_and_the_summary_reports_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib_results.txt");
    let s = ok(&omnikeeper(&["calib", "--focal", "10", "--format", "ocamcalib", "-o", out.to_str().unwrap()]));
    assert!(s.contains("OCamCalib polynomial model"), "{s}");
    // "cam2world RMS <x> px, max <y> px; world2cam RMS <x> px, max <y> px".
    let figures: Vec<f64> = s
        .split_whitespace()
        .collect::<Vec<_>>()
        .windows(3)
        .filter(|w| (w[0] == "RMS" || w[0] == "max") && w[2].starts_with("px"))
        .map(|w| w[1].parse().unwrap())
        .collect();
    assert_eq!(figures.len(), 4, "{s}");
    // 0.1 px is the export's promise (calib::OCAM_MAX_ERROR_PX); RMS ≤ max.
    assert!(figures.iter().all(|&e| (0.0..0.1).contains(&e)), "{figures:?}");
    assert!(figures[0] <= figures[1] && figures[2] <= figures[3]);

    let text = read(&out);
    assert!(text.contains("in px") && text.contains("theta in rad"), "{text}");
    let lines: Vec<&str> = text.lines().collect();
    let row = |i: usize| -> Vec<f64> { lines[i].split_whitespace().map(|x| x.parse().unwrap()).collect() };
    let (pol, invpol) = (row(2), row(6));
    assert_eq!(pol[0] as usize, pol.len() - 1);
    assert_eq!(invpol[0] as usize, invpol.len() - 1);
    assert_eq!(row(10), vec![239.5, 319.5]);
    assert_eq!(row(14), vec![1.0, 0.0, 0.0]);
    assert_eq!(row(18), vec![480.0, 640.0]);
    // The horizon (θ = 0) maps to ρ = invpol[0]: docs/design.md §3's 124.7 px at f = 10 mm
    // (0.1 px: the fit's promise plus the table's rounding).
    assert!((invpol[1] - 124.7).abs() < 0.1, "horizon {} px", invpol[1]);
    // And F(ρ) = Σ pol[i]·ρ^i vanishes there (a horizontal ray); at the centre it
    // is negative (straight down).
    let big_f = |rho: f64| pol[1..].iter().rev().fold(0.0, |acc, a| acc * rho + a);
    assert!(pol[1] < 0.0);
    assert!(big_f(invpol[1]).abs() < 0.05 * pol[1].abs(), "F(horizon) = {}", big_f(invpol[1]));
}

#[test]
fn bad_focal_length_fails_with_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.yml");
    let e = fails(&omnikeeper(&["calib", "--focal", "55", "--format", "opencv", "-o", out.to_str().unwrap()]));
    assert!(e.contains("focal length 55 mm outside zoom range [5, 40] mm"), "{e}");
    let e = fails(&omnikeeper(&["calib", "--focal", "-3", "--format", "kalibr", "-o", out.to_str().unwrap()]));
    assert!(e.contains("focal length -3 mm outside zoom range"), "{e}");
    // Not a number: clap's own error (several lines of usage are fine there).
    let o = omnikeeper(&["calib", "--focal", "ten", "--format", "opencv", "-o", out.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("ten"));
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no temporary file left");
}

#[test]
fn bad_scene_fails_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.yml");
    let missing = dir.path().join("missing.toml");
    let e = fails(&omnikeeper(&[
        "calib",
        "--scene",
        missing.to_str().unwrap(),
        "--focal",
        "10",
        "--format",
        "opencv",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert!(e.contains("missing.toml"), "{e}");
    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "[mirror]\na2_mm2 = -1\n").unwrap();
    let e = fails(&omnikeeper(&[
        "calib",
        "--scene",
        broken.to_str().unwrap(),
        "--focal",
        "10",
        "--format",
        "ocamcalib",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert!(e.contains("broken.toml") || e.contains("a2_mm2"), "{e}");
    assert!(!out.exists());
}

#[test]
fn existing_output_is_kept_without_force_and_replaced_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib_results.txt");
    std::fs::write(&out, "precious").unwrap();
    for format in ["opencv", "kalibr", "ocamcalib"] {
        let e = fails(&omnikeeper(&["calib", "--focal", "10", "--format", format, "-o", out.to_str().unwrap()]));
        assert!(e.contains("already exists") && e.contains("--force"), "{e}");
        assert_eq!(read(&out), "precious");
    }
    ok(&omnikeeper(&["calib", "--focal", "10", "--format", "kalibr", "-o", out.to_str().unwrap(), "--force"]));
    assert!(read(&out).contains("cam0:"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left");
}
