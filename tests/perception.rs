//! The segmenter on stored rendered frames (`tests/fixtures/`), held against
//! the analytic labels of the same frames: no GPU is needed, except by
//! `fixtures_match_a_fresh_render`, which re-renders every fixture from its
//! manifest (and rewrites them all with `OMNI_KEEPER_REGENERATE_FIXTURES=1`).
//!
//! The fixtures are 320 × 240 (the default sensor binned 2×: pitch 15 µm),
//! the noisy ones 160 × 120 (binned 4×, to keep the files small); pixel
//! tolerances are stated in 320 × 240 pixels and scale with the width.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use image::RgbImage;
use omni_keeper::geometry::{OmniCamera, Pose};
use omni_keeper::goal_fit::fit_segmented;
use omni_keeper::labels::{FrameLabels, ball_mask, frame_labels, goal_moments, mask_stats};
use omni_keeper::perception::{Features, PerceptionConfig, Segmenter, load_image, perceive_file};
use omni_keeper::scene::Scene;
use serde::{Deserialize, Serialize};

/// Set to 1 to re-render every fixture and rewrite its PNG and JSON.
const REGENERATE_VAR: &str = "OMNI_KEEPER_REGENERATE_FIXTURES";

/// How a fixture was made: the overrides of the default scene and the frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// What the frame shows.
    description: String,
    /// Image size (px), via `Scene::resized` (the sensor keeps its size).
    width_px: u32,
    height_px: u32,
    /// Supersamples per axis.
    spp: u32,
    /// Sensor noise σ (8-bit levels) and its seed.
    noise_sigma: f64,
    noise_seed: u32,
    /// Robot x, y (mm), heading (deg).
    robot: [f64; 3],
    /// Ball centre on the floor (mm).
    ball: [f64; 2],
    focal_mm: f64,
}

/// A fixture's JSON file: its manifest and the analytic labels.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FixtureFile {
    manifest: Manifest,
    labels: FrameLabels,
}

fn fixtures_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// A ball at ground distance `dist` (mm) and azimuth `az_deg` counter-clockwise
/// from the robot's heading, rounded to 0.1 mm.
fn ball_at(robot: [f64; 3], dist: f64, az_deg: f64) -> [f64; 2] {
    let a = (robot[2] + az_deg).to_radians();
    let r = |v: f64| (v * 10.0).round() / 10.0;
    [r(robot[0] + dist * a.cos()), r(robot[1] + dist * a.sin())]
}

