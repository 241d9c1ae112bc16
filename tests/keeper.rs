//! The `tiles` keeper: its camera cues against docs/design.md §3's
//! reference table, its saved state (exact resume, damage refused), its
//! evaluation slots, and that it learns to block from camera cues alone.

use omni_keeper::env::{ObsMode, Observation, VecEnv};
use omni_keeper::learn::tiles::cues::{
    ANGLE_RATE, BALL_BEARING, BALL_DISTANCE, BALL_GOAL_ANGLE, CueReader, DISTANCE_RATE, GOAL_DISTANCE, History,
};
use omni_keeper::learn::tiles::{TileConfig, TileKeeper};
use omni_keeper::learn::{Learner, LearnerKind, Percept, new_learner, restore_learner};
use omni_keeper::quantize::{GoalPolar, ImageFeatures, Polar};
use omni_keeper::scene::Scene;
use omni_keeper::train::{Policy, Silent, TrainOptions, evaluate, train};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// docs/design.md §3: ball centre (100 mm high) at ground distance R (mm) → image
/// radius at f = 10 mm (px, 640×480), and the f (mm) that puts it at 120 px.
const BALL_RADIUS_TABLE: [(f64, f64, f64); 4] =
    [(150.0, 43.8, 27.4), (300.0, 69.1, 17.4), (1000.0, 103.5, 11.6), (2000.0, 113.6, 10.6)];

fn obs(ball: Option<(f64, f64)>, goal: Option<(f64, f64)>, focal_mm: f64) -> Observation {
    Observation {
        features: ImageFeatures {
            ball: ball.map(|(r_px, theta_rad)| Polar { r_px, theta_rad }),
            goal: goal.map(|(r_px, theta_rad)| GoalPolar { r_px, theta_rad }),
        },
        focal_mm,
    }
}

#[test]
fn ball_distance_inverts_the_design_reference_table() {
    let scene = Scene::default();
    let cues = CueReader::new(&scene).unwrap();
    for (r_mm, r_px, f_mm) in BALL_RADIUS_TABLE {
        // The table rounds to 0.05 px and 0.05 mm; the tolerance is what that
        // rounding moves the distance by (the slope from a 0.1 px / 0.1 mm step).
        let at_10 = cues.ground_distance(r_px, 10.0, 100.0);
        let slope =
            (cues.ground_distance(r_px + 0.1, 10.0, 100.0) - cues.ground_distance(r_px - 0.1, 10.0, 100.0)) / 0.2;
        assert!((at_10 - r_mm).abs() <= 0.05 * slope.abs() + 1.0, "R {r_mm}: read {at_10:.1} mm at 10 mm focal");
        // Attention control: r held at 120 px, the distance is in f.
        let zoomed = cues.ground_distance(120.0, f_mm, 100.0);
        let slope =
            (cues.ground_distance(120.0, f_mm + 0.1, 100.0) - cues.ground_distance(120.0, f_mm - 0.1, 100.0)) / 0.2;
        assert!((zoomed - r_mm).abs() <= 0.05 * slope.abs() + 1.0, "R {r_mm}: read {zoomed:.1} mm at f {f_mm}");
    }
    // Resolution does not matter: the same ray at 160×120 has a quarter of the radius.
    let small = CueReader::new(&scene.resized(160, 120).unwrap()).unwrap();
    assert!((small.ground_distance(103.5 / 4.0, 10.0, 100.0) - cues.ground_distance(103.5, 10.0, 100.0)).abs() < 1e-6);
    // At and above the horizon (124.7 px at f = 10) the distance is capped, never negative.
    let far = cues.ground_distance(130.0, 10.0, 100.0);
    assert!(far >= 4000.0 && far.is_finite(), "{far}");
    assert_eq!(cues.ground_distance(0.0, 10.0, 100.0), 0.0);
}

