//! The closed-form oracle against the ray-traced pixel-mask oracle: the same
//! quantized states on random-policy steps (attention on and off), the mask
//! moments by size class, and the hard cases one by one.

use nalgebra::Vector2;
use omni_keeper::env::{ObsMode, VecEnv};
use omni_keeper::geometry::Pose;
use omni_keeper::labels::{MaskMoments, ball_moments, goal_moments};
use omni_keeper::oracle::Oracle;
use omni_keeper::quantize::{ImageFeatures, Quantizer};
use omni_keeper::scene::Scene;
use omni_keeper::sim::Action;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The training set-up: 160×120, one sample per pixel.
fn small_scene() -> Scene {
    let mut s = Scene::default().resized(160, 120).unwrap();
    s.camera.supersampling = 1;
    s
}

/// The mask oracle's moments of a frame.
fn mask_moments(scene: &Scene, pose: &Pose, ball: Vector2<f64>, focal: f64) -> (MaskMoments, MaskMoments) {
    let cam = scene.camera_at(focal).unwrap();
    (ball_moments(scene, &cam, pose, [ball.x, ball.y]), goal_moments(scene, &cam, pose, [ball.x, ball.y]))
}

/// Largest centroid (px) and smallest-radius (px) differences, and pixel
/// count differences, of two moment sets.
fn moment_error(a: &MaskMoments, b: &MaskMoments) -> (u32, f64, f64) {
    let dc = (a.centroid.0 - b.centroid.0).hypot(a.centroid.1 - b.centroid.1);
    (a.count.abs_diff(b.count), dc, (a.min_radius - b.min_radius).abs())
}

/// Size classes of a mask (px): tiny, small, medium, large.
const CLASSES: [(u32, u32); 4] = [(1, 10), (10, 50), (50, 200), (200, u32::MAX)];

#[derive(Default, Clone, Copy)]
struct ClassStats {
    n: usize,
    count_diff: u64,
    max_centroid: f64,
    max_min_radius: f64,
}

/// Random-policy steps of `envs` environments (the focal lengths of the
/// mask oracle's servo with attention on): per step, the closed form's and
/// the mask oracle's quantized states, and the moments by size class.
fn compare(attention: bool, steps: usize) -> (usize, usize, [[ClassStats; 4]; 2]) {
    let scene = small_scene();
    let oracle = Oracle::new(&scene).unwrap();
    let envs = 16;
    let mut env = VecEnv::new(None, &scene, ObsMode::OracleMask, attention, envs).unwrap();
    let q = Quantizer::new(&scene.state, attention).unwrap();
    let mut rng = StdRng::seed_from_u64(if attention { 21 } else { 20 });
    for i in 0..envs {
        env.reset(i, &mut rng).unwrap();
    }
    let mut prev_mask: Vec<Option<ImageFeatures>> = vec![None; envs];
    let mut prev_closed: Vec<Option<ImageFeatures>> = vec![None; envs];
    let mut stats = [[ClassStats::default(); 4]; 2];
    let (mut same, mut total) = (0, 0);
    while total < steps {
        let focal: Vec<f64> = (0..envs).map(|i| env.focal(i)).collect();
        let obs = env.observe().unwrap().to_vec();
        for i in 0..envs {
            let w = env.world(i).clone();
            let closed = oracle.features(&w.robot, w.ball, focal[i]).unwrap();
            let mask = obs[i].features;
            let s_mask = q.quantize(&mask, prev_mask[i].as_ref());
            let s_closed = q.quantize(&closed, prev_closed[i].as_ref());
            if s_mask == s_closed {
                same += 1;
            } else {
                eprintln!("differs: {:?} ball {:?} f {}: mask {mask:?} closed {closed:?}", w.robot, w.ball, focal[i]);
            }
            total += 1;
            let (cb, cg) = oracle.moments(&w.robot, w.ball, focal[i]).unwrap();
            let (mb, mg) = mask_moments(&scene, &w.robot, w.ball, focal[i]);
            for (k, (c, m)) in [(cb, mb), (cg, mg)].iter().enumerate() {
                if let Some(cls) = CLASSES.iter().position(|(lo, hi)| (*lo..*hi).contains(&m.count)) {
                    let (dn, dc, dr) = moment_error(c, m);
                    let s = &mut stats[k][cls];
                    s.n += 1;
                    s.count_diff += dn as u64;
                    s.max_centroid = s.max_centroid.max(dc);
                    s.max_min_radius = s.max_min_radius.max(dr);
                }
            }
            prev_mask[i] = Some(mask);
            prev_closed[i] = Some(closed);
            let a = Action::from_index(rng.random_range(0..9)).unwrap();
            if env.step(i, a).unwrap().outcome.is_terminal() {
                env.reset(i, &mut rng).unwrap();
                prev_mask[i] = None;
                prev_closed[i] = None;
            }
        }
    }
    (same, total, stats)
}

