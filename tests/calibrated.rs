//! A user's calibration file as the camera (docs/design.md §10.1): every
//! model's round trips, the models against closed forms and against each
//! other (independent formulas), the mirror's own export read back as the
//! mirror, the checks by key, and the renderer's ids against the exact model.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use omni_keeper::geometry::Pose;
use omni_keeper::labels::goal_mask;
use omni_keeper::optics::SceneCamera;
use omni_keeper::optics::{CameraModel, LensModel, Optics, parse_camera, read_camera_file};
use omni_keeper::render::{RayGrid, Renderer, object_id};
use omni_keeper::scene::{Scene, SceneError};

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel)
}

/// Every shipped calibration file.
const CAMERAS: [&str; 7] = [
    "kalibr-omni.yaml",
    "kalibr-ds.yaml",
    "kalibr-eucm.yaml",
    "kalibr-equidistant.yaml",
    "opencv-omnidir.yaml",
    "opencv-fisheye.yaml",
    "ocam_calib_results.txt",
];

/// Every shipped scene with a calibrated camera.
const SCENES: [&str; 8] = [
    "camera-kalibr-omni",
    "camera-ocamcalib",
    "camera-kalibr-ds",
    "camera-kalibr-eucm",
    "camera-kalibr-equidistant",
    "camera-opencv-fisheye",
    "camera-opencv-omnidir",
    "camera-fisheye-up",
];

