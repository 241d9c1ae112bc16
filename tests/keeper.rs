//! The `tiles` keeper (issue 16): its camera cues against SPEC §3's
//! reference table, its file format, and that it learns to block from
//! camera cues alone.

use omni_keeper::env::Observation;
use omni_keeper::scene::Scene;
use omni_keeper::state::{GoalPolar, ImageFeatures, Polar};
use omni_keeper::tiles::cues::{
    ANGLE_RATE, BALL_BEARING, BALL_DISTANCE, BALL_GOAL_ANGLE, CueReader, DISTANCE_RATE, GOAL_DISTANCE, History,
};
use omni_keeper::tiles::file::{TileMeta, load, save};
use omni_keeper::tiles::{TileConfig, TileKeeper};

/// SPEC §3: ball centre (100 mm high) at ground distance R (mm) → image
/// radius at f = 10 mm (px, 640×480), and the f (mm) that puts it at 120 px.
const SPEC_TABLE: [(f64, f64, f64); 4] =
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
fn ball_distance_inverts_the_spec_reference_table() {
    let scene = Scene::default();
    let cues = CueReader::new(&scene);
    for (r_mm, r_px, f_mm) in SPEC_TABLE {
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
    let small = CueReader::new(&scene.resized(160, 120).unwrap());
    assert!((small.ground_distance(103.5 / 4.0, 10.0, 100.0) - cues.ground_distance(103.5, 10.0, 100.0)).abs() < 1e-6);
    // At and above the horizon (124.7 px at f = 10) the distance is capped, never negative.
    let far = cues.ground_distance(130.0, 10.0, 100.0);
    assert!(far >= 4000.0 && far.is_finite(), "{far}");
    assert_eq!(cues.ground_distance(0.0, 10.0, 100.0), 0.0);
}

#[test]
fn rates_come_from_the_oldest_kept_sighting() {
    let scene = Scene::default();
    let cues = CueReader::new(&scene);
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

#[test]
fn keeper_file_round_trips_and_refuses_damage() {
    let scene = Scene::default().resized(160, 120).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("keeper.bin");
    let mut keeper = TileKeeper::new(TileConfig::default(), &scene).unwrap();
    // Some learning, so the weights are not all zero.
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
    let mut slot = keeper.slots(1).remove(0);
    for k in 0..40 {
        let o = obs(Some((28.0 - 0.1 * k as f64, 0.02 * k as f64)), Some((24.0, 3.0)), 10.0);
        keeper.act_learning(&mut slot, &o, 0.5, &mut rng);
        keeper.observe_learning(&mut slot, if k == 39 { 1.0 } else { 0.0 }, k == 39);
    }
    assert!(keeper.updates() > 5 && keeper.weights().iter().any(|&w| w != 0.0));
    let meta = TileMeta { attention: true, trials: 1 };
    save(&path, &keeper, &meta).unwrap();
    let (back, m) = load(&path, &scene).unwrap();
    assert_eq!(m, meta);
    assert_eq!(back.config(), keeper.config());
    assert_eq!(back.weights(), keeper.weights());
    // One flipped weight byte: the checksum refuses it.
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0x40;
    std::fs::write(&path, &bytes).unwrap();
    let e = load(&path, &scene).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");
    // Truncated: the size check names both counts.
    std::fs::write(&path, &bytes[..n - 4]).unwrap();
    let e = load(&path, &scene).unwrap_err().to_string();
    assert!(e.contains("weight bytes"), "{e}");
    // Another version, or a Q-table: refused by the magic line.
    let v2 = String::from_utf8_lossy(&bytes).replacen("tiles v1", "tiles v2", 1);
    std::fs::write(&path, v2.as_bytes()).unwrap();
    let e = load(&path, &scene).unwrap_err().to_string();
    assert!(e.contains("not an omni-keeper tile keeper file of version 1"), "{e}");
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
