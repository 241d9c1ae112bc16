//! The zoom servo closed on rendered frames (docs/design.md §6): settling on a static
//! ball, tracking a ball rolling at the robot, finding a lost ball, and the
//! `omnikeeper servo` command. GPU tests skip without an adapter.
//!
//! Frames are 640 × 480 (the default sensor, so the scene's 120 px target
//! and every pixel tolerance are in its own pixels) at 1 sample per pixel,
//! cheap enough on a software renderer. One sample per pixel makes the blob the
//! set of pixels whose centre ray hits the ball, i.e. the analytic mask.

mod common;

use std::process::Command;

use nalgebra::Vector3;
use omni_keeper::app::servo::{ServoRow, ball_path, servo_loop};
use omni_keeper::camera::AttentionCamera;
use omni_keeper::geometry::Pose;
use omni_keeper::labels::{ball_mask, mask_stats};
use omni_keeper::render::Renderer;
use omni_keeper::scene::{DEFAULT_SCENE_TOML, Scene};

fn scene_1spp() -> Scene {
    let mut s = Scene::default();
    s.camera.supersampling = 1;
    s
}

/// First frame from which every later frame sees the ball within `tol` px
/// of `target`.
fn settled_from(rows: &[ServoRow], tol: f64) -> Option<usize> {
    let ok = |r: &ServoRow| r.r_px.is_some_and(|v| (v - r.r_target_px).abs() <= tol);
    let k = rows.iter().rposition(|r| !ok(r)).map_or(0, |k| k + 1);
    (k < rows.len()).then_some(k)
}

/// docs/design.md §3: the focal length that puts the image of the ball's centre at
/// `r_px`, from its elevation seen from the mirror focus.
fn focal_for_centre(scene: &Scene, dist: f64, r_px: f64) -> f64 {
    let cam = scene.camera_at(scene.camera.focal_mm).unwrap();
    let c = scene.mirror().c();
    let alpha = (scene.ball.radius_mm - scene.mirror.height_mm - c).atan2(dist);
    cam.focal_for_radius(alpha, r_px)
}

