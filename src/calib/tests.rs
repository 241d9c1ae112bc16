use nalgebra::Vector3;

use super::*;
use crate::geometry::{Mirror, OmniCamera, Pose, Sensor};
use crate::scene::Scene;

fn camera(a2: f64, b2: f64, focal: f64) -> OmniCamera {
    OmniCamera {
        mirror: Mirror { a2, b2, height: 250.0, rim_radius: 9.0 },
        sensor: Sensor { width: 640, height: 480, pitch: 0.0075 },
        focal,
    }
}

/// Max pixel distance between the Mei model and eq. 1 over the mirror:
/// (1) a polar grid of image radii from 0.5 px to the rim, 72 azimuths, each
/// back-projected and re-projected at three ranges; (2) world points on the
/// floor and at ball-centre height (100 mm) from 150 mm to 8 m, and points
/// above the horizon up to the rim elevation, seen by a posed robot.
fn mei_max_error(cam: &OmniCamera) -> (f64, usize) {
    let mei = MeiModel::from_camera(cam);
    let mut worst: f64 = 0.0;
    let mut n = 0;
    let mut check = |p_mirror: Vector3<f64>, want: (f64, f64)| {
        let got = mei.project(mirror_to_camera(&cam.mirror, p_mirror)).expect("every mirror point has a Mei image");
        let (gu, gv) = file_to_spec_px(got.0, got.1);
        worst = worst.max((gu - want.0).hypot(gv - want.1));
        n += 1;
    };
    let rim = cam.rim_radius_px();
    let (cu, cv) = cam.sensor.centre();
    let f_m = Vector3::new(0.0, 0.0, cam.mirror.c());
    for i in 0..=200 {
        let r = 0.5 + (rim - 0.5) * (i as f64 / 200.0) * (1.0 - 1e-9);
        for j in 0..72 {
            let psi = (j as f64) * 5f64.to_radians();
            let (u, v) = (cu - r * psi.sin(), cv - r * psi.cos());
            let d = cam.back_project(u, v).expect("inside the rim");
            for t in [50.0, 1000.0, 20000.0] {
                check(f_m + d * t, (u, v));
            }
        }
    }
    let pose = Pose::new(300.0, 1200.0, 0.9);
    let focus = cam.focus_world(&pose);
    let max_el = cam.mirror.max_elevation();
    for j in 0..72 {
        let psi = (j as f64) * 5f64.to_radians() + 0.01;
        for k in 0..=100 {
            let dist = 150.0 * (8000.0f64 / 150.0).powf(k as f64 / 100.0);
            let q = Vector3::new(dist * psi.cos(), dist * psi.sin(), 0.0);
            let mut pts = vec![q, Vector3::new(q.x, q.y, 100.0)];
            // Above the horizon of F_m, up to the rim elevation.
            let el = max_el * (k as f64 / 100.0) * (1.0 - 1e-9);
            pts.push(Vector3::new(q.x, q.y, focus.z + dist * el.tan()));
            for p in pts {
                let w = pose.robot_to_world(p);
                let want = cam.project_world(&pose, w).expect("eq. 1 image");
                let pm = pose.world_to_robot(w);
                check(Vector3::new(pm.x, pm.y, pm.z - cam.mirror.height), (want.u, want.v));
            }
        }
    }
    (worst, n)
}

#[test]
fn mei_reproduces_eq1_over_the_whole_mirror() {
    for f in [6.0, 10.0, 20.0] {
        let cam = camera(233.3, 1135.7, f);
        let (err, n) = mei_max_error(&cam);
        println!("f = {f} mm: Mei vs eq. 1 max error {err:.2e} px over {n} points");
        // The model is exact; 0.01 px is the export's promise, the rest is
        // f64 rounding (observed ~1e-11 px).
        assert!(err < 0.01, "f = {f} mm: {err} px");
    }
}

#[test]
fn mei_reproduces_eq1_for_another_mirror() {
    for f in [6.0, 10.0, 20.0] {
        let cam = camera(400.0, 900.0, f);
        let (err, n) = mei_max_error(&cam);
        println!("a2 = 400, b2 = 900, f = {f} mm: max error {err:.2e} px over {n} points");
        assert!(err < 0.01, "f = {f} mm: {err} px");
    }
}