/// The fixture set: the source of truth for regeneration; the manifests on
/// disk must equal it.
fn cases() -> Vec<(&'static str, Manifest)> {
    let m = |description: &str, robot: [f64; 3], ball: [f64; 2], focal_mm: f64| Manifest {
        description: description.to_string(),
        width_px: 320,
        height_px: 240,
        spp: 2,
        noise_sigma: 0.0,
        noise_seed: 0,
        robot,
        ball,
        focal_mm,
    };
    // Noisy frames are incompressible, so they are stored at 160 × 120 (a
    // quarter of the pixels); their pixel tolerances scale with the width.
    let noisy = |mut c: Manifest, seed: u32| {
        c.width_px = 160;
        c.height_px = 120;
        c.noise_sigma = 10.0;
        c.noise_seed = seed;
        c.description += ", sensor noise σ = 10, 160 × 120";
        c
    };
    let near_r = [0.0, 1500.0, 90.0];
    let near = m("ball near (500 mm, 30° left of ahead), f = 10 mm", near_r, ball_at(near_r, 500.0, 30.0), 10.0);
    let far_r = [0.0, 500.0, 90.0];
    let far = m("ball far (3200 mm, 20° right of ahead), goal near behind", far_r, ball_at(far_r, 3200.0, -20.0), 10.0);
    let touch_r = [0.0, 1500.0, 90.0];
    let touch = m(
        "ball touching the robot (300 mm, 45° left): its lower part hidden by the body",
        touch_r,
        ball_at(touch_r, 300.1, 45.0),
        10.0,
    );
    let absent_r = [0.0, 500.0, 90.0];
    let absent =
        m("no ball in view: 3000 mm ahead at f = 40 mm, out of frame", absent_r, ball_at(absent_r, 3000.0, 0.0), 40.0);
    let gfar_r = [-400.0, 3300.0, -90.0];
    let goal_far = m("goal far (3300 mm ahead), ball 800 mm 30° right", gfar_r, ball_at(gfar_r, 800.0, -30.0), 10.0);
    let behind_r = [300.0, 1800.0, 90.0];
    let half_r = [0.0, 1000.0, 90.0];
    let side_r = [0.0, 1500.0, 0.0];
    let gnear_r = [0.0, 700.0, 60.0];
    let gside_r = [1500.0, 2500.0, 45.0];
    let gobl_r = [-600.0, 700.0, 30.0];
    let tz_r = [0.0, 1500.0, 90.0];
    // Beside the goal (|x| > 750 mm): the far side wall's inside is seen
    // through the mouth, and the roof's shadow falls inside.
    let beside_r = [1300.0, 500.0, 180.0];
    let beside_near_r = [-1000.0, 300.0, -30.0];
    vec![
        ("ball_near", near.clone()),
        ("ball_far", far.clone()),
        (
            "ball_behind",
            m("ball behind the robot (900 mm), goal behind", behind_r, ball_at(behind_r, 900.0, 180.0), 10.0),
        ),
        ("ball_left_zoomed", m("ball 1500 mm to the left at f = 20 mm", side_r, ball_at(side_r, 1500.0, 90.0), 20.0)),
        (
            "ball_half_out_zoomed",
            m(
                "ball 1200 mm ahead at f = 22.6 mm: centre on the top edge, half out of the frame",
                half_r,
                ball_at(half_r, 1200.0, 0.0),
                22.6,
            ),
        ),
        ("ball_touching_robot", touch.clone()),
        (
            "ball_touching_robot_zoomed",
            m("ball touching the robot (300 mm, 45° left) at f = 17 mm", tz_r, ball_at(tz_r, 300.1, 45.0), 17.0),
        ),
        ("ball_absent_zoomed", absent.clone()),
        (
            "goal_near",
            m("goal near (700 mm, behind-right), ball 1000 mm 60° left", gnear_r, ball_at(gnear_r, 1000.0, 60.0), 10.0),
        ),
        (
            "goal_near_oblique",
            m(
                "goal near and oblique (700 mm, 600 mm off its axis), ball 1000 mm 100° left",
                gobl_r,
                ball_at(gobl_r, 1000.0, 100.0),
                10.0,
            ),
        ),
        ("goal_far", goal_far.clone()),
        (
            "goal_far_oblique",
            m(
                "goal far and oblique (2900 mm, behind-right), ball 1200 mm 100° left",
                gside_r,
                ball_at(gside_r, 1200.0, 100.0),
                10.0,
            ),
        ),
        (
            "goal_beside",
            m(
                "robot beside the goal (1300 mm right of its axis, 500 mm out), ball 900 mm 40° right",
                beside_r,
                ball_at(beside_r, 900.0, -40.0),
                10.0,
            ),
        ),
        (
            "goal_beside_near",
            m(
                "robot beside the goal, near (1000 mm left of its axis, 300 mm out), ball 1100 mm 80° left, f = 8 mm",
                beside_near_r,
                ball_at(beside_near_r, 1100.0, 80.0),
                8.0,
            ),
        ),
        ("noisy_ball_near", noisy(near, 7)),
        (
            "noisy_ball_zoomed",
            noisy(m("ball 1500 mm to the left at f = 20 mm", side_r, ball_at(side_r, 1500.0, 90.0), 20.0), 8),
        ),
        ("noisy_ball_touching_robot", noisy(touch, 9)),
        ("noisy_ball_absent_zoomed", noisy(absent, 10)),
        ("noisy_goal_far", noisy(goal_far, 11)),
    ]
}

fn scene_of(m: &Manifest) -> Scene {
    let mut s = Scene::default().resized(m.width_px, m.height_px).unwrap();
    s.camera.supersampling = m.spp;
    s.camera.noise_sigma = m.noise_sigma;
    s.validate().unwrap();
    s
}

/// The fixture's scene and its camera at the fixture's focal length.
fn camera_of(m: &Manifest) -> (Scene, OmniCamera) {
    let scene = scene_of(m);
    let cam = scene.camera_at(m.focal_mm).unwrap();
    (scene, cam)
}

fn pose_of(m: &Manifest) -> Pose {
    Pose::new(m.robot[0], m.robot[1], m.robot[2].to_radians())
}

fn labels_of(m: &Manifest) -> FrameLabels {
    frame_labels(&scene_of(m), &pose_of(m), m.ball, m.focal_mm).unwrap()
}

/// A stored fixture: name, manifest, labels, image.
struct Fixture {
    name: &'static str,
    manifest: Manifest,
    labels: FrameLabels,
    png: PathBuf,
    image: RgbImage,
}

fn load_fixtures() -> Vec<Fixture> {
    cases()
        .into_iter()
        .map(|(name, _)| {
            let json = fixtures_dir().join(format!("{name}.json"));
            let text = std::fs::read_to_string(&json).unwrap_or_else(|e| {
                panic!("{}: {e}; regenerate with {REGENERATE_VAR}=1 (see tests/fixtures/README.md)", json.display())
            });
            let f: FixtureFile = serde_json::from_str(&text).unwrap();
            let png = fixtures_dir().join(format!("{name}.png"));
            let image = load_image(&png).unwrap();
            Fixture { name, manifest: f.manifest, labels: f.labels, png, image }
        })
        .collect()
}

