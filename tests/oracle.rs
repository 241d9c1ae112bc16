//! The closed-form oracle against the ray-traced pixel-mask oracle: the same
//! quantized states on random-policy steps (attention on and off), the mask
//! moments by size class, and the hard cases one by one.

use nalgebra::Vector2;
use omni_keeper::env::{ObsMode, VecEnv};
use omni_keeper::geometry::Pose;
use omni_keeper::labels::{MaskMoments, ball_moments, goal_moments};
use omni_keeper::oracle::Oracle;
use omni_keeper::scene::Scene;
use omni_keeper::sim::Action;
use omni_keeper::state::{ImageFeatures, Quantizer};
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
    }
}