#[test]
fn rates_come_from_the_oldest_kept_sighting() {
    let scene = Scene::default();
    let cues = CueReader::new(&scene).unwrap();
    let dt = cues.dt_s();
    let mut h = History::default();
    // Ball straight ahead at 1 m and then 2 px nearer each frame, goal behind; the
    // ball–goal angle turns 0.01 rad per frame.
    for k in 0..6 {
        let o = obs(Some((103.5 - 2.0 * k as f64, 0.01 * k as f64)), Some((95.0, std::f64::consts::PI - 0.1)), 10.0);
        h.push(cues.read(&o.features, o.focal_mm), 4);
    }
    let x = h.inputs(dt);
    assert!((x[BALL_BEARING].unwrap() - 0.05).abs() < 1e-12);
    assert!(
        (x[BALL_GOAL_ANGLE].unwrap() - omni_keeper::geometry::wrap_pi(0.05 - (std::f64::consts::PI - 0.1))).abs()
            < 1e-12
    );
    // Kept 4 frames: the rate spans 3 frame periods.
    assert!((x[ANGLE_RATE].unwrap() - 0.01 / dt).abs() < 1e-9, "{:?}", x[ANGLE_RATE]);
    let d_now = cues.ground_distance(93.5, 10.0, 100.0);
    let d_old = cues.ground_distance(99.5, 10.0, 100.0);
    assert!((x[DISTANCE_RATE].unwrap() - (d_now - d_old) / (3.0 * dt)).abs() < 1e-9);
    assert!(x[DISTANCE_RATE].unwrap() < 0.0, "the ball closes");
    assert!(x[GOAL_DISTANCE].is_some() && x[BALL_DISTANCE].is_some());
    // Ball lost: its inputs are missing, the goal's stays.
    let o = obs(None, Some((95.0, 3.0)), 10.0);
    h.push(cues.read(&o.features, o.focal_mm), 4);
    let x = h.inputs(dt);
    assert!(x[BALL_BEARING].is_none() && x[ANGLE_RATE].is_none() && x[GOAL_DISTANCE].is_some());
    // A fresh trial has no rate yet.
    h.clear();
    let o = obs(Some((100.0, 0.0)), Some((95.0, 3.0)), 10.0);
    h.push(cues.read(&o.features, o.focal_mm), 4);
    let x = h.inputs(dt);
    assert!(x[ANGLE_RATE].is_none() && x[DISTANCE_RATE].is_none() && x[BALL_DISTANCE].is_some());
}

fn frame(k: usize) -> Percept {
    let o =
        obs(Some((28.0 - 0.05 * (k % 50) as f64, 0.02 * (k % 37) as f64)), Some((24.0, 3.0 - 0.01 * k as f64)), 10.0);
    Percept { state: 0, features: o.features, prev: None, focal_mm: o.focal_mm }
}

/// Drives `l` through `n` frames from frame `from` on two slots, a trial ending every 23 frames.
fn drive(l: &mut dyn Learner, from: usize, n: usize, rng: &mut StdRng) {
    for k in from..from + n {
        for slot in 0..2 {
            l.act(slot, &frame(k + slot), 0.3, rng);
            let done = (k + 7 * slot) % 23 == 22;
            l.observe(slot, if done { 1.0 - 2.0 * slot as f64 } else { 0.0 }, done);
        }
    }
}

