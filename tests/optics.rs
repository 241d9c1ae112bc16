//! The traced camera of any mirror (docs/design.md §10) against closed forms
//! and by round trips: pixel → scene ray → point → pixel for every shipped
//! shape; the default hyperboloid's traced rays are eq. 1's (they pass
//! through the focus F_m along its directions); the paraboloid seen by a
//! telecentric lens is the central para-catadioptric camera; every camera
//! a mirror cannot serve is refused by name.

mod common;

use nalgebra::Vector3;
use omni_keeper::geometry::Pose;
use omni_keeper::optics::MirrorCamera;
use omni_keeper::scene::{DEFAULT_SCENE_TOML, Scene, SceneError};

fn shipped(name: &str) -> Scene {
    let path = format!("{}/assets/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Scene::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Pixel centres on a grid, those whose ray meets the mirror.
fn pixels(cam: &MirrorCamera, step: usize) -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    for j in (0..cam.height as usize).step_by(step) {
        for i in (0..cam.width as usize).step_by(step) {
            let (u, w) = (i as f64 + 0.5, j as f64 + 0.5);
            if cam.pixel_ray(u, w).is_some() {
                v.push((u, w));
            }
        }
    }
    v
}

#[test]
fn every_shape_projects_its_rays_back_to_their_pixels() {
    for name in ["spherical", "conic", "parabolic", "profile", "hyperbolic-tilted", "profile-tilted"] {
        let scene = shipped(name);
        assert!(!scene.is_eq1(), "{name} takes the traced path");
        for f in [scene.camera.zoom_min_mm, scene.camera.focal_mm, 17.0] {
            let cam = scene.mirror_camera(f).unwrap();
            let px = pixels(&cam, 11);
            assert!(px.len() > 100, "{name}: {} pixels see the mirror", px.len());
            let mut worst: f64 = 0.0;
            for &(u, v) in &px {
                let ray = cam.pixel_ray(u, v).unwrap();
                let p = ray.origin + 2500.0 * ray.dir;
                let (pu, pv) = cam.project(p).unwrap_or_else(|| panic!("{name} f {f}: ({u}, {v}) not projected"));
                // A mirror with an inflection (a turned profile) may image a
                // point twice: then the pixel found must see it too.
                let off = (pu - u).hypot(pv - v);
                if off > 1e-5 {
                    let seen = cam.pixel_ray(pu, pv).unwrap();
                    let miss = ((p - seen.origin).normalize() - seen.dir).norm();
                    assert!(
                        name.starts_with("profile") && miss < 1e-7,
                        "{name} f {f}: ({u}, {v}) back at ({pu}, {pv}), miss {miss}"
                    );
                    continue;
                }
                worst = worst.max(off);
            }
            assert!(worst < 1e-5, "{name} at f = {f} mm: round trip off by {worst} px");
        }
    }
}

#[test]
fn the_default_hyperboloid_traced_is_eq_1() {
    let scene = Scene::from_toml(DEFAULT_SCENE_TOML, "default").unwrap();
    assert!(scene.is_eq1());
    let eq1 = scene.camera_at(12.0).unwrap();
    let traced = scene.mirror.camera(&scene.camera, 12.0).unwrap();
    // F_m in the robot frame: the mirror centre plus c.
    let focus = Vector3::new(0.0, 0.0, scene.mirror.height_mm + eq1.mirror.c());
    let px = pixels(&traced, 17);
    assert!(px.len() > 300);
    for (u, v) in px {
        let ray = traced.pixel_ray(u, v).unwrap();
        let d = eq1.back_project(u, v).expect("inside the rim for both");
        // The ray's line passes through F_m, along eq. 1's direction.
        let off = (ray.origin - focus).cross(&ray.dir).norm();
        assert!(off < 1e-9, "({u}, {v}): the reflected ray misses F_m by {off} mm");
        assert!((ray.dir - d).norm() < 1e-12, "({u}, {v}): {:?} against eq. 1's {d:?}", ray.dir);
        // And the forward maps agree.
        let p = ray.origin + 3000.0 * ray.dir;
        let q = eq1.project_world(&Pose::new(0.0, 0.0, 0.0), p).unwrap();
        let (pu, pv) = traced.project(p).unwrap();
        assert!((q.u - pu).abs() < 1e-6 && (q.v - pv).abs() < 1e-6, "({u}, {v}): {pu}, {pv} against {q:?}");
    }
}

#[test]
fn the_paraboloid_with_a_telecentric_lens_is_central() {
    let scene = shipped("parabolic");
    let (h, zf) = (scene.mirror.param_mm.unwrap(), scene.mirror.focus_height_mm.unwrap());
    let k = scene.camera.telecentric_magnification_per_mm.unwrap();
    let cam = scene.mirror_camera(10.0).unwrap();
    let focus = Vector3::new(0.0, 0.0, zf);
    let (cx, cy) = cam.centre();
    for (u, v) in pixels(&cam, 13) {
        let ray = cam.pixel_ray(u, v).unwrap();
        let off = (ray.origin - focus).cross(&ray.dir).norm();
        assert!(off < 1e-9, "({u}, {v}): the reflected ray misses the focus by {off} mm");
    }
    // Closed form: a direction of elevation α from the focus is seen at
    // mirror radius ρ = h (tan α + sec α), image radius f k ρ.
    for alpha_deg in [-70.0f64, -30.0, -5.0, 0.0, 8.0] {
        let a = alpha_deg.to_radians();
        let rho = h * (a.tan() + 1.0 / a.cos());
        let p = focus + 3000.0 * Vector3::new(a.cos() * 0.6, a.cos() * 0.8, a.sin());
        let (u, v) = cam.project(p).unwrap();
        let r_px = (u - cx).hypot(v - cy);
        let want = 10.0 * k * rho / scene.camera.pixel_pitch_mm;
        assert!((r_px - want).abs() < 1e-6, "α = {alpha_deg}°: r = {r_px} px, closed form {want}");
    }
}

fn refused(text: &str, key: &str, reason: &str) {
    match Scene::from_toml(text, "t.toml") {
        Err(SceneError::Invalid { key: k, reason: r, .. }) => {
            assert!(k == key && r.contains(reason), "`{k}`: {r}; wanted `{key}`: …{reason}…")
        }
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn a_camera_that_cannot_see_its_mirror_is_refused_by_key() {
    let conic = std::fs::read_to_string(format!("{}/assets/scenes/conic.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let sphere =
        std::fs::read_to_string(format!("{}/assets/scenes/spherical.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let with = |text: &str, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    };
    refused(&with(&conic, "half_angle_deg = 55.0", "half_angle_deg = 90.0"), "mirror.half_angle_deg", "below 90");
    refused(&with(&conic, "camera_height_mm = 211.0", "camera_height_mm = 310.0"), "mirror.camera_height_mm", "below");
    refused(&with(&sphere, "rim_radius_mm = 21.0", "rim_radius_mm = 31.0"), "mirror.rim_radius_mm", "smaller");
    refused(&with(&sphere, "radius_mm = 30.0", "half_angle_deg = 30.0"), "mirror.half_angle_deg", "shape conic");
    refused(&with(&sphere, "camera_height_mm = 160.0", "#"), "mirror.camera_height_mm", "needs");
    refused(&with(&sphere, "radius_mm = 30.0", "#"), "mirror.radius_mm", "needs it");
    refused(
        &with(&sphere, "camera_height_mm = 160.0", "camera_height_mm = 160.0\na2_mm2 = 100.0"),
        "mirror.a2_mm2",
        "hyperbolic",
    );
    refused(
        &with(&sphere, "camera_height_mm = 160.0", "camera_height_mm = 160.0\ntilt_deg = [0.0, 40.0]"),
        "mirror.tilt_deg",
        "under 30",
    );
    let para = std::fs::read_to_string(format!("{}/assets/scenes/parabolic.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    refused(
        &with(&para, "telecentric_magnification_per_mm = 0.0049", "#"),
        "camera.telecentric_magnification_per_mm",
        "needs it",
    );
    // A cone so flat that the field images onto a sliver.
    let far = with(&conic, "apex_height_mm = 300.0", "apex_height_mm = 90000.0");
    refused(&far, "mirror.apex_height_mm", "next to no field");
}

#[test]
fn stages_that_rest_on_eq_1_refuse_other_cameras_by_name() {
    let scene = shipped("spherical");
    let e = scene.camera_at(10.0).unwrap_err().to_string();
    assert!(e.contains("rests on eq. 1") && e.contains("a spherical mirror"), "{e}");
    let e = omni_keeper::oracle::Oracle::new(&scene).unwrap_err().to_string();
    assert!(e.contains("closed-form oracle") && e.contains("oracle-mask and image"), "{e}");
    // An environment asked for the oracle takes the masks, the same features.
    use omni_keeper::env::{ObsMode, VecEnv};
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(4);
    let small = scene.resized(80, 60).unwrap();
    let mut a = VecEnv::new(None, &small, ObsMode::Oracle, true, 1).unwrap();
    let mut b = VecEnv::new(None, &small, ObsMode::OracleMask, true, 1).unwrap();
    a.reset(0, &mut rng.clone()).unwrap();
    b.reset(0, &mut rng).unwrap();
    assert_eq!(a.observe().unwrap()[0], b.observe().unwrap()[0]);
    // The tiles cues read any mirror, a tilted one included.
    assert!(omni_keeper::learn::new_learner(omni_keeper::learn::LearnerKind::Tiles, 1, &scene).is_ok());
    let tilted = shipped("hyperbolic-tilted");
    assert!(omni_keeper::learn::new_learner(omni_keeper::learn::LearnerKind::Tiles, 1, &tilted).is_ok());
    let e = tilted.camera_at(10.0).unwrap_err().to_string();
    assert!(e.contains("offset or tilted"), "{e}");
}

#[test]
fn the_tiles_cues_read_ground_distances_through_every_coaxial_mirror() {
    use omni_keeper::learn::tiles::cues::CueReader;
    for name in ["spherical", "conic", "parabolic", "profile"] {
        let scene = shipped(name).resized(160, 120).unwrap();
        let cues = CueReader::new(&scene).unwrap();
        let z = scene.ball.radius_mm;
        let mut checked = 0;
        for f in [scene.camera.focal_mm, 2.0 * scene.camera.focal_mm] {
            let cam = scene.mirror_camera(f).unwrap();
            let (cx, cy) = cam.centre();
            for d in [400.0, 900.0, 1500.0, 2500.0, 3500.0] {
                // A ball centre straight ahead: seen at what radius, read back at what distance.
                let Some((u, v)) = cam.project(Vector3::new(d, 0.0, z)) else { continue };
                let r = (u - cx).hypot(v - cy);
                let read = cues.ground_distance(r, f, z);
                assert!((read - d).abs() < 0.002 * d, "{name} f {f}: {d} mm read as {read} mm (r = {r:.2} px)");
                checked += 1;
            }
        }
        assert!(checked >= 4, "{name}: {checked} distances in view");
    }
}

#[test]
fn the_tiles_cues_read_floor_positions_through_a_misaligned_mirror() {
    use omni_keeper::geometry::{image_polar, wrap_pi};
    use omni_keeper::learn::tiles::cues::CueReader;
    let scene = shipped("hyperbolic-tilted").resized(160, 120).unwrap();
    let cues = CueReader::new(&scene).unwrap();
    let (mut checked, mut skew, mut worst_d, mut worst_b): (usize, f64, f64, f64) = (0, 0.0, 0.0, 0.0);
    for f in [scene.camera.focal_mm, 2.0 * scene.camera.focal_mm] {
        let cam = scene.mirror_camera(f).unwrap();
        let (cx, cy) = cam.centre();
        for k in 0..16 {
            let psi = wrap_pi(k as f64 * std::f64::consts::TAU / 16.0);
            for d in [400.0, 900.0, 1500.0, 2500.0, 3500.0] {
                // Ball centres and floor points: the pixel the forward map sees
                // each at, read back as a floor position.
                for z in [scene.ball.radius_mm, 0.0] {
                    let Some((u, v)) = cam.project(Vector3::new(d * psi.cos(), d * psi.sin(), z)) else { continue };
                    let (r, theta) = image_polar(u - cx, v - cy);
                    let s = cues.sighting(r, theta, f, z);
                    let (dd, db) = ((s.distance_mm - d) / d, wrap_pi(s.bearing_rad - psi));
                    assert!(dd.abs() < 1e-6, "f {f}, ψ {psi:.3}, z {z}: {d} mm read as {} mm", s.distance_mm);
                    assert!(db.abs() < 1e-6, "f {f}, ψ {psi:.3}, z {z}: bearing off by {db:e} rad");
                    (worst_d, worst_b) = (worst_d.max(dd.abs()), worst_b.max(db.abs()));
                    skew = skew.max(wrap_pi(theta - psi).abs());
                    checked += 1;
                }
            }
        }
    }
    eprintln!(
        "{checked} points; worst distance {worst_d:.1e} (relative), bearing {worst_b:.1e} rad; image angle vs bearing up to {:.2}°",
        skew.to_degrees()
    );
    assert!(checked >= 200, "{checked} points in view");
    // The image angle alone would be off: the test sees the misalignment.
    assert!(skew.to_degrees() > 0.5, "image angles within {:.2}° of the bearings", skew.to_degrees());
}

#[test]
fn a_dataset_of_every_camera_has_labels_and_a_calibration_where_one_is_exact() {
    if common::gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for (name, calib) in [("spherical", false), ("parabolic", true)] {
        let scene = format!("{}/assets/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let out = dir.path().join(name);
        let o = common::omnikeeper(&[
            "dataset",
            "--scene",
            &scene,
            "--n",
            "2",
            "--size",
            "80x60",
            "--spp",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(out.join("frame_000001_calib.yaml").exists(), calib, "{name}");
        let index = std::fs::read_to_string(out.join("index.csv")).unwrap();
        let last = index.lines().nth(1).unwrap().rsplit(',').next().unwrap().to_string();
        assert_eq!(last.is_empty(), !calib, "{name}: {index}");
        let labels: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("frame_000000.json")).unwrap()).unwrap();
        assert!(labels["ball"]["r_px"].as_f64().unwrap() > 0.0, "{name}: {labels}");
        assert_eq!(labels["files"].as_array().unwrap().len(), if calib { 3 } else { 2 });
    }
}

#[test]
fn the_goal_mouth_fit_finds_the_pose_through_every_mirror() {
    let Some(ctx) = common::gpu() else { return };
    use omni_keeper::goal_fit::perceive_image;
    use omni_keeper::render::{FrameSpec, Renderer};
    let pose = Pose::new(300.0, 900.0, 100f64.to_radians());
    for name in ["spherical", "conic", "parabolic"] {
        let scene = shipped(name);
        let f = scene.camera.focal_mm;
        let spec = FrameSpec { pose, ball: [600.0, 1800.0], focal_mm: f, noise_seed: 0 };
        let frame = Renderer::new(&ctx, &scene).unwrap().render_one(&spec).unwrap();
        let p = perceive_image(&scene, (&frame.rgb).into(), None, Some(f), None).unwrap();
        let fit = p.goal_fit.unwrap_or_else(|| panic!("{name}: no fit"));
        let [x, y, heading] = fit.robot;
        let off = (x - pose.x).hypot(y - pose.y);
        assert!(off < 60.0 && (heading - 100.0).abs() < 2.5, "{name}: fit {:?}, off by {off:.0} mm", fit.robot);
        // The mouth's centre, 948.7 mm away.
        let want = pose.x.hypot(pose.y);
        assert!((fit.centre_distance_mm - want).abs() < 0.02 * want, "{name}: {} mm", fit.centre_distance_mm);
    }
    // The misaligned mirrors: the posts' bearings from their pixels' rays.
    for name in ["hyperbolic-tilted", "profile-tilted"] {
        let tilted = shipped(name).resized(320, 240).unwrap();
        let f = tilted.camera.focal_mm;
        let frame = Renderer::new(&ctx, &tilted)
            .unwrap()
            .render_one(&FrameSpec { pose, ball: [600.0, 1800.0], focal_mm: f, noise_seed: 0 })
            .unwrap();
        let p = perceive_image(&tilted, (&frame.rgb).into(), None, Some(f), None).unwrap();
        let fit = p.goal_fit.unwrap_or_else(|| panic!("{name}: no fit"));
        let [x, y, heading] = fit.robot;
        let off = (x - pose.x).hypot(y - pose.y);
        eprintln!("{name}: fit {:?}, off by {off:.0} mm", fit.robot);
        assert!(off < 60.0 && (heading - 100.0).abs() < 2.5, "{name}: fit {:?}, off by {off:.0} mm", fit.robot);
    }
}

#[test]
fn the_central_fit_recovers_a_central_camera_and_measures_a_non_central_one() {
    use omni_keeper::calib::{MeiModel, fit_central};
    // The default hyperboloid, traced: the fit must find F_m and eq. 1's unified model.
    let scene = Scene::from_toml(DEFAULT_SCENE_TOML, "default").unwrap();
    let traced = scene.mirror.camera(&scene.camera, 10.0).unwrap();
    let fit = fit_central(&traced).unwrap();
    let exact = MeiModel::from_camera(&scene.camera_at(10.0).unwrap());
    let focus = scene.mirror.height_mm + (scene.mirror.a2_mm2 + scene.mirror.b2_mm2).sqrt();
    assert!((fit.viewpoint_height_mm - focus).abs() < 0.05, "{fit:?} against F_m at {focus} mm");
    assert!((fit.xi - exact.xi).abs() < 1e-4 && (fit.gamma_px - exact.fx).abs() < 1e-2, "{fit:?} against {exact:?}");
    assert!(fit.max_px < 1e-3, "{fit:?}");
    // The paraboloid under its telecentric lens: ξ = 1 at its focus.
    let para = shipped("parabolic");
    let fit = fit_central(&para.mirror_camera(10.0).unwrap()).unwrap();
    assert!((fit.viewpoint_height_mm - para.mirror.focus_height_mm.unwrap()).abs() < 0.05, "{fit:?}");
    assert!((fit.xi - 1.0).abs() < 1e-4 && fit.max_px < 1e-3, "{fit:?}");
    // The sphere has no single viewpoint: a residual, reported.
    let fit = fit_central(&shipped("spherical").mirror_camera(8.5).unwrap()).unwrap();
    assert!(fit.rms_px > 1e-3 && fit.rms_px < 5.0 && fit.points > 200, "{fit:?}");
}

#[test]
fn the_central_fit_of_a_misaligned_mirror_fits_its_principal_point() {
    use omni_keeper::calib::{CalibFormat, write_calibration};
    let scene = shipped("hyperbolic-tilted");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tilted.yaml");
    let report = write_calibration(&scene, 10.0, CalibFormat::OpenCv, &out, false).unwrap();
    let fit = report.central_fit.expect("a best central fit");
    eprintln!("{fit:?}");
    assert!(fit.principal_fitted && fit.points > 500, "{fit:?}");
    // A few px against the 124 px horizon radius (the sphere's bound above).
    assert!(fit.rms_px > 1e-3 && fit.rms_px < 5.0 && fit.max_px < 10.0, "{fit:?}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains(&format!("RMS {:.3} px", fit.rms_px)) && text.contains("cx, cy fitted"), "{text}");
    // The principal point moves with the mirror's image: the centroid of the
    // pixels that see the mirror, against the image centre.
    let cam = scene.mirror_camera(10.0).unwrap();
    let (cx, cy) = cam.centre();
    let px = pixels(&cam, 1);
    let (su, sv) = px.iter().fold((0.0, 0.0), |(a, b), &(u, v)| (a + u - cx, b + v - cy));
    let shift = (su / px.len() as f64, sv / px.len() as f64);
    let moved = (fit.principal_px.0 - cx, fit.principal_px.1 - cy);
    eprintln!("mirror image moved {shift:?} px, principal point {moved:?} px");
    let cos = (shift.0 * moved.0 + shift.1 * moved.1) / (shift.0.hypot(shift.1) * moved.0.hypot(moved.1));
    assert!(shift.0.hypot(shift.1) > 1.0 && moved.0.hypot(moved.1) > 1.0 && cos > 0.9, "{shift:?} vs {moved:?}");
    // The file holds that principal point (integer-centre convention).
    let (fu, fv) = omni_keeper::calib::spec_to_file_px(fit.principal_px.0, fit.principal_px.1);
    let mei = report.mei.expect("a mirror camera's unified model");
    assert!((mei.cx - fu).abs() < 1e-12 && (mei.cy - fv).abs() < 1e-12, "{mei:?}");
}

#[test]
fn a_profile_sampled_from_a_sphere_traces_as_the_sphere() {
    // The shipped sphere, and the same mirror as 43 points of its profile.
    let sphere = shipped("spherical");
    let (r, zc) = (sphere.mirror.radius_mm.unwrap(), sphere.mirror.centre_height_mm.unwrap());
    let points: Vec<String> = (0..=42)
        .map(|k| {
            let rho = 21.0 * k as f64 / 42.0;
            format!("[{rho}, {}]", zc - (r * r - rho * rho).sqrt())
        })
        .collect();
    let text = std::fs::read_to_string(format!("{}/assets/scenes/spherical.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let text = text
        .replace("shape = \"spherical\"", &format!("shape = \"profile\"\nprofile_mm = [{}]", points.join(", ")))
        .lines()
        .filter(|l| !l.starts_with("radius_mm") && !l.starts_with("centre_height_mm"))
        .collect::<Vec<_>>()
        .join("\n");
    let turned = Scene::from_toml(&text, "profile of the sphere").unwrap();
    let (a, b) = (sphere.mirror_camera(8.5).unwrap(), turned.mirror_camera(8.5).unwrap());
    let mut worst: f64 = 0.0;
    for (u, v) in pixels(&a, 9) {
        let (Some(p), Some(q)) = (a.pixel_ray(u, v), b.pixel_ray(u, v)) else { continue };
        worst = worst.max((p.dir - q.dir).norm()).max((p.origin - q.origin).norm() / 10.0);
    }
    // Fritsch–Butland slopes are second order: 43 points give 0.14° here.
    assert!(worst < 4e-3, "profile of the sphere against the sphere: {worst}");
    // A profile that is not single-valued is refused by name.
    let bad = text.replacen("[0.5, ", "[0.0, ", 1);
    refused(&bad, "mirror.profile_mm", "single-valued");
}

/// The misaligned profile's grid path (hit points from a grid, the
/// reflection where the shader makes it) against the f64 tracer, over the
/// zoom range: rays wherever the tracer has them but within a cell of the rim.
#[test]
fn the_misaligned_profiles_ray_grid_gives_its_traced_rays() {
    use omni_keeper::render::RayGrid;
    let scene = shipped("profile-tilted");
    let c = &scene.camera;
    let grid = RayGrid::of_mirror(&scene.mirror_camera(c.focal_mm).unwrap(), c.zoom_min_mm);
    let (mut worst_dir, mut worst_origin, mut n): (f64, f64, usize) = (0.0, 0.0, 0);
    for f in [c.zoom_min_mm, c.focal_mm, 17.3, c.zoom_max_mm] {
        let cam = scene.mirror_camera(f).unwrap();
        let (cx, cy) = cam.centre();
        let cell = 2.0 * grid.q_max / (grid.n - 1) as f64 * f / cam.pitch;
        for j in (0..cam.height).step_by(7) {
            for i in (0..cam.width).step_by(7) {
                let (u, v) = (i as f64 + 0.37, j as f64 + 0.81);
                let q = ((u - cx) * cam.pitch / f, (cy - v) * cam.pitch / f);
                let (exact, got) = (cam.pixel_ray(u, v), grid.mirror_ray(&cam, q.0, q.1));
                let near_rim = [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                    .iter()
                    .any(|(a, b)| cam.pixel_ray(u + a * cell, v + b * cell).is_none());
                match (exact, got) {
                    (Some(e), Some(g)) => {
                        worst_dir = worst_dir.max((g.dir - e.dir).norm());
                        worst_origin = worst_origin.max((g.origin - e.origin).norm());
                        n += 1;
                    }
                    (None, None) => {}
                    _ => assert!(near_rim, "f {f}: ({u}, {v}) tracer {exact:?}, grid {got:?}"),
                }
            }
        }
    }
    eprintln!("profile-tilted: grid path off by {worst_dir:.2e} rad, {worst_origin:.2e} mm at most ({n} rays)");
    assert!(
        n > 5000 && worst_dir < 1e-4 && worst_origin < 1e-3,
        "{worst_dir:.2e} rad, {worst_origin:.2e} mm, {n} rays"
    );
}

/// The renderer's ball and goal ids through every traced mirror against the
/// labels' masks, which trace the f64 camera.
#[test]
fn the_rendered_ids_of_every_traced_mirror_are_its_rays() {
    let Some(ctx) = common::gpu() else { return };
    for name in ["spherical", "conic", "parabolic", "profile", "hyperbolic-tilted", "profile-tilted"] {
        let s = shipped(name).resized(320, 240).unwrap();
        let (f0, zoom) = (s.camera.focal_mm, s.camera.zoom_min_mm..=s.camera.zoom_max_mm);
        let at = |k: f64| (k * f0).clamp(*zoom.start(), *zoom.end());
        let cases = [
            (Pose::new(0.0, 700.0, 1.2), [300.0, 1800.0], at(1.0)),
            (Pose::new(-400.0, 500.0, 2.0), [-900.0, 1000.0], at(0.8)),
            (Pose::new(600.0, 900.0, -0.4), [900.0, 600.0], at(1.6)),
        ];
        common::ids_match_labels(&ctx, name, &s, &cases);
    }
}