#[test]
fn mei_parameters_match_closed_forms_and_spec_numbers() {
    let cam = camera(233.3, 1135.7, 10.0);
    let m = MeiModel::from_camera(&cam);
    let e = cam.mirror.c() / cam.mirror.b();
    assert!((m.xi - 2.0 * e / (1.0 + e * e)).abs() < 1e-15);
    assert!((m.xi - 0.995652).abs() < 1e-6, "xi {}", m.xi);
    assert!((m.fx - 124.1935).abs() < 1e-3, "fx {}", m.fx);
    assert_eq!((m.cx, m.cy), (319.5, 239.5));
    // Horizon (zs = 0) at fx/xi: docs/design.md §3 says about 125 px, table 124.7.
    assert!((m.fx / m.xi - cam.horizon_radius_px()).abs() < 1e-9);
    // Straight ahead (mirror +X) is image-up; left (+Y) is image-left.
    let c = cam.mirror.c();
    let (u, v) = m.project(mirror_to_camera(&cam.mirror, Vector3::new(1000.0, 0.0, c - 500.0))).unwrap();
    assert!((u - 319.5).abs() < 1e-9 && v < 239.5, "({u}, {v})");
    let (u, v) = m.project(mirror_to_camera(&cam.mirror, Vector3::new(0.0, 1000.0, c - 500.0))).unwrap();
    assert!(u < 319.5 && (v - 239.5).abs() < 1e-9, "({u}, {v})");
}

#[test]
fn mei_unproject_inverts_project() {
    let cam = camera(233.3, 1135.7, 10.0);
    let mut models = vec![MeiModel::from_camera(&cam)];
    // Also with distortion, to exercise OpenCV's fixed-point undistortion.
    models.push(MeiModel { k1: -0.02, k2: 0.003, p1: 1e-4, p2: -2e-4, skew: 0.3, ..models[0] });
    for (m, tol) in models.into_iter().zip([1e-9, 1e-3]) {
        for &(u, v) in &[(10.0, 20.0), (319.5, 100.0), (500.0, 400.0), (330.0, 250.0)] {
            let d = m.unproject(u, v).unwrap();
            assert!((d.norm() - 1.0).abs() < 1e-12);
            let (u2, v2) = m.project(d).unwrap();
            // Distortion-free: exact up to rounding. With distortion, OpenCV's
            // 20 fixed-point steps leave ~3e-5 px at the image corner.
            assert!((u2 - u).hypot(v2 - v) < tol, "({u}, {v}) -> ({u2}, {v2})");
        }
    }
    // The mirror's back-projection agrees with Mei's unprojection.
    let m = MeiModel::from_camera(&cam);
    let (u, v) = (250.25, 180.75);
    let d_spec = cam.back_project(u, v).unwrap();
    let (uf, vf) = spec_to_file_px(u, v);
    let d_cam = m.unproject(uf, vf).unwrap();
    let d = camera_to_mirror(&cam.mirror, d_cam) - Vector3::new(0.0, 0.0, cam.mirror.c());
    assert!((d - d_spec).norm() < 1e-12, "{d} vs {d_spec}");
}

#[test]
fn ocam_fit_is_within_a_tenth_of_a_pixel() {
    for (a2, b2) in [(233.3, 1135.7), (400.0, 900.0)] {
        for f in [6.0, 10.0, 20.0] {
            let cam = camera(a2, b2, f);
            let fit = fit_ocam(&cam).unwrap();
            println!(
                "a2 {a2} b2 {b2} f {f} mm: rim {:.1} px; cam2world RMS {:.2e} max {:.2e} px; \
                 world2cam RMS {:.2e} max {:.2e} px (invpol degree {})",
                cam.rim_radius_px(),
                fit.cam2world_rms_px,
                fit.cam2world_max_px,
                fit.world2cam_rms_px,
                fit.world2cam_max_px,
                fit.model.invpol.len() - 1
            );
            // OCAM_MAX_ERROR_PX is the export's promise.
            assert!(fit.cam2world_max_px < OCAM_MAX_ERROR_PX);
            assert!(fit.world2cam_max_px < OCAM_MAX_ERROR_PX);
            assert!(fit.cam2world_rms_px <= fit.cam2world_max_px);
            assert_eq!(fit.model.pol.len(), 5);
            assert_eq!(fit.model.pol[1], 0.0);
            // Below the horizon F < 0 (a ray through the centre looks down).
            assert!(fit.model.pol[0] < 0.0);
            assert_eq!((fit.model.xc, fit.model.yc), (239.5, 319.5));

            // Independent check on a 2-D pixel grid (not the fit's samples):
            // cam2world then eq. 1, and back_project then world2cam.
            let (mut w1, mut w2): (f64, f64) = (0.0, 0.0);
            let rim = cam.rim_radius_px();
            for row in (0..480).step_by(7) {
                for col in (0..640).step_by(7) {
                    let (u, v) = file_to_spec_px(col as f64, row as f64);
                    let Some(d) = cam.back_project(u, v) else {
                        continue;
                    };
                    let [r2, c2] = fit.model.world2cam([-d.x, -d.y, d.z]);
                    w2 = w2.max((r2 - row as f64).hypot(c2 - col as f64));
                    let o = fit.model.cam2world([row as f64, col as f64]);
                    let p = ocam_to_mirror(&cam.mirror, Vector3::from(o) * 500.0);
                    let ip = cam.project_mirror(p).unwrap();
                    w1 = w1.max((ip.u - u).hypot(ip.v - v));
                    assert!(((u - 320.0).hypot(v - 240.0)) <= rim);
                }
            }
            assert!(w1 < OCAM_MAX_ERROR_PX && w2 < OCAM_MAX_ERROR_PX, "{w1} {w2}");
        }
    }
}