/// docs/design.md §6: the focal length that puts the centroid of the analytic mask
/// at `r_px`, by bisection (the centroid radius grows with f) between the
/// shortest focal length and 1.5× the centre's (where the ball is still
/// inside the frame, and its centroid beyond `r_px`).
fn focal_for_mask_centroid(scene: &Scene, pose: &Pose, ball: [f64; 2], r_px: f64) -> f64 {
    let (w, h) = (scene.camera.width_px, scene.camera.height_px);
    let r_at = |f: f64| {
        let cam = scene.camera_at(f).unwrap();
        mask_stats(&ball_mask(scene, &cam, pose, ball), w, h).centroid_r_px
    };
    let dist = pose.ground_distance(nalgebra::Vector2::new(ball[0], ball[1]));
    let (mut lo, mut hi) = (scene.camera.zoom_min_mm, 1.5 * focal_for_centre(scene, dist, r_px));
    assert!(r_at(lo) < r_px && r_at(hi) > r_px, "no bracket [{lo}, {hi}] mm");
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if r_at(mid) < r_px {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn static_ball_settles_at_the_analytic_focal_length() {
    let Some(ctx) = common::gpu() else { return };
    let t0 = std::time::Instant::now();
    let scene = scene_1spp();
    let rd = scene.servo.target_radius_px;
    let mut renderer = Renderer::new(&ctx, &scene).unwrap();
    // Robot at the left touch line looking along +x; ball straight ahead.
    let pose = Pose::new(-2000.0, 2000.0, 0.0);
    let mut report = vec![];
    for (dist, table) in [(300.0, 17.4), (1000.0, 11.6), (2000.0, 10.6), (4000.0, 10.1)] {
        let ball = [pose.x + dist, pose.y];
        let mut cam = AttentionCamera::new(&scene, true).unwrap();
        assert_eq!(cam.focal(), 10.0);
        let rows = servo_loop(&mut renderer, &mut cam, &pose, &vec![ball; 40], 0, |_, _| Ok(())).unwrap();
        let k = settled_from(&rows, 2.0).unwrap_or_else(|| panic!("{dist} mm: never settled: {rows:?}"));
        let f_settled = rows[35..].iter().map(|r| r.focal_mm).sum::<f64>() / 5.0;
        let centre_ref = focal_for_centre(&scene, dist, rd);
        let mask_ref = focal_for_mask_centroid(&scene, &pose, ball, rd);
        // docs/design.md §6: the reference is the centre's f (the docs/design.md §3 table), except
        // for the ball touching the robot, where the body hides its lower
        // part and the reference is the f that puts the mask's centroid at r_d.
        let reference = if dist <= scene.robot.radius_mm + scene.ball.radius_mm + 1e-6 { mask_ref } else { centre_ref };
        let err = (f_settled - reference) / reference;
        report.push(format!(
            "{dist:>5} mm: settled from frame {k:>2}, f = {f_settled:.3} mm; centre ref {centre_ref:.3} (§3 table {table}), \
             mask-centroid ref {mask_ref:.3}; error {:+.2} %",
            100.0 * err
        ));
        // The analytic value agrees with the docs/design.md §3 table to its printed digit.
        assert!((centre_ref - table).abs() < 0.05, "{dist}: {centre_ref} vs table {table}");
        // Within 30 frames, to 2 px: from f = 10 mm the rate limit (1.5
        // mm/frame) needs ≤ 5 frames to reach 17.4 mm, then the error shrinks
        // by 1 − K g ≤ 0.5 per frame.
        assert!(k <= 30, "{dist} mm: settled only from frame {k}");
        // 3 %: the blob centroid is not the image of the centre (docs/design.md §5,
        // ≤ 1.4 px of 120 at 500 mm, ~1.2 %); against the mask centroid
        // (what 1 spp renders) it is tighter still.
        assert!(err.abs() <= 0.03, "{}", report.last().unwrap());
        assert!(((f_settled - mask_ref) / mask_ref).abs() <= 0.01, "{}", report.last().unwrap());
    }
    eprintln!("{}\n({:.1} s)", report.join("\n"), t0.elapsed().as_secs_f64());
}

#[test]
fn rolling_ball_is_tracked_with_a_rising_focal_length() {
    let Some(ctx) = common::gpu() else { return };
    let t0 = std::time::Instant::now();
    let scene = scene_1spp();
    let mut renderer = Renderer::new(&ctx, &scene).unwrap();
    let pose = Pose::new(0.0, 500.0, 90f64.to_radians());
    // From 3 m straight at the robot at 600 mm/s: 20 mm per frame, contact
    // (300 mm) after 135 frames; then 15 frames at rest against the body.
    let path = ball_path(&scene, &pose, [0.0, 3500.0], [0.0, -600.0], 150);
    let rolling = path.windows(2).position(|w| w[0] == w[1]).unwrap();
    assert_eq!(rolling, 135);
    let mut cam = AttentionCamera::new(&scene, true).unwrap();
    let rows = servo_loop(&mut renderer, &mut cam, &pose, &path, 0, |_, _| Ok(())).unwrap();
    assert!(rows.iter().all(|r| r.visible));
    let k0 = rows.iter().position(|r| (r.r_px.unwrap() - r.r_target_px).abs() <= 2.0).unwrap();
    let (k_max, e_max) = rows[k0..=rolling]
        .iter()
        .map(|r| (r.frame, (r.r_px.unwrap() - r.r_target_px).abs()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    // The worst dip below / above the previous focal length while rolling.
    let worst_dip = rows[k0..=rolling].windows(2).map(|w| w[0].focal_mm - w[1].focal_mm).fold(f64::MIN, f64::max);
    eprintln!(
        "rolling: within 2 px from frame {k0}; max |r − r_d| after that {e_max:.2} px at frame {k_max} ({:.0} mm); \
         f {:.2} → {:.2} mm; largest frame-to-frame decrease of f {worst_dip:.4} mm; at rest: f = {:.3} mm, \
         |r − r_d| = {:.2} px ({:.1} s)",
        rows[k_max as usize].ball_distance_mm,
        rows[k0].focal_mm,
        rows[rolling].focal_mm,
        rows[149].focal_mm,
        (rows[149].r_px.unwrap() - rows[149].r_target_px).abs(),
        t0.elapsed().as_secs_f64()
    );
    assert!(k0 <= 5, "{k0}");
    // Bound: a proportional loop lags a ramp: with the ball's image radius
    // falling by δ px per frame at fixed f, the error settles near δ / (K g).
    // δ grows as the ball nears (20 mm/frame is ~3 px/frame at 450 mm, f ≈ 14
    // mm), and in the last ~150 mm the body hides the ball's lower part,
    // pushing the centroid outwards again. Measured 3.3 px (at ~440 mm);
    // the bound is 4 px.
    assert!(e_max <= 4.0, "max radius error {e_max:.2} px at frame {k_max}");
    // f rises monotonically as the ball approaches. The only decreases
    // allowed are the servo answering the centroid's pixel jitter: at 1
    // sample per pixel the centroid moves by a few tenths of a px as the
    // outline crosses pixel centres, and each px of error is K = 0.06 mm
    // of f, so 0.5 px · K = 0.03 mm.
    let k_gain = scene.servo.gain_mm_per_px;
    assert!(worst_dip <= 0.5 * k_gain, "f fell by {worst_dip:.4} mm between frames");
    // And over every 10 frames it strictly rises.
    for w in rows[k0..=rolling].windows(10) {
        assert!(w[9].focal_mm > w[0].focal_mm, "f not rising over frames {}..{}", w[0].frame, w[9].frame);
    }
    assert!(rows[rolling].focal_mm - rows[k0].focal_mm > 4.0);
    // At rest against the body it settles again, at the mask-centroid f.
    let f_ref = focal_for_mask_centroid(&scene, &pose, path[149], scene.servo.target_radius_px);
    assert!((rows[149].r_px.unwrap() - rows[149].r_target_px).abs() <= 2.0);
    assert!(((rows[149].focal_mm - f_ref) / f_ref).abs() <= 0.03, "{} vs {f_ref}", rows[149].focal_mm);
}

#[test]
fn lost_ball_is_found_by_zooming_out_and_resettled() {
    let Some(ctx) = common::gpu() else { return };
    let t0 = std::time::Instant::now();
    let scene = scene_1spp();
    let mut renderer = Renderer::new(&ctx, &scene).unwrap();
    let pose = Pose::new(0.0, 500.0, 90f64.to_radians());
    // 3 m straight ahead, starting at the longest focal length: out of frame.
    let ball = [0.0, 3500.0];
    let mut cam = AttentionCamera::new(&scene, true).unwrap();
    cam.reset(scene.camera.zoom_max_mm);
    let rows = servo_loop(&mut renderer, &mut cam, &pose, &[ball; 40], 0, |_, _| Ok(())).unwrap();
    let seen = rows.iter().position(|r| r.visible).expect("ball never found");
    // Prediction from the rate limit: while searching, frame k is rendered
    // at f_k = 40 − 1.5 k mm; the ball is seen on the first frame whose
    // analytic mask holds at least min_area_px pixels.
    let (w, h) = (scene.camera.width_px, scene.camera.height_px);
    let rate = scene.servo.rate_limit_mm_per_frame;
    let predicted = (0..)
        .find(|&k| {
            let f = (scene.camera.zoom_max_mm - rate * k as f64).max(scene.camera.zoom_min_mm);
            let cam = scene.camera_at(f).unwrap();
            mask_stats(&ball_mask(&scene, &cam, &pose, ball), w, h).area_px >= scene.perception.min_area_px
        })
        .unwrap();
    for r in &rows[..seen] {
        let f = scene.camera.zoom_max_mm - rate * r.frame as f64;
        assert!((r.focal_mm - f).abs() < 1e-9, "frame {}: searching at {} mm, expected {f}", r.frame, r.focal_mm);
    }
    let resettled = settled_from(&rows, 2.0).expect("never re-settled");
    let f_ref = focal_for_centre(&scene, 3000.0, scene.servo.target_radius_px);
    eprintln!(
        "lost ball: seen at frame {seen} (predicted {predicted}) at f = {:.1} mm; within 2 px from frame {resettled} \
         ({} frames after being seen); f = {:.3} mm vs analytic {f_ref:.3} ({:.1} s)",
        rows[seen].focal_mm,
        resettled - seen,
        rows[39].focal_mm,
        t0.elapsed().as_secs_f64()
    );
    // Seen on the predicted frame (13: f = 20.5 mm, when the ball's inner
    // edge enters the top of the frame); ±1 frame for the blob's outline.
    assert!(seen.abs_diff(predicted) <= 1, "seen at {seen}, predicted {predicted}");
    // Re-settled: the seen ball is near the frame edge (r ≈ 2 r_d), so the
    // servo zooms out at the rate limit to ~10.3 mm ((20.5 − 10.3) / 1.5 ≈ 7
    // frames), then converges by ≥ 2× per frame: 15 frames after being seen.
    assert!(resettled - seen <= 15, "re-settled {} frames after being seen", resettled - seen);
    assert!(((rows[39].focal_mm - f_ref) / f_ref).abs() <= 0.03);
}

/// The default scene file with the servo gain replaced.
fn scene_with_gain(gain: f64) -> String {
    let old = "gain_mm_per_px = 0.06";
    assert!(DEFAULT_SCENE_TOML.contains(old));
    DEFAULT_SCENE_TOML.replace(old, &format!("gain_mm_per_px = {gain}"))
}

/// Needs no GPU: the settings are checked before an adapter is looked for.
#[test]
fn cli_rejects_an_unstable_gain_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("unstable.toml");
    // g_max = 12.47 px/mm, so K = 0.2 gives K g_max = 2.49 ≥ 2.
    std::fs::write(&bad, scene_with_gain(0.2)).unwrap();
    let out_dir = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["servo", "--robot", "0,500,90", "--ball", "0,1500", "--scene"])
        .arg(&bad)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("servo.gain_mm_per_px") && err.contains("unstable") && err.contains("K <"), "{err}");
    assert!(!out_dir.exists(), "nothing may be written");
    // The whole scene is checked on load: with attention off, where the gain
    // is not used, the same scene is refused with the same message.
    let args = omni_keeper::app::ServoArgs {
        scene: Some(bad),
        robot: (0.0, 500.0, 90f64.to_radians()),
        ball: [0.0, 1500.0],
        ball_velocity: [0.0, 0.0],
        frames: 1,
        camera: Default::default(),
        seed: 0,
        focal: None,
        attention: omni_keeper::servo::Attention::Off,
        no_frames: true,
        out: out_dir,
        force: false,
    };
    let e = args.setup().unwrap_err().to_string();
    assert!(e.contains("servo.gain_mm_per_px") && e.contains("unstable"), "{e}");
}

#[test]
fn cli_writes_frames_csv_and_plot() {
    let Some(_ctx) = common::gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    // 160 × 120: the target radius becomes 120 · 160/640 = 30 px.
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["servo", "--robot", "0,500,90", "--ball", "0,1500", "--ball-velocity", "0,-300"])
        .args(["--frames", "12", "--size", "160x120", "--spp", "1", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let frames: Vec<_> = (0..12).map(|k| out_dir.join(format!("frame_{k:04}.png"))).collect();
    for f in &frames {
        let img = image::open(f).unwrap();
        assert_eq!((img.width(), img.height()), (160, 120));
    }
    let csv = std::fs::read_to_string(out_dir.join("servo.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "frame,t_s,focal_mm,r_px,r_target_px,ball_distance_mm,visible");
    assert_eq!(lines.len(), 13);
    let cols: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    assert_eq!(cols[0][2], "10.0000");
    for (k, c) in cols.iter().enumerate() {
        assert_eq!(c[0], k.to_string());
        assert_eq!(c[4], "30.000");
        // 300 mm/s for k/30 s from 1000 mm.
        let d: f64 = c[5].parse().unwrap();
        assert!((d - (1000.0 - 10.0 * k as f64)).abs() < 0.06, "{d}");
        assert_eq!(c[6], "true");
    }
    // The ball at ~1 m needs f ≈ 11.6 mm: the servo zooms in.
    let f_last: f64 = cols[11][2].parse().unwrap();
    assert!(f_last > 11.0, "{f_last}");
    let plot = image::open(out_dir.join("servo.png")).unwrap();
    assert!(plot.width() >= 400 && plot.height() >= 400);
    let names: Vec<String> =
        std::fs::read_dir(&out_dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "temporary file left: {names:?}");
    assert_eq!(names.len(), 14);

    // Attention off: the focal length stays put.
    let fixed = dir.path().join("fixed");
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["servo", "--robot", "0,500,90", "--ball", "0,1500", "--attention", "off", "--no-frames"])
        .args(["--frames", "4", "--size", "160x120", "--spp", "1", "--out"])
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(fixed.join("servo.csv")).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.split(',').nth(2) == Some("10.0000")), "{csv}");
    assert!(!fixed.join("frame_0000.png").exists());
}

/// The ball's centre elevation used by the docs/design.md §3 reference is that of eq. 1:
/// `tan α = (Z − c) / R` with `Z` the height above the mirror centre.
#[test]
fn analytic_reference_reproduces_the_spec_table() {
    let scene = Scene::default();
    let cam = scene.camera_at(10.0).unwrap();
    for (dist, r10) in [(300.0, 69.1), (1000.0, 103.5), (2000.0, 113.6), (4000.0, 119.0)] {
        let p = cam.project_mirror(Vector3::new(dist, 0.0, scene.ball.radius_mm - scene.mirror.height_mm)).unwrap();
        assert!((p.r_px - r10).abs() < 0.05, "{dist}: {}", p.r_px);
        // r ∝ f: the f for 120 px is 10 · 120 / r10.
        let f = focal_for_centre(&scene, dist, 120.0);
        assert!((f - 10.0 * 120.0 / p.r_px).abs() < 1e-9, "{dist}: {f}");
    }
}

/// `--force` over a longer earlier run leaves one run in the folder: its
/// frames, not the earlier run's extra ones.
#[test]
fn servo_with_force_over_a_longer_run_leaves_only_its_own_frames() {
    if common::gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let servo = |frames: &str, force: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_omnikeeper"));
        c.args(["servo", "--robot", "0,500,90", "--ball", "600,1800", "--size", "160x120", "--spp", "1"]);
        c.args(["--frames", frames, "--out"]).arg(&out);
        if force {
            c.arg("--force");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    servo("6", false);
    servo("2", true);
    let mut frames: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("frame_"))
        .collect();
    frames.sort();
    assert_eq!(frames, ["frame_0000.png", "frame_0001.png"]);
}