#[test]
fn a_restored_keeper_continues_exactly_and_damage_is_refused() {
    let scene = Scene::default().resized(160, 120).unwrap();
    let mut whole = new_learner(LearnerKind::Tiles, 1, &scene).unwrap();
    whole.set_slots(2);
    let mut rng = StdRng::seed_from_u64(3);
    // Stop mid-trial (frame 100: both slots hold decisions and traces).
    drive(&mut *whole, 0, 100, &mut rng);
    let saved = whole.snapshot();
    assert!(whole.updates() > 20, "{} updates", whole.updates());
    let mut resumed = restore_learner(&saved, &scene).unwrap();
    assert_eq!(resumed.snapshot(), saved, "restoring changes nothing");
    let mut rng2 = rng.clone();
    drive(&mut *whole, 100, 60, &mut rng);
    drive(&mut *resumed, 100, 60, &mut rng2);
    assert_eq!(resumed.snapshot(), whole.snapshot(), "the resumed keeper diverged");
    // A cut body, a body of another coder's size, and a saved trial whose
    // tiles do not fit the coder are refused by name.
    let mut cut = saved.clone();
    cut.body.truncate(cut.body.len() - 4);
    let e = restore_learner(&cut, &scene).err().expect("cut body refused").to_string();
    assert!(e.contains("weight bytes") && e.contains("tiles"), "{e}");
    let mut other = saved.clone();
    other.meta["config"]["tilings"] = 4.into();
    let e = restore_learner(&other, &scene).err().expect("other coder refused").to_string();
    assert!(e.contains("weight bytes"), "{e}");
    let mut wild = saved.clone();
    let slots = wild.meta["slots"].as_array_mut().unwrap();
    let held = slots.iter_mut().find(|s| !s["held"].is_null()).expect("a held decision");
    held["held"]["tiles"][0] = u32::MAX.into();
    let e = restore_learner(&wild, &scene).err().expect("wild tile refused").to_string();
    assert!(e.contains("does not fit"), "{e}");
    let mut nan = saved.clone();
    nan.body[..4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(restore_learner(&nan, &scene).err().expect("NaN refused").to_string().contains("weight 0 is NaN"));
}

#[test]
fn evaluation_slots_run_the_trained_policy_apart_from_training() {
    let scene = Scene::default().resized(160, 120).unwrap();
    let mut l = new_learner(LearnerKind::Tiles, 1, &scene).unwrap();
    l.set_slots(2);
    drive(&mut *l, 0, 200, &mut StdRng::seed_from_u64(4));
    let before = l.snapshot();
    // Evaluation holds each decision for hold_frames frames, per slot, and
    // neither learns nor touches the training slots.
    let hold = TileConfig::default().hold_frames as usize;
    let actions: Vec<usize> = (0..3 * hold).map(|k| l.greedy_in(1, &frame(k))).collect();
    for c in actions.chunks(hold) {
        assert!(c.iter().all(|&a| a == c[0]), "{actions:?}");
    }
    l.greedy_done(1);
    let again: Vec<usize> = (0..3 * hold).map(|k| l.greedy_in(1, &frame(k))).collect();
    assert_eq!(actions, again, "a finished evaluation trial leaves no memory");
    assert_eq!(l.snapshot(), before);
}

/// The keeper's claim in small: from camera cues alone (oracle features, which agree
/// with image mode), a short training run blocks clearly more than standing
/// still on the same starts. The full result (≥ 0.60 on 1000 starts in
/// image mode) is README's; this pins that the learner learns at all.
#[test]
fn a_short_run_blocks_more_than_standing_still() {
    let scene = Scene::default().resized(160, 120).unwrap();
    let mut env = VecEnv::new(None, &scene, ObsMode::Oracle, true, 32).unwrap();
    let mut eval_env = VecEnv::new(None, &scene, ObsMode::Oracle, true, 32).unwrap();
    let opts = TrainOptions { trials: 3000, seed: 11, eval_every: 3000, eval_trials: 300 };
    let learner = new_learner(LearnerKind::Tiles, 1, &scene).unwrap();
    let trained = train(&mut env, &mut eval_env, &opts, learner, None, &mut Silent).unwrap();
    let starts: Vec<u64> = (0..300).map(|k| 0x5eed_0016 + k).collect();
    let learned = evaluate(&mut eval_env, Some(&*trained.learner), Policy::Greedy, &starts).unwrap();
    let still = evaluate(&mut eval_env, None, Policy::StandStill, &starts).unwrap();
    // 300 starts: a 95 % interval is about ±0.05 wide at these rates; the
    // margin asks for the learned interval to sit above standing still's.
    let (lo, _) = learned.success_ci95();
    let (_, hi) = still.success_ci95();
    assert!(
        lo > hi,
        "learned {:.3} (lower bound {lo:.3}) vs standing still {:.3} (upper {hi:.3})",
        learned.success_rate(),
        still.success_rate()
    );
}

#[test]
fn bad_settings_are_named() {
    let scene = Scene::default();
    let c = TileConfig { lambda: 1.5, ..TileConfig::default() };
    assert!(TileKeeper::new(c, &scene).unwrap_err().to_string().contains("lambda = 1.5"));
    let c = TileConfig { hold_frames: 0, ..TileConfig::default() };
    assert!(TileKeeper::new(c, &scene).unwrap_err().to_string().contains("hold_frames"));
    let c = TileConfig { tilings: 40, ..TileConfig::default() };
    assert!(TileKeeper::new(c, &scene).unwrap_err().to_string().contains("tilings"));
}