#[test]
fn ocam_evaluators_follow_the_c_code_on_a_published_file() {
    // The example values of OCamCalib's documentation (1024x768 fisheye);
    // expected numbers computed by hand from the C formulas.
    let m = OcamModel {
        pol: vec![-107.5233, 0.0, 2.671208e-03, -3.801683e-06, 1.290190e-08],
        invpol: vec![162.766580, 99.389923, 2.418123],
        xc: 384.990498,
        yc: 505.958777,
        c: 1.000235,
        d: -0.000102,
        e: 0.000022,
        width: 1024,
        height: 768,
    };
    let p = m.cam2world([m.xc, m.yc]);
    assert!((p[2] + 1.0).abs() < 1e-12 && p[0].abs() < 1e-12);
    // world2cam of a horizon direction lands at rho = invpol[0] from the centre.
    let q = m.world2cam([1.0, 0.0, 0.0]);
    assert!((q[0] - (m.xc + 162.766580 * m.c)).abs() < 1e-9);
    assert!((q[1] - (m.yc + 162.766580 * m.e)).abs() < 1e-9);
}

#[test]
fn ocamcalib_file_has_the_c_reader_layout_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib_results.txt");
    let rep = write_calibration(&Scene::default(), 10.0, CalibFormat::OcamCalib, &out, false).unwrap();
    let fit = rep.ocam.expect("ocamcalib reports its fit");
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // get_ocam_model: fgets a header, fscanf the data; line-based readers
    // take the data from lines 3, 7, 11, 15, 19 (1-based).
    for (i, l) in lines.iter().enumerate().take(20) {
        match i % 4 {
            0 => assert!(l.starts_with('#'), "line {}: {l}", i + 1),
            1 | 3 => assert!(l.is_empty(), "line {}: {l}", i + 1),
            _ => assert!(!l.is_empty() && !l.starts_with('#')),
        }
    }
    let row = |i: usize| -> Vec<f64> { lines[i].split_whitespace().map(|x| x.parse().unwrap()).collect() };
    let pol = row(2);
    assert_eq!(pol[0] as usize, pol.len() - 1);
    assert_eq!(&pol[1..], &fit.model.pol[..]);
    let invpol = row(6);
    assert_eq!(invpol[0] as usize, invpol.len() - 1);
    assert_eq!(&invpol[1..], &fit.model.invpol[..]);
    assert_eq!(row(10), vec![239.5, 319.5]);
    assert_eq!(row(14), vec![1.0, 0.0, 0.0]);
    assert_eq!(row(18), vec![480.0, 640.0]);
    assert!(lines[20..].iter().all(|l| l.starts_with('#')));
    assert!(text.contains("in px") && text.contains("rad"));
    println!("{text}");
}

#[test]
fn bad_focal_length_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.yml");
    for f in [4.0, 55.0, f64::NAN] {
        let err = write_calibration(&Scene::default(), f, CalibFormat::OpenCv, &out, true).unwrap_err();
        assert!(matches!(err, CalibError::Scene(crate::scene::SceneError::FocalOutOfRange { .. })), "{err}");
        if f == 55.0 {
            assert_eq!(err.to_string(), "focal length 55 mm outside zoom range [5, 40] mm");
        }
    }
    assert!(!out.exists());
}

#[test]
fn existing_output_is_kept_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calib_results.txt");
    std::fs::write(&out, "precious").unwrap();
    for format in [CalibFormat::OpenCv, CalibFormat::Kalibr, CalibFormat::OcamCalib] {
        let err = write_calibration(&Scene::default(), 10.0, format, &out, false).unwrap_err();
        assert!(matches!(err, CalibError::Io(crate::io::IoError::Exists { .. })), "{err}");
        assert!(err.to_string().contains("calib_results.txt"));
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    }
    write_calibration(&Scene::default(), 10.0, CalibFormat::Kalibr, &out, true).unwrap();
    assert!(std::fs::read_to_string(&out).unwrap().contains("cam0:"));
    // No temporary file is left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn format_names_are_distinct_and_displayed() {
    let names: Vec<&str> = CalibFormat::ALL.iter().map(|f| f.name()).collect();
    assert_eq!(names, ["opencv", "kalibr", "ocamcalib"]);
    for f in CalibFormat::ALL {
        assert_eq!(f.to_string(), f.name());
    }
}