fn scene(name: &str) -> Scene {
    Scene::load(&asset(&format!("scenes/{name}.toml"))).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn model(text: &str) -> CameraModel {
    parse_camera(text.as_bytes(), "test.yaml").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_model_projects_its_rays_back_to_their_pixels() {
    for name in CAMERAS {
        let m = read_camera_file(&asset(&format!("cameras/{name}"))).unwrap();
        // The OCamCalib export's inverse polynomial is fitted out to the
        // mirror's rim (its file states 6e-4 px); the others are exact.
        let (tol, reach) = if matches!(m.lens, LensModel::Ocam(_)) { (1e-3, 150.0) } else { (1e-6, f64::INFINITY) };
        let (pu, pv) = m.lens.principal_point();
        let mut n = 0;
        for j in (0..m.height).step_by(7) {
            for i in (0..m.width).step_by(7) {
                let (u, v) = (i as f64 + 0.3, j as f64 + 0.6);
                if (u - pu).hypot(v - pv) > reach {
                    continue;
                }
                let Some(q) = m.lens.unproject(u, v) else { continue };
                assert!((q.norm() - 1.0).abs() < 1e-12, "{name}: not a unit ray");
                let (bu, bv) = m.lens.project(q).unwrap_or_else(|| panic!("{name}: ({u}, {v}) has no image"));
                assert!((bu - u).hypot(bv - v) < tol, "{name}: ({u}, {v}) -> ({bu}, {bv})");
                // And direction -> pixel -> direction.
                let back = m.lens.unproject(bu, bv).unwrap();
                assert!((back - q).norm() < tol * 1e-2, "{name}: ray at ({u}, {v})");
                n += 1;
            }
        }
        assert!(n > 1000, "{name}: only {n} pixels have rays");
    }
}

#[test]
fn the_models_agree_with_closed_forms_and_with_each_other() {
    let kalibr = |model: &str, intr: &str, dist: &str, coeffs: &str| {
        model_of(&format!(
            "cam0:\n  camera_model: {model}\n  intrinsics: [{intr}]\n  distortion_model: {dist}\n  \
             distortion_coeffs: [{coeffs}]\n  resolution: [640, 480]\n"
        ))
    };
    fn model_of(t: &str) -> LensModel {
        model(t).lens
    }
    let dirs: Vec<Vector3<f64>> = (0..200)
        .map(|k| {
            let th = 1.4 * (k as f64 + 0.5) / 200.0;
            let ph = k as f64 * 2.4;
            Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
        })
        .collect();
    // The equidistant lens without distortion: r = f θ.
    let kb = kalibr("pinhole", "150.0, 150.0, 320.0, 240.0", "equidistant", "0.0, 0.0, 0.0, 0.0");
    // EUCM with α = 0 is the pinhole: u = f x / z.
    let pin = kalibr("eucm", "0.0, 1.0, 150.0, 150.0, 320.0, 240.0", "none", "");
    for d in &dirs {
        let (u, v) = kb.project(*d).unwrap();
        let theta = d.xy().norm().atan2(d.z);
        assert!(((u - 320.0).hypot(v - 240.0) - 150.0 * theta).abs() < 1e-9);
        let (u, v) = pin.project(*d).unwrap();
        assert!((u - (320.0 + 150.0 * d.x / d.z)).abs() < 1e-9 && (v - (240.0 + 150.0 * d.y / d.z)).abs() < 1e-9);
    }
    // The double sphere with ξ = 0 is the EUCM with β = 1 (Usenko et al.),
    // and the unified model is the EUCM with β = 1, α = ξ/(1+ξ), f/(1+ξ).
    let ds = kalibr("ds", "0.0, 0.6, 200.0, 190.0, 320.0, 240.0", "none", "");
    let eucm = kalibr("eucm", "0.6, 1.0, 200.0, 190.0, 320.0, 240.0", "none", "");
    let xi = 0.9;
    let a = xi / (1.0 + xi);
    let mei = kalibr("omni", &format!("{xi}, 200.0, 190.0, 320.0, 240.0"), "none", "");
    let eucm_mei = kalibr("eucm", &format!("{a}, 1.0, {}, {}, 320.0, 240.0", 200.0 / 1.9, 190.0 / 1.9), "none", "");
    for d in &dirs {
        let (p, q) = (ds.project(*d).unwrap(), eucm.project(*d).unwrap());
        assert!((p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() < 1e-9, "ds vs eucm at {d:?}");
        let (p, q) = (mei.project(*d).unwrap(), eucm_mei.project(*d).unwrap());
        assert!((p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() < 1e-9, "unified vs eucm at {d:?}");
    }
}

/// The default mirror's own exports, read back as cameras at its focus,
/// give eq. 1's rays inside the rim: the Kalibr file exactly, the OCamCalib
/// fit to its stated accuracy.
#[test]
fn the_mirror_exported_and_read_back_is_the_mirror() {
    let mirror = Scene::default().camera_at(10.0).unwrap();
    let rim = mirror.rim_radius_px();
    for (name, tol) in [("camera-kalibr-omni", 1e-9), ("camera-ocamcalib", 2e-5)] {
        let cam = scene(name).optics(10.0).unwrap();
        let mut n = 0;
        for j in (0..480).step_by(5) {
            for i in (0..640).step_by(5) {
                let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
                if (u - 320.0).hypot(v - 240.0) > rim - 1.0 {
                    continue;
                }
                let want = mirror.back_project(u, v).unwrap();
                let (o, d) = cam.robot_ray(u, v).unwrap_or_else(|| panic!("{name}: no ray at ({u}, {v})"));
                assert!((o - mirror.focus_world(&Pose::new(0.0, 0.0, 0.0))).norm() < 1e-9, "{name}: viewpoint");
                assert!((d - want.normalize()).norm() < tol, "{name}: ({u}, {v}) {d:?} vs {want:?}");
                n += 1;
            }
        }
        assert!(n > 3000, "{name}: {n}");
    }
}

#[test]
fn the_zoom_and_the_size_scale_the_image_about_the_principal_point() {
    let s = scene("camera-kalibr-equidistant");
    let (c10, c20) = (s.optics(10.0).unwrap(), s.optics(20.0).unwrap());
    let small = s.resized(320, 240).unwrap().optics(10.0).unwrap();
    let (cx, cy) = c10.centre();
    // The file's principal point (321.3, 238.6) in continuous pixels.
    assert!((cx - 321.8).abs() < 1e-12 && (cy - 239.1).abs() < 1e-12);
    let home = Pose::new(0.0, 0.0, 0.3);
    for p in [Vector3::new(800.0, 300.0, 100.0), Vector3::new(-1500.0, 2200.0, 0.0), Vector3::new(40.0, -600.0, 0.0)] {
        let a = c10.project_world(&home, p).unwrap().0;
        let b = c20.project_world(&home, p).unwrap().0;
        let q = small.project_world(&home, p).unwrap().0;
        // Twice the focal length: the image about the principal point twice as large.
        assert!((b.u - cx - 2.0 * (a.u - cx)).abs() < 1e-9 && (b.v - cy - 2.0 * (a.v - cy)).abs() < 1e-9);
        // Half the width: every pixel coordinate halves.
        assert!((q.u - a.u / 2.0).abs() < 1e-9 && (q.v - a.v / 2.0).abs() < 1e-9);
        // And back: the pixel's ray passes through the point.
        let (o, d) = c20.robot_ray(b.u, b.v).unwrap();
        let w = home.world_to_robot(p) - o;
        assert!((w.normalize() - d).norm() < 1e-9);
    }
}

/// `calib` of a calibrated camera: its own file byte for byte where the
/// format, focal length and size are the file's; else its model with the
/// image scaled, which read back projects as the scene's camera at that
/// focal length and size; a format that cannot hold the model is refused.
#[test]
fn calib_writes_an_imported_camera_back_unchanged_or_rescaled() {
    use omni_keeper::calib::{CalibError, CalibFormat, write_calibration};
    let dir = tempfile::tempdir().unwrap();
    for (name, file, native, other) in [
        ("camera-kalibr-ds", "kalibr-ds.yaml", CalibFormat::Kalibr, None),
        ("camera-kalibr-equidistant", "kalibr-equidistant.yaml", CalibFormat::Kalibr, Some(CalibFormat::OpenCv)),
        ("camera-opencv-fisheye", "opencv-fisheye.yaml", CalibFormat::OpenCv, Some(CalibFormat::Kalibr)),
        ("camera-opencv-omnidir", "opencv-omnidir.yaml", CalibFormat::OpenCv, Some(CalibFormat::Kalibr)),
        ("camera-ocamcalib", "ocam_calib_results.txt", CalibFormat::OcamCalib, None),
    ] {
        let s = scene(name);
        let out = dir.path().join(format!("{name}-same"));
        write_calibration(&s, 10.0, native, &out, false).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(asset(&format!("cameras/{file}"))).unwrap(), "{name}");
        // At 17 mm and half the size, in the file's format and another that holds the model.
        let small = s.resized(320, 240).unwrap();
        let cam = small.optics(17.0).unwrap();
        for format in [Some(native), other].into_iter().flatten() {
            let out = dir.path().join(format!("{name}-{format}"));
            write_calibration(&small, 17.0, format, &out, false).unwrap();
            let back = read_camera_file(&out).unwrap();
            assert_eq!((back.width, back.height), (320, 240));
            let home = Pose::new(0.0, 0.0, 0.0);
            for p in [Vector3::new(900.0, 400.0, 100.0), Vector3::new(-300.0, 1700.0, 0.0), Vector3::new(0.0, 0.0, 0.0)]
            {
                let want = cam.project_world(&home, p).unwrap().0;
                let SceneCamera::Calibrated(c) = &cam else { panic!() };
                let q = c.robot_to_camera(p - c.viewpoint());
                let (u, v) = back.lens.project(q).unwrap();
                // Integer-centre pixels of the file, continuous ones of the scene.
                assert!((u + 0.5 - want.u).abs() < 1e-6 && (v + 0.5 - want.v).abs() < 1e-6, "{name} {format}: {p:?}");
            }
        }
        if other.is_none() && native != CalibFormat::OpenCv {
            let e = write_calibration(&s, 10.0, CalibFormat::OpenCv, &dir.path().join("x"), false).unwrap_err();
            assert!(matches!(e, CalibError::NotExact { .. }) && e.to_string().contains("--format"), "{e}");
        }
    }
}

fn refused(scene_text: &str, file: Option<(&str, &str)>, key: &str, reason: &str) {
    let dir = tempfile::tempdir().unwrap();
    if let Some((name, text)) = file {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let e = Scene::from_toml_in(scene_text, "t.toml", Some(dir.path())).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(key) && msg.contains(reason), "want `{key}` and `{reason}` in: {msg}");
}

#[test]
fn a_calibration_file_that_cannot_serve_is_refused_by_key() {
    let cam = |extra: &str| format!("[camera]\ncalibration = \"c.yaml\"\ncamera_height_mm = 400.0\n{extra}");
    let kalibr = |model: &str, intr: &str, dist: &str, coeffs: &str, res: &str| {
        format!(
            "cam0:\n  camera_model: {model}\n  intrinsics: [{intr}]\n  distortion_model: {dist}\n  \
             distortion_coeffs: [{coeffs}]\n  resolution: [{res}]\n"
        )
    };
    let good = kalibr("pinhole", "150.0, 150.0, 319.5, 239.5", "equidistant", "0.0, 0.0, 0.0, 0.0", "640, 480");
    assert!(Scene::from_toml_in(&cam(""), "t.toml", None).is_err());
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.yaml"), &good).unwrap();
    Scene::from_toml_in(&cam(""), "t.toml", Some(dir.path())).unwrap();
    // Missing keys, unknown models.
    let no_intr = good.replace("  intrinsics: [150.0, 150.0, 319.5, 239.5]\n", "");
    refused(&cam(""), Some(("c.yaml", &no_intr)), "cam0.intrinsics", "is missing");
    let fov = good.replace("distortion_model: equidistant", "distortion_model: fov");
    refused(&cam(""), Some(("c.yaml", &fov)), "cam0.distortion_model", "unknown");
    let model = good.replace("camera_model: pinhole", "camera_model: scaramuzza");
    refused(&cam(""), Some(("c.yaml", &model)), "cam0.camera_model", "unknown");
    let short = good.replace("150.0, 150.0, 319.5, 239.5", "150.0, 319.5, 239.5");
    refused(&cam(""), Some(("c.yaml", &short)), "cam0.intrinsics", "must hold 4 numbers");
    let no_xi = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   \
                 cols: 3\n   dt: d\n   data: [ 150., 0., 319.5, 0., 150., 239.5, 0., 0., 1. ]\n\
                 distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0., 0., 0., 0. ]\n";
    refused(&cam(""), Some(("c.yaml", no_xi)), "`xi` is missing", "model: fisheye");
    // A resolution that is not the scene's.
    let small = good.replace("640, 480", "320, 240");
    refused(&cam(""), Some(("c.yaml", &small)), "camera.width_px", "is for 320x240 px images");
    // An unprojection that folds inside the image: θ_d = θ (1 − 0.5 θ²) turns back at θ = 0.816 rad, 98 px out.
    let folds = good.replace("0.0, 0.0, 0.0, 0.0", "-0.5, 0.0, 0.0, 0.0");
    refused(&cam(""), Some(("c.yaml", &folds)), "camera.calibration", "check `cam0.distortion_coeffs`");
    // Keys of a calibrated camera without one; a mirror with one; a looking-up camera that sees no floor.
    refused("[camera]\nfov_deg = 180.0\n", None, "camera.fov_deg", "a key of a calibrated camera");
    refused(&cam("[mirror]\nrim_radius_mm = 10.0\n"), Some(("c.yaml", &good)), "mirror", "has no mirror");
    refused(&cam("looking = \"up\"\nfov_deg = 170.0\n"), Some(("c.yaml", &good)), "camera.fov_deg", "sees no floor");
    refused(&cam("fov_deg = 400.0\n"), Some(("c.yaml", &good)), "camera.fov_deg", "(0, 360]");
    let low = cam("").replace("400.0", "100.0");
    refused(&low, Some(("c.yaml", &good)), "camera.camera_height_mm", "above the robot's body");
    // Stages that rest on eq. 1 or a mirror say which camera this is.
    let s = Scene::from_toml_in(&cam(""), "t.toml", Some(dir.path())).unwrap();
    let e = s.camera_at(10.0).unwrap_err();
    assert!(
        matches!(e, SceneError::NeedsEq1 { .. }) && e.to_string().contains("calibrated pinhole-equidistant"),
        "{e}"
    );
}

/// The shader's grid of rays (read here by its plain-Rust twin) against
/// the exact model, over the zoom range: bilinear between rays a few pixels
/// apart, it is off by under 3e-4 rad (0.08 px at 270 px per rad), but for
/// the two cells next to the edge of a model's rays (a unified model with
/// ξ > 1 ends inside the image), where they turn ever faster.
#[test]
fn the_ray_grid_holds_the_models_rays_over_the_zoom_range() {
    for name in SCENES {
        let s = scene(name);
        let c = &s.camera;
        let SceneCamera::Calibrated(base) = s.optics(c.focal_mm).unwrap() else { panic!("{name}") };
        let grid = RayGrid::of(&base, c.pixel_pitch_mm, c.focal_mm, c.zoom_min_mm);
        let (cx, cy) = base.centre();
        let mut worst: f64 = 0.0;
        for f in [c.zoom_min_mm, c.focal_mm, 17.3, c.zoom_max_mm] {
            let cam = base.at_focal(f);
            for j in (0..c.height_px).step_by(9) {
                for i in (0..c.width_px).step_by(9) {
                    let (u, v) = (i as f64 + 0.37, j as f64 + 0.81);
                    let q = ((u - cx) * c.pixel_pitch_mm / f, (cy - v) * c.pixel_pitch_mm / f);
                    let (Some(exact), Some(g)) = (cam.camera_ray(u, v), grid.ray(q.0, q.1)) else { continue };
                    if near_edge(&grid, q) {
                        continue;
                    }
                    let d = cam.camera_to_robot(exact);
                    let g = Vector3::new(g[0], g[1], g[2]).normalize();
                    worst = worst.max((g - d).norm());
                }
            }
        }
        eprintln!("{name}: grid off by {worst:.2e} rad at most");
        assert!(worst < 3e-4, "{name}: grid off by {worst:.2e} rad");
    }
}

/// Whether a grid entry within two cells of `q` has no ray.
fn near_edge(grid: &RayGrid, q: (f64, f64)) -> bool {
    let cell = |x: f64| ((x + grid.q_max) / (2.0 * grid.q_max) * (grid.n - 1) as f64) as i64;
    let (i, j) = (cell(q.0), cell(q.1));
    (-2..=3).any(|dj| {
        (-2..=3).any(|di| {
            let (a, b) = (i + di, j + dj);
            let n = grid.n as i64;
            (0..n).contains(&a) && (0..n).contains(&b) && grid.entries[(b * n + a) as usize][3] < 0.0
        })
    })
}

/// The renderer's ball and goal ids (its grid of rays, interpolated in f32)
/// against the labels' masks, which trace the exact model in f64.
#[test]
fn the_rendered_ids_are_the_exact_models() {
    let Some(ctx) = common::gpu() else { return };
    for name in SCENES {
        let cases = [
            (Pose::new(0.0, 700.0, 1.2), [300.0, 1800.0], 10.0),
            (Pose::new(-400.0, 500.0, 2.0), [-900.0, 1000.0], 7.0),
            (Pose::new(600.0, 900.0, -0.4), [900.0, 600.0], 14.0),
        ];
        common::ids_match_labels(&ctx, name, &scene(name).resized(320, 240).unwrap(), &cases);
    }
}

/// The mirror's Kalibr export, read back as the camera at the mirror's
/// focus, renders the mirror's frame inside the rim.
#[test]
fn the_mirror_and_its_export_render_the_same_ids_inside_the_rim() {
    let Some(ctx) = common::gpu() else { return };
    let (a, b) = (Scene::default().resized(320, 240).unwrap(), scene("camera-kalibr-omni").resized(320, 240).unwrap());
    let (mut ra, mut rb) = (Renderer::new(&ctx, &a).unwrap(), Renderer::new(&ctx, &b).unwrap());
    for spec in common::random_frames(&a, 6, 7, 20.0) {
        let (fa, fb) = (ra.render_one(&spec).unwrap(), rb.render_one(&spec).unwrap());
        let (mut n, mut wrong) = (0, 0);
        for (p, q) in fa.ids.pixels().zip(fb.ids.pixels()) {
            if p[0] != object_id::HOLDER {
                n += 1;
                wrong += usize::from(p[0] != q[0]);
            }
        }
        assert!(n > 10_000 && wrong <= n / 500, "{wrong} of {n} pixels differ at {spec:?}");
    }
}

/// The tiles learner's cues through a calibrated camera: ball centres and
/// floor points placed by the model's forward map, read back from their
/// polar position about the principal point, give their distance and
/// bearing (the image angle alone would not: the equidistant lens's
/// principal point is off the centre, the looking-up camera's image is the
/// mirror image of the floor's bearings).
#[test]
fn the_tiles_cues_read_floor_positions_through_a_calibrated_camera() {
    use omni_keeper::geometry::{image_polar, wrap_pi};
    use omni_keeper::learn::tiles::cues::CueReader;
    for name in ["camera-kalibr-equidistant", "camera-fisheye-up", "camera-opencv-omnidir", "camera-kalibr-eucm"] {
        let s = scene(name).resized(160, 120).unwrap();
        let cues = CueReader::new(&s).unwrap();
        let (mut checked, mut skew) = (0, 0.0f64);
        for f in [s.camera.focal_mm, 6.0, 14.0] {
            let cam = s.optics(f).unwrap();
            let (cx, cy) = cam.centre();
            let home = Pose::new(0.0, 0.0, 0.0);
            for k in 0..16 {
                let psi = wrap_pi(k as f64 * std::f64::consts::TAU / 16.0 + 0.1);
                for d in [400.0, 900.0, 1500.0, 2500.0] {
                    for z in [s.ball.radius_mm, 0.0] {
                        let Some((p, _)) = cam.project_world(&home, Vector3::new(d * psi.cos(), d * psi.sin(), z))
                        else {
                            continue;
                        };
                        if !(0.0..160.0).contains(&p.u) || !(0.0..120.0).contains(&p.v) {
                            continue;
                        }
                        let (r, theta) = image_polar(p.u - cx, p.v - cy);
                        let got = cues.sighting(r, theta, f, z);
                        assert!(
                            (got.distance_mm - d).abs() < 1e-6 * d,
                            "{name} f {f}: {d} mm read {}",
                            got.distance_mm
                        );
                        assert!(wrap_pi(got.bearing_rad - psi).abs() < 1e-6, "{name} f {f}: bearing at ψ {psi}");
                        skew = skew.max(wrap_pi(theta - psi).abs());
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked >= 60, "{name}: {checked} points in view");
        if name == "camera-fisheye-up" {
            assert!(skew > 1.0, "{name}: image angles are the bearings' mirror image, skew {skew}");
        }
    }
}

/// The goal-mouth fit through calibrated cameras: analytic goal masks give
/// back the pose they were made from, within the coaxial mirrors' bounds.
#[test]
fn the_goal_mouth_fit_finds_the_pose_through_a_calibrated_camera() {
    use omni_keeper::goal_fit::fit_goal;
    use omni_keeper::labels::point_label;
    let wrap = omni_keeper::geometry::wrap_pi;
    for name in ["camera-kalibr-equidistant", "camera-opencv-omnidir", "camera-fisheye-up"] {
        let s = scene(name).resized(320, 240).unwrap();
        let cam = s.optics(10.0).unwrap();
        let none = vec![false; 320 * 240];
        for (x, y, hd) in [(0.0, 1500.0, 90.0), (-600.0, 700.0, 30.0), (500.0, 900.0, -20.0)] {
            let pose = Pose::new(x, y, f64::to_radians(hd));
            let mask = goal_mask(&s, &cam, &pose, None);
            let fit = fit_goal(&s, &cam, &mask, &none).unwrap().unwrap_or_else(|| panic!("{name}: ({x}, {y}) no fit"));
            let mid = Vector3::new(0.0, 0.0, s.goal.height_mm / 2.0);
            let want = point_label(&s, &cam, &pose, mid).unwrap().theta_deg;
            let d = wrap((fit.centre_theta_deg - want).to_radians()).to_degrees();
            let dist = x.hypot(y);
            let dh = wrap((fit.robot[2] - hd).to_radians()).to_degrees();
            let off = (fit.robot[0] - x).hypot(fit.robot[1] - y);
            assert!(d.abs() < 2.0, "{name} ({x}, {y}): centre direction off by {d:.2}°");
            assert!(dh.abs() < 2.0 && off < 0.1 * dist, "{name} ({x}, {y}): {:?}", fit.robot);
            assert!(
                (fit.centre_distance_mm - dist).abs() < 0.1 * dist,
                "{name} ({x}, {y}): {}",
                fit.centre_distance_mm
            );
        }
    }
}