/// What the analytic model says about the ball's image in a fixture.
struct BallTruth {
    /// Pixels of the analytic mask (robot occluding).
    area: u32,
    /// Area of the ball's image (px, robot occluding): the analytic mask at
    /// 4 × 4 samples per pixel, i.e. the disc's area to ~0.1 px.
    coverage: f64,
    centroid: (f64, f64),
    /// Some mask pixel lies on the image border: the frame cuts the ball.
    cut_by_frame: bool,
    /// The robot body hides part of the ball (the mask without the body is larger).
    cut_by_robot: bool,
}

fn ball_truth(m: &Manifest) -> BallTruth {
    let (scene, cam) = camera_of(m);
    let (w, h) = (m.width_px, m.height_px);
    let mask = ball_mask(&scene, &cam, &pose_of(m), m.ball);
    let st = mask_stats(&mask, w, h);
    let cut_by_frame = mask.iter().enumerate().any(|(k, &on)| {
        let (i, j) = (k as u32 % w, k as u32 / w);
        on && (i == 0 || j == 0 || i == w - 1 || j == h - 1)
    });
    // The same mask with a vanishing robot body.
    let mut bare = scene.clone();
    bare.robot.radius_mm = 1e-3;
    bare.robot.height_mm = 1e-3;
    let unoccluded = mask_stats(&ball_mask(&bare, &cam, &pose_of(m), m.ball), w, h).area_px;
    let fine = scene.resized(4 * w, 4 * h).unwrap();
    let fine_cam = fine.camera_at(m.focal_mm).unwrap();
    let fine_area = mask_stats(&ball_mask(&fine, &fine_cam, &pose_of(m), m.ball), 4 * w, 4 * h).area_px;
    BallTruth {
        area: st.area_px,
        coverage: f64::from(fine_area) / 16.0,
        centroid: (st.centroid_u, st.centroid_v),
        cut_by_frame,
        cut_by_robot: unoccluded > st.area_px,
    }
}

fn segment(img: &RgbImage) -> Features {
    Segmenter::new(&PerceptionConfig::default()).unwrap().segment(img.into(), None).unwrap()
}

fn ang_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// Numbers equal within `tol` (relative to max(1, |a|)), everything else exactly.
fn json_close(a: &serde_json::Value, b: &serde_json::Value, tol: f64, at: &str) -> Result<(), String> {
    use serde_json::Value::*;
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() <= tol * x.abs().max(1.0) { Ok(()) } else { Err(format!("{at}: {x} vs {y}")) }
        }
        (Object(x), Object(y)) => {
            if x.len() != y.len() {
                return Err(format!("{at}: keys differ"));
            }
            x.iter().try_for_each(|(k, v)| {
                json_close(v, y.get(k).ok_or(format!("{at}.{k} missing"))?, tol, &format!("{at}.{k}"))
            })
        }
        (Array(x), Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).enumerate().try_for_each(|(i, (p, q))| json_close(p, q, tol, &format!("{at}[{i}]")))
        }
        _ if a == b => Ok(()),
        _ => Err(format!("{at}: {a} vs {b}")),
    }
}

#[test]
fn manifests_and_labels_on_disk_match_the_case_list() {
    let fixtures = load_fixtures();
    assert!(fixtures.len() >= 12);
    for (f, (name, want)) in fixtures.iter().zip(cases()) {
        assert_eq!(f.manifest, want, "{name}: stored manifest differs from cases(); regenerate");
        // A frame the `render` command accepts: robot and ball on the field.
        let scene = scene_of(&want);
        scene.check_robot(&pose_of(&want)).unwrap();
        scene.check_ball(&pose_of(&want), want.ball).unwrap();
        assert_eq!(f.image.dimensions(), (want.width_px, want.height_px), "{name}");
        // Labels are pure f64 CPU maths: the same to rounding (JSON keeps 17 digits).
        let fresh = serde_json::to_value(labels_of(&want)).unwrap();
        let stored = serde_json::to_value(&f.labels).unwrap();
        json_close(&fresh, &stored, 1e-9, name).unwrap();
        // Tens of KiB each: reference images live in git, so they stay small.
        let size = std::fs::metadata(&f.png).unwrap().len();
        assert!(size < 64 * 1024, "{name}: {size} bytes");
    }
}