fn report(attention: bool, stats: &[[ClassStats; 4]; 2]) {
    for (k, name) in ["ball", "goal"].iter().enumerate() {
        for (c, (lo, hi)) in CLASSES.iter().enumerate() {
            let s = stats[k][c];
            eprintln!(
                "attention {attention}, {name} mask {lo}..{hi} px: {} frames, pixel count differs by {} px in all, \
                 centroid within {:.2e} px, smallest radius within {:.2e} px",
                s.n, s.count_diff, s.max_centroid, s.max_min_radius
            );
        }
    }
}

#[test]
fn closed_form_states_match_the_mask_oracle() {
    for attention in [false, true] {
        let (same, total, stats) = compare(attention, 10_000);
        report(attention, &stats);
        let share = same as f64 / total as f64;
        eprintln!("attention {attention}: same quantized state on {share:.4} of {total} steps");
        // The criterion: ≥ 99.5 % of random-policy steps.
        assert!(share >= 0.995, "attention {attention}: {share:.4} < 0.995");
        // And more: both decide the same inequality per pixel centre (the
        // closed form in f32 with an f64 re-check inside its doubt bands), so
        // every mask is the same set of pixels: counts equal, centroids and
        // smallest radii equal but for f64 rounding.
        for (k, name) in ["ball", "goal"].iter().enumerate() {
            for (c, s) in stats[k].iter().enumerate() {
                assert!(
                    s.count_diff == 0 && s.max_centroid < 1e-9 && s.max_min_radius < 1e-9,
                    "attention {attention}, {name} size class {c}: masks differ"
                );
            }
        }
    }
}

/// The closed form and the mask oracle on one frame, at 160×120 and at
/// 640×480 (16× the pixels, so boundaries are probed more finely): the same
/// pixel counts, centroids and smallest radii. Returns the 640×480 moments.
fn same_moments(pose: Pose, ball: [f64; 2], focal: f64) -> (MaskMoments, MaskMoments) {
    let mut out = None;
    for scene in [small_scene(), Scene::default()] {
        let oracle = Oracle::new(&scene).unwrap();
        let ball = Vector2::new(ball[0], ball[1]);
        let closed = oracle.moments(&pose, ball, focal).unwrap();
        let mask = mask_moments(&scene, &pose, ball, focal);
        for (what, c, m) in [("ball", closed.0, mask.0), ("goal", closed.1, mask.1)] {
            let (dn, dc, dr) = moment_error(&c, &m);
            // Each side decides the same inequality per pixel centre: only f64
            // rounding (≈ 1e-12 px) separates them.
            assert!(
                dn == 0 && dc < 1e-9 && dr < 1e-9,
                "{what} at {}x{}, {pose:?}, ball {ball:?}, f {focal}: closed {c:?} vs mask {m:?}",
                scene.camera.width_px,
                scene.camera.height_px
            );
        }
        out = Some(closed);
    }
    out.unwrap()
}

/// Whether the full-size ball or goal mask has a pixel on the frame's edge.
fn touches_frame(mask: &[bool], w: usize, h: usize) -> bool {
    (0..w).any(|i| mask[i] || mask[(h - 1) * w + i]) || (0..h).any(|j| mask[j * w] || mask[j * w + w - 1])
}

#[test]
fn ball_partly_behind_the_robot_body() {
    let pose = Pose::new(0.0, 1000.0, 0.0);
    let (b, _) = same_moments(pose, [300.0, 1000.0], 10.0); // touching the body
    // Without the body (1 mm high) more of the ball shows.
    let mut flat = Scene::default();
    flat.robot.height_mm = 1.0;
    let open = Oracle::new(&flat).unwrap().moments(&pose, Vector2::new(300.0, 1000.0), 10.0).unwrap().0;
    assert!(b.count > 0 && b.count < open.count, "hidden {} px vs open {} px", b.count, open.count);
}

#[test]
fn ball_cut_by_the_frame_at_long_focal_lengths() {
    let scene = Scene::default();
    let pose = Pose::new(0.0, 1000.0, std::f64::consts::FRAC_PI_2); // facing +y
    // Ahead (cut at the top edge) and to the left (cut at the left edge).
    for (ball, focal) in [([0.0, 2000.0], 23.0), ([0.0, 1550.0], 30.0), ([-400.0, 1000.0], 40.0)] {
        let (b, _) = same_moments(pose, ball, focal);
        let cam = scene.camera_at(focal).unwrap();
        let mask = omni_keeper::labels::ball_mask(&scene, &cam, &pose, ball);
        assert!(b.count > 0 && touches_frame(&mask, 640, 480), "ball {ball:?} at f {focal} is not cut by the frame");
    }
}