#[test]
fn the_set_covers_the_cases_it_claims() {
    let fx = load_fixtures();
    let truth: Vec<BallTruth> = fx.iter().map(|f| ball_truth(&f.manifest)).collect();
    let min = PerceptionConfig::default().min_area_px;
    let count = |p: &dyn Fn(&Fixture, &BallTruth) -> bool| fx.iter().zip(&truth).filter(|(f, t)| p(f, t)).count();
    assert!(count(&|_, t| t.area == 0) >= 2, "absent");
    assert!(count(&|_, t| t.cut_by_frame && t.area >= min) >= 1, "half out of frame");
    assert!(count(&|_, t| t.cut_by_robot && t.area >= min) >= 2, "partly hidden by the robot");
    assert!(count(&|f, _| f.labels.ball.theta_deg.abs() > 150.0 && f.labels.ball.visible) >= 1, "behind");
    assert!(count(&|f, _| f.manifest.noise_sigma == 10.0) >= 4, "noisy");
    assert!(count(&|f, _| f.labels.robot.x_mm.abs() > 750.0 && f.labels.goal_mask.area_px > 0) >= 2, "beside the goal");
    let goal_dists: Vec<f64> = fx.iter().filter(|f| f.labels.goal.visible).map(|f| f.labels.robot.y_mm).collect();
    assert!(goal_dists.iter().any(|&y| y < 1000.0) && goal_dists.iter().any(|&y| y > 2500.0), "{goal_dists:?}");
}

/// The ball's blob against the analytic mask, on every fixture.
#[test]
fn ball_blob_matches_the_analytic_mask() {
    let min = PerceptionConfig::default().min_area_px;
    let mut report = vec![];
    let mut failures = vec![];
    for f in load_fixtures() {
        let t = ball_truth(&f.manifest);
        let got = segment(&f.image);
        let b = &got.ball;
        // Visibility: every fixture has either no mask pixel or well over
        // `min_area_px` of them, so the mask decides it unambiguously.
        assert!(t.area == 0 || t.area >= 2 * min, "{}: ambiguous fixture, mask area {}", f.name, t.area);
        assert_eq!(b.visible, t.area >= min, "{}: visible {} but mask area {}", f.name, b.visible, t.area);
        if !b.visible {
            continue;
        }
        let noisy = f.manifest.noise_sigma > 0.0;
        let full = f.labels.ball.visible && !f.labels.ball.hidden_by_robot && !t.cut_by_frame && !t.cut_by_robot;
        let d = (b.u_px - t.centroid.0).hypot(b.v_px - t.centroid.1);
        let area_err = (b.area_px as f64 - t.area as f64) / t.area as f64;
        report.push(format!(
            "{}: centroid {d:.2} px, area {:+.1} % (mask {} px), count vs coverage {:+.1} %, sub-px {:+.1} % ({:.1} px)",
            f.name,
            100.0 * area_err,
            t.area,
            100.0 * (b.area_px as f64 - t.coverage) / t.coverage,
            100.0 * (b.coverage_px - t.coverage) / t.coverage,
            t.coverage
        ));
        // Bounds. Centroid, noise-free: the blob differs from the mask only
        // along the outline, where outline refinement counts a pixel when
        // the ball covers at least half of it, which is its centre's side
        // of the outline but for the odd half-covered pixel: measured
        // ≤ 0.15 px; 1.5 px leaves room for another backend. σ = 10: the
        // noise also flips outline decisions at random (measured ≤ 0.34 px):
        // 2.5 px. Both at 320 × 240, scaled by the width. A ball cut by the
        // frame or the body has the same outline error on its remaining part,
        // and the mask is cut the same way, so the same bound holds.
        // Area: the sub-pixel area within 10 % of the ball's image area
        // (measured ≤ 8.5 %, on the 10.6 px far ball). The pixel count has
        // the lattice's error on top, up to half the outline's pixels on a
        // small blob: 10 % or half the outline ring (P = 2√(πA), a disc's
        // perimeter), whichever is more, against the 1-sample mask.
        let scale = f64::from(f.manifest.width_px) / 320.0;
        let tol = if noisy { 2.5 } else { 1.5 } * scale;
        let area_tol = (0.10 * t.area as f64).max(0.5 * 2.0 * (std::f64::consts::PI * t.area as f64).sqrt());
        if d > tol {
            failures.push(format!(
                "{}{}: centroid {d:.2} px from the mask's",
                f.name,
                if full { "" } else { " (cut)" }
            ));
        }
        if (b.area_px as f64 - t.area as f64).abs() > area_tol {
            failures.push(format!("{}: area {} vs mask {} (allowed ±{area_tol:.1})", f.name, b.area_px, t.area));
        }
        if (b.coverage_px - t.coverage).abs() > 0.10 * t.coverage {
            failures.push(format!("{}: sub-pixel area {:.1} vs {:.1} px", f.name, b.coverage_px, t.coverage));
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The goal's blob against the analytic goal mask (pixel centres whose ray
/// first meets a painted inside face), centroid with centroid as for the ball.
#[test]
fn goal_blob_matches_the_analytic_goal_mask() {
    let mut report = vec![];
    let (mut checked, mut split) = (0, 0);
    for f in load_fixtures() {
        let m = &f.manifest;
        let (scene, cam) = camera_of(m);
        // The label's mask is the moments' (the same rays, the same test).
        let mask = goal_moments(&scene, &cam, &pose_of(m), m.ball);
        let lm = &f.labels.goal_mask;
        assert_eq!(mask.count, lm.area_px, "{}", f.name);
        assert!((mask.centroid.0 - lm.centroid_u).abs() < 1e-9 && (mask.centroid.1 - lm.centroid_v).abs() < 1e-9);
        let got = segment(&f.image).goal;
        let min = PerceptionConfig::default().min_area_px;
        assert_eq!(
            got.blob.visible,
            mask.count >= min,
            "{}: goal visible {} but mask {} px",
            f.name,
            got.blob.visible,
            mask.count
        );
        if !got.blob.visible {
            continue;
        }
        // The segmenter keeps the largest component, the mask is every
        // goal pixel: where the robot body cuts the goal in two (the
        // zoomed frames with the goal close behind) they differ by design.
        if f64::from(got.blob.area_px) < 0.9 * f64::from(mask.count) {
            report
                .push(format!("{}: goal in pieces ({} of {} px kept), skipped", f.name, got.blob.area_px, mask.count));
            split += 1;
            continue;
        }
        let d = ang_diff(got.blob.theta_deg, lm.centroid_theta_deg);
        let off = (got.blob.u_px - mask.centroid.0).hypot(got.blob.v_px - mask.centroid.1);
        report.push(format!(
            "{}: θ {d:+.2}°, centroid {off:.2} px, area {} vs {} px",
            f.name, got.blob.area_px, mask.count
        ));
        // Bounds: the ball's (same outline argument), and 1° on the
        // direction; measured ≤ 0.12 px and ≤ 0.14°.
        let tol = if f.manifest.noise_sigma > 0.0 { 2.5 } else { 1.5 } * f64::from(m.width_px) / 320.0;
        assert!(off <= tol, "{}: goal centroid {off:.2} px from the mask's", f.name);
        assert!(d.abs() <= 1.0, "{}: goal direction {d:+.2}° from the mask's", f.name);
        checked += 1;
    }
    eprintln!("{}", report.join("\n"));
    assert!(checked >= 12 && split <= 2, "{checked} checked, {split} split");
}

/// The blob centroid's direction (the paper's goal feature) against the
/// goal-mouth centre's image. The blob is
/// the goal's blue inside seen through the mouth, and its centroid is not
/// the mouth centre's image: on the goal's axis they agree (measured
/// ≤ 0.3°), off it the centroid drifts towards the farther side wall: 1.7°
/// at 1.8 m and 300 mm off, 2.2° for `goal_far_oblique` (2.9 m, 31° off
/// the axis), 16.2° for `goal_near_oblique` (700 mm, 600 mm off), 7.8° for
/// `goal_beside`. The analytic goal mask drifts the same way (the previous
/// test holds the blob to it), so no centroid can do better: 5° holds on
/// every fixture but those where the mask's own centroid is that far off
/// (`goal_near_oblique` and the beside-goal frames), where the blob is held
/// to the mask's centroid instead. The goal-mouth direction within 5° everywhere is
/// the goal fit's (`goal_fit_finds_the_goal_centre`).
#[test]
fn goal_centroid_direction_and_the_goal_centre() {
    let mut checked = 0;
    let mut leaning = vec![];
    for f in load_fixtures() {
        let g = &f.labels.goal;
        if !g.visible {
            continue;
        }
        let got = segment(&f.image).goal;
        assert!(got.blob.visible, "{}: goal centre in view but no goal blob", f.name);
        let d = ang_diff(got.blob.theta_deg, g.theta_deg);
        eprintln!("{}: goal θ {:.2}° vs label {:.2}° (Δ {d:+.2}°)", f.name, got.blob.theta_deg, g.theta_deg);
        // Off the goal's axis the analytic mask's own centroid leans towards
        // the far side wall: where it is over 5° from the mouth centre, the
        // blob is held against the mask's centroid instead (the feature's
        // property, not the segmenter's).
        let m = &f.manifest;
        let (scene, cam) = camera_of(m);
        let mask = goal_moments(&scene, &cam, &pose_of(m), m.ball);
        let (cx, cy) = cam.sensor.centre();
        let want = (cx - mask.centroid.0).atan2(cy - mask.centroid.1).to_degrees();
        if ang_diff(want, g.theta_deg).abs() > 5.0 {
            // Bound: the blob's centroid matches the mask's within 0.14° on
            // every fixture (`goal_blob_matches_the_analytic_goal_mask`).
            assert!(ang_diff(got.blob.theta_deg, want).abs() < 0.5, "{}: blob vs mask centroid", f.name);
            leaning.push(f.name);
            continue;
        }
        assert!(d.abs() <= 5.0, "{}: goal direction off by {d:.2}°", f.name);
        checked += 1;
    }
    // The near oblique goal leans by over 10°, and so do both beside-goal frames.
    assert!(leaning.contains(&"goal_near_oblique") && leaning.len() >= 2, "{leaning:?}");
    assert!(checked >= 6, "{checked}");
}

/// The goal-mouth centre from the camera-model fit (`goal_fit`) on the
/// segmenter's goal-coloured pixels: within 5° of the label's goal-centre
/// direction on every fixture where the goal centre is in view, the oblique
/// near goal and the goal cut by the frame included (measured ≤ 0.9°), and
/// its distance within 10 % (measured ≤ 4 %).
#[test]
fn goal_fit_finds_the_goal_centre() {
    let mut checked = 0;
    for f in load_fixtures() {
        let g = &f.labels.goal;
        if !g.visible {
            continue;
        }
        let m = &f.manifest;
        let (scene, cam) = camera_of(m);
        let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
        let features = seg.segment((&f.image).into(), None).unwrap();
        let fit = fit_segmented(&scene, &cam, &seg, &features)
            .unwrap()
            .unwrap_or_else(|| panic!("{}: goal centre in view but no fit", f.name));
        let d = ang_diff(fit.centre_theta_deg, g.theta_deg);
        let dist = (m.robot[0]).hypot(m.robot[1]);
        eprintln!(
            "{}: fitted centre θ {d:+.2}° from the label (centroid {:+.2}°), distance {:.0} vs {dist:.0} mm",
            f.name,
            ang_diff(segment(&f.image).goal.blob.theta_deg, g.theta_deg),
            fit.centre_distance_mm
        );
        assert!(d.abs() <= 5.0, "{}: fitted goal centre {d:+.2}° off", f.name);
        assert!(
            (fit.centre_distance_mm - dist).abs() <= 0.1 * dist,
            "{}: distance {:.0} mm",
            f.name,
            fit.centre_distance_mm
        );
        checked += 1;
    }
    assert!(checked >= 12, "{checked}");
}

/// A photograph-like input: a crop at an odd size with the image centre
/// elsewhere than the middle, given explicitly, then scaled and saved as RGBA.
#[test]
fn cropped_and_scaled_images_with_an_explicit_centre() {
    let fx = load_fixtures();
    let f = fx.iter().find(|f| f.name == "goal_far_oblique").unwrap();
    let full = segment(&f.image);
    assert!(full.ball.visible && full.goal.blob.visible);
    // Crop: columns 17..307, rows 9..224 (290 × 215); the mirror image (rim
    // ≤ 79 px from (160, 120) at f = 10 mm) lies inside, so no blob is cut.
    let (x0, y0, w, h) = (17u32, 9u32, 290u32, 215u32);
    let crop = image::imageops::crop_imm(&f.image, x0, y0, w, h).to_image();
    let centre = (160.0 - x0 as f64, 120.0 - y0 as f64);
    let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
    let c = seg.segment((&crop).into(), Some(centre)).unwrap();
    // Same pixels, shifted: polar features identical to rounding.
    for (a, b) in [(&c.ball, &full.ball), (&c.goal.blob, &full.goal.blob)] {
        assert_eq!(a.area_px, b.area_px);
        assert!((a.r_px - b.r_px).abs() < 1e-9 && (a.theta_deg - b.theta_deg).abs() < 1e-9);
        assert!((a.u_px + x0 as f64 - b.u_px).abs() < 1e-9 && (a.v_px + y0 as f64 - b.v_px).abs() < 1e-9);
    }
    // Scaled by s = 0.8 with a triangle filter (232 × 172) and saved as RGBA
    // PNG: radii scale by s, areas by s², directions are unchanged. Bounds:
    // resampling blends the outline over ~1 px, so ≤ 1 px on r, the angle
    // that 1 px subtends at r ≥ 40 px (1.5°) on θ, and 10 % on the area
    // (outline pixels change class as they blend).
    let s = 0.8;
    let small = image::imageops::resize(&crop, 232, 172, image::imageops::FilterType::Triangle);
    let rgba = image::DynamicImage::ImageRgb8(small).into_rgba8();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("photo.png");
    rgba.save(&path).unwrap();
    let centre_s = (centre.0 * s, centre.1 * s);
    let p = perceive_file(&path, &PerceptionConfig::default(), Some(centre_s), None).unwrap();
    assert_eq!((p.width_px, p.height_px), (232, 172));
    for (name, a, b) in [("ball", &p.ball, &full.ball), ("goal", &p.goal.blob, &full.goal.blob)] {
        assert!(a.visible, "{name}");
        assert!((a.r_px - s * b.r_px).abs() <= 1.0, "{name}: r {} vs {}", a.r_px, s * b.r_px);
        assert!(ang_diff(a.theta_deg, b.theta_deg).abs() <= 1.5, "{name}: θ {} vs {}", a.theta_deg, b.theta_deg);
        let want = s * s * b.area_px as f64;
        assert!((a.area_px as f64 - want).abs() <= 0.1 * want, "{name}: area {} vs {want}", a.area_px);
    }
    // The CLI gives the same numbers for the same file and centre.
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .args(["perceive", path.to_str().unwrap(), "--json", "--centre"])
        .arg(format!("{},{}", centre_s.0, centre_s.1))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // serde_json parses floats to within 1 ulp (no `float_roundtrip`).
    json_close(&v, &serde_json::to_value(p).unwrap(), 1e-12, "cli").unwrap();
}

#[test]
fn cli_prints_features_and_writes_the_mask() {
    let fx = load_fixtures();
    let f = fx.iter().find(|f| f.name == "ball_near").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mask = dir.path().join("mask.png");
    let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .arg("perceive")
        .arg(&f.png)
        .arg("--mask")
        .arg(&mask)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let want = segment(&f.image);
    assert!(text.contains(&format!("ball: visible, area {} px", want.ball.area_px)), "{text}");
    assert!(text.contains(&format!("r = {:.2} px", want.ball.r_px)), "{text}");
    assert!(text.contains("goal: visible"), "{text}");
    let m = load_image(&mask).unwrap();
    let red = m.pixels().filter(|p| p.0 == [255, 0, 0]).count();
    assert_eq!(red as u32, want.ball.area_px);
}

#[test]
fn cli_fits_the_goal_mouth_given_the_focal_length() {
    let fx = load_fixtures();
    let f = fx.iter().find(|f| f.name == "goal_near_oblique").unwrap();
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
            .arg("perceive")
            .arg(&f.png)
            .args(["--focal", &f.manifest.focal_mm.to_string()])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let theta = v["goal_fit"]["centre_theta_deg"].as_f64().unwrap();
    assert!(ang_diff(theta, f.labels.goal.theta_deg).abs() <= 5.0, "{theta} vs {}", f.labels.goal.theta_deg);
    // The segmenter's features are all there too, unchanged.
    assert_eq!(v["goal"]["area_px"], serde_json::to_value(segment(&f.image).goal.blob.area_px).unwrap());
    let text = String::from_utf8(run(&[]).stdout).unwrap();
    assert!(text.contains("goal mouth (camera-model fit): centre θ = "), "{text}");
    // Without --focal there is no fit.
    let plain =
        Command::new(env!("CARGO_BIN_EXE_omnikeeper")).arg("perceive").arg(&f.png).arg("--json").output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert!(v.get("goal_fit").is_none());
    // The model's principal point is the image middle: no --centre with it.
    let bad = run(&["--centre", "100,100"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("--centre") && err.trim_end().lines().count() == 1, "{err}");
}

#[test]
fn cli_rejects_bad_files_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read(fixtures_dir().join("ball_near.png")).unwrap();
    let cut = dir.path().join("truncated.png");
    std::fs::write(&cut, &good[..good.len() / 3]).unwrap();
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image\n").unwrap();
    let missing = dir.path().join("missing.png");
    for (path, what) in [(&cut, "decode"), (&text, "decode"), (&missing, "read")] {
        let out = Command::new(env!("CARGO_BIN_EXE_omnikeeper")).arg("perceive").arg(path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {err}", path.display());
        assert!(out.stdout.is_empty());
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.starts_with("omnikeeper: error: "), "{err}");
        assert!(err.contains(path.file_name().unwrap().to_str().unwrap()) && err.contains(what), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Re-renders every fixture from its manifest and compares it with the
/// stored PNG; with `OMNI_KEEPER_REGENERATE_FIXTURES=1` rewrites them all
/// (PNG and JSON) instead. GPU; skipped without one.
#[test]
fn fixtures_match_a_fresh_render() {
    let Some(ctx) = common::gpu() else { return };
    let regenerate = std::env::var(REGENERATE_VAR).is_ok_and(|v| v == "1");
    let mut renderer: Option<omni_keeper::render::Renderer> = None;
    let mut failures = vec![];
    for (name, m) in cases() {
        let scene = scene_of(&m);
        let r = match &mut renderer {
            Some(r) => {
                r.set_scene(&scene).unwrap();
                r
            }
            None => renderer.insert(omni_keeper::render::Renderer::new(&ctx, &scene).unwrap()),
        };
        let spec = omni_keeper::render::FrameSpec {
            pose: pose_of(&m),
            ball: m.ball,
            focal_mm: m.focal_mm,
            noise_seed: m.noise_seed,
        };
        let frame = r.render_one(&spec).unwrap();
        let png = fixtures_dir().join(format!("{name}.png"));
        if regenerate {
            std::fs::create_dir_all(fixtures_dir()).unwrap();
            save_png_best(&png, &frame.rgb);
            let file = FixtureFile { labels: labels_of(&m), manifest: m };
            omni_keeper::io::save_json(&fixtures_dir().join(format!("{name}.json")), &file).unwrap();
            continue;
        }
        let stored = load_image(&png).unwrap();
        // Bound: the renderer is deterministic on one backend, but another
        // driver (llvmpipe vs a real GPU) may round the last bit of f32 maths
        // differently, which flips the odd outline sample or a colour level:
        // allow 0.5 % of the pixels to differ by more than 2 levels.
        let (w, h) = stored.dimensions();
        let differ = frame
            .rgb
            .pixels()
            .zip(stored.pixels())
            .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 2))
            .count();
        let allowed = (0.005 * (w * h) as f64) as usize;
        if differ > allowed {
            let out = common::output_dir();
            frame.rgb.save(out.join(format!("fixture-{name}-actual.png"))).unwrap();
            let diff = RgbImage::from_fn(w, h, |i, j| {
                let (a, b) = (frame.rgb.get_pixel(i, j).0, stored.get_pixel(i, j).0);
                image::Rgb(std::array::from_fn(|k| (a[k].abs_diff(b[k]) as u32 * 8).min(255) as u8))
            });
            diff.save(out.join(format!("fixture-{name}-difference.png"))).unwrap();
            failures.push(format!("{name}: {differ} px differ by > 2 levels (allowed {allowed})"));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\nsee test-output/fixture-*; if the change is intended, run with {REGENERATE_VAR}=1",
        failures.join("\n")
    );
}

/// The fixtures are what `omnikeeper render` makes from their manifests:
/// the command line reproduces two of them (one with sensor noise) within
/// the tolerance of `fixtures_match_a_fresh_render`. GPU; skipped without one.
#[test]
fn the_render_command_reproduces_fixtures() {
    let Some(_ctx) = common::gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    for f in load_fixtures().into_iter().filter(|f| ["goal_near_oblique", "noisy_ball_near"].contains(&f.name)) {
        let m = &f.manifest;
        let out = dir.path().join(format!("{}.png", f.name));
        let status = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
            .arg("render")
            .arg(format!("--robot={},{},{}", m.robot[0], m.robot[1], m.robot[2]))
            .arg(format!("--ball={},{}", m.ball[0], m.ball[1]))
            .args(["--focal", &m.focal_mm.to_string(), "--size", &format!("{}x{}", m.width_px, m.height_px)])
            .args(["--spp", &m.spp.to_string(), "--noise", &m.noise_sigma.to_string()])
            .args(["--seed", &m.noise_seed.to_string(), "-o", out.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(status.success(), "{}", f.name);
        let rendered = load_image(&out).unwrap();
        let differ = rendered
            .pixels()
            .zip(f.image.pixels())
            .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 2))
            .count();
        let allowed = (0.005 * f64::from(m.width_px * m.height_px)) as usize;
        assert!(differ <= allowed, "{}: {differ} px differ by > 2 levels (allowed {allowed})", f.name);
    }
}

/// PNG with the encoder's best compression, written atomically.
fn save_png_best(path: &Path, img: &RgbImage) {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .unwrap();
    omni_keeper::io::write_atomic(path, &bytes).unwrap();
}

/// Regression: outline refinement pulled a sliver of grey wall into the goal
/// blob. Between the goal's shaded blue and the black mirror holder, a grey
/// pixel (150, 150, 150) "unmixes" to a blue share of 2.2 against black; no
/// blend of those two explains it, so it keeps the colour rule's verdict.
#[test]
fn refinement_leaves_a_third_colour_out_of_the_blob() {
    const SHADED_BLUE: [u8; 3] = [14, 27, 90];
    let mut img = RgbImage::from_pixel(24, 16, image::Rgb([0, 0, 0]));
    for v in 3..13 {
        for u in 3..13 {
            img.put_pixel(u, v, image::Rgb(SHADED_BLUE));
        }
        // A one-pixel grey column right of the blob, black beyond.
        img.put_pixel(13, v, image::Rgb([150, 150, 150]));
    }
    let f = segment(&img);
    assert!(f.goal.blob.visible);
    assert_eq!(f.goal.blob.area_px, 100, "the grey column joined the blob");
}