#[test]
fn goal_cut_by_the_frame() {
    let scene = Scene::default();
    for (pose, focal) in
        [(Pose::new(0.0, 1500.0, -std::f64::consts::FRAC_PI_2), 20.0), (Pose::new(900.0, 800.0, 2.0), 30.0)]
    {
        let (_, g) = same_moments(pose, [1500.0, 3000.0], focal);
        let cam = scene.camera_at(focal).unwrap();
        let mask = omni_keeper::labels::goal_mask(&scene, &cam, &pose, None);
        assert!(
            g.count > 0 && touches_frame(&mask, 640, 480),
            "goal from {pose:?} at f {focal} is not cut by the frame"
        );
    }
}

#[test]
fn ball_in_front_of_the_goal() {
    let pose = Pose::new(0.0, 2000.0, -std::f64::consts::FRAC_PI_2); // facing the goal
    let (_, hidden) = same_moments(pose, [100.0, 1000.0], 10.0);
    let (_, open) = same_moments(pose, [1500.0, 3500.0], 10.0);
    assert!(
        hidden.count > 0 && hidden.count < open.count,
        "goal {} px behind the ball vs {} px",
        hidden.count,
        open.count
    );
}

#[test]
fn robot_beside_the_goal_sees_the_far_side_wall_inside() {
    // Beyond a post (|x| > 750 mm) the near wall shows its outside (white)
    // and the far wall its inside through the mouth.
    for pose in [Pose::new(1500.0, 300.0, 3.0), Pose::new(-1200.0, 250.0, 0.3), Pose::new(2000.0, 900.0, 2.5)] {
        let (_, g) = same_moments(pose, [0.0, 2500.0], 10.0);
        assert!(g.count > 0, "no goal seen from {pose:?}");
    }
}

#[test]
fn goal_close_up_floor_and_body_cut_it() {
    // Close to the mouth: rays through its lower part land on the goal's
    // carpet floor, and the body hides the mouth's bottom edge.
    for pose in [Pose::new(0.0, 200.0, 1.0), Pose::new(400.0, 350.0, -2.0), Pose::new(-700.0, 220.0, 0.0)] {
        let (_, g) = same_moments(pose, [1000.0, 2500.0], 10.0);
        assert!(g.count > 0, "no goal seen from {pose:?}");
    }
}

#[test]
fn bad_input_is_an_error_naming_the_value() {
    let oracle = Oracle::new(&small_scene()).unwrap();
    let e = oracle.features(&Pose::new(0.0, 1000.0, 0.0), Vector2::new(0.0, 2000.0), 41.0).unwrap_err().to_string();
    assert!(e.contains("41"), "{e}");
    let e = oracle.features(&Pose::new(0.0, -10.0, 0.0), Vector2::new(0.0, 2000.0), 10.0).unwrap_err().to_string();
    assert!(e.contains("-10"), "{e}");
}

#[test]
fn ball_across_the_goal_line_beside_a_post_hides_behind_the_side_wall() {
    // Found by the random-policy comparison: the ball's part behind the goal
    // line, outside the goal box, is behind the left wall for this viewer
    // (the wall's inside is seen through the mouth in front of it).
    let pose = Pose::new(1680.6693341047549, 393.2404966267639, -2.6793945420300465);
    let (b, g) = same_moments(pose, [-833.1567105972845, 30.060631720237637], 10.348726100293547);
    assert!(b.count > 0 && g.count > 0);
}

#[test]
fn balls_by_a_post_on_the_goal_line_match_the_mask_oracle() {
    // The case the cones cannot settle alone (part of the ball behind the
    // goal line outside the goal box, where a side wall may hide it), on
    // random frames: robots anywhere in front of the goal, balls within a
    // radius of the line beside a post.
    let scene = small_scene();
    let oracle = Oracle::new(&scene).unwrap();
    let (gw, rho) = (scene.goal.width_mm / 2.0, scene.ball.radius_mm);
    let mut rng = StdRng::seed_from_u64(9);
    let mut frames = 0;
    while frames < 600 {
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let ball = Vector2::new(side * (gw + rng.random_range(-rho..2.0 * rho)), rng.random_range(0.0..rho));
        let r = scene.robot.radius_mm;
        let pose =
            Pose::new(rng.random_range(-2000.0..2000.0), rng.random_range(r..2500.0), rng.random_range(-3.2..3.2));
        if (pose.x - ball.x).hypot(pose.y - ball.y) < r + rho {
            continue;
        }
        let focal = rng.random_range(8.0..20.0);
        let (cb, cg) = oracle.moments(&pose, ball, focal).unwrap();
        let (mb, mg) = mask_moments(&scene, &pose, ball, focal);
        for (what, c, m) in [("ball", cb, mb), ("goal", cg, mg)] {
            let (dn, dc, dr) = moment_error(&c, &m);
            assert!(dn == 0 && dc < 1e-9 && dr < 1e-9, "{what}, {pose:?}, ball {ball:?}, f {focal}: {c:?} vs {m:?}");
        }
        frames += 1;
    }
}
