//! `omnikeeper replay`: the top-down map's coordinate mapping and drawing (no
//! GPU), a whole replay on a hand-made Q-table in oracle mode (frames, GIF,
//! CSV, the same trial as the evaluation), and the command-line errors.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use omni_keeper::app::replay::{CSV_FILE, GIF_FILE, GIF_MAX_FULL_FRAMES, frame_file};
use omni_keeper::app::{ReplayArgs, load_scene, replay};
use omni_keeper::env::{ObsMode, VecEnv};
use omni_keeper::geometry::Pose;
use omni_keeper::learn::{LearnConfig, N_ACTIONS, QMeta, QTable, save_q};
use omni_keeper::plot::{
    BALL_PATH_COLOUR, HEADING_COLOUR, MIN_TOPDOWN_HEIGHT, ROBOT_PATH_COLOUR, TOPDOWN_MARGIN_PX, TOPDOWN_SCALE_STRIP_PX,
    TopDown,
};
use omni_keeper::quantize::Quantizer;
use omni_keeper::scene::Scene;
use omni_keeper::sim::{Action, Field, Outcome};
use omni_keeper::train::{Policy, evaluate};
use rand::SeedableRng;
use rand::rngs::StdRng;

fn rgb(c: [u8; 3]) -> image::Rgb<u8> {
    image::Rgb(c)
}

#[test]
fn topdown_mapping_puts_field_corners_robot_and_ball_at_their_pixels() {
    let scene = Scene::default();
    let td = TopDown::new(&scene, 240);
    // Independently: the field (4110 mm) plus the goal depth (450 mm) fill the
    // 240 px minus the 22 px scale strip and the 6 px bottom margin.
    let s = (240.0 - TOPDOWN_SCALE_STRIP_PX - TOPDOWN_MARGIN_PX) / (4110.0 + 450.0);
    assert!((td.scale - s).abs() < 1e-12, "{} vs {s}", td.scale);
    assert_eq!(td.width_px, (4575.0 * s + 2.0 * TOPDOWN_MARGIN_PX).ceil() as u32);
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9;
    // Far left corner at the origin; world x to the right, y up.
    assert!(close(td.to_px(-2287.5, 4110.0), (TOPDOWN_MARGIN_PX, TOPDOWN_SCALE_STRIP_PX)));
    assert!(close(td.to_px(2287.5, 0.0), (TOPDOWN_MARGIN_PX + 4575.0 * s, TOPDOWN_SCALE_STRIP_PX + 4110.0 * s)));
    // The back of the goal touches the bottom margin.
    assert!((td.to_px(0.0, -450.0).1 - (240.0 - TOPDOWN_MARGIN_PX)).abs() < 1e-9);
    let robot = Pose::new(0.0, 500.0, 90f64.to_radians());
    let ball = [1000.0, 2000.0];
    assert!(close(td.to_px(robot.x, robot.y), (6.0 + 2287.5 * s, 22.0 + 3610.0 * s)));
    assert!(close(td.to_px(ball[0], ball[1]), (6.0 + 3287.5 * s, 22.0 + 2110.0 * s)));

    // The drawing puts them there: robot body colour at the robot's pixel, the
    // ball's colour at the ball's, the heading tick above the robot (heading
    // +y is image-up), the goal blue behind the goal line, carpet elsewhere.
    let robot_path = [Pose::new(-1000.0, 1500.0, 0.0), robot];
    let ball_path = [[1500.0, 3000.0], ball];
    for text in [false, true] {
        let img = td.draw(&robot_path, &ball_path, text).unwrap();
        assert_eq!(img.dimensions(), (td.width_px, td.height_px));
        let at = |x: f64, y: f64| {
            let (u, v) = td.pixel(x, y);
            *img.get_pixel(u as u32, v as u32)
        };
        assert_eq!(at(robot.x, robot.y), rgb(scene.robot.color), "text {text}");
        assert_eq!(at(ball[0], ball[1]), rgb(scene.ball.color));
        assert_eq!(at(0.0, -225.0), rgb(scene.goal.color));
        assert_eq!(at(-1500.0, 3500.0), rgb(scene.field.carpet_color));
        assert_eq!(at(1500.0, 4110.0 + 100.0), rgb(scene.field.floor_color));
        // The 2 px wide tick runs from half the robot's radius (200 mm, ~9.3 px)
        // to 5 px beyond its rim; a 2 px polyline passes within a pixel of
        // each segment's midpoint.
        let near = |x: f64, y: f64, c: [u8; 3]| {
            let (u, v) = td.pixel(x, y);
            (-1..=1).any(|du| (-1..=1).any(|dv| *img.get_pixel((u + du) as u32, (v + dv) as u32) == rgb(c)))
        };
        assert!(near(robot.x, robot.y + 200.0 + 2.0 / s, HEADING_COLOUR), "heading tick");
        assert!(!near(robot.x, robot.y - 200.0 - 2.0 / s, HEADING_COLOUR), "heading tick on the wrong side");
        assert!(near(-500.0, 1000.0, ROBOT_PATH_COLOUR), "robot path");
        assert!(near(1250.0, 2500.0, BALL_PATH_COLOUR), "ball path");
    }
}

/// A hand-made table of the attention-on state space whose greedy action
/// cycles with the state index, so the robot does a bit of everything.
fn hand_made_table(dir: &Path, scene: &Scene, attention: bool) -> (PathBuf, QTable) {
    let n = scene.state.num_states(attention);
    let mut t = QTable::new(n, N_ACTIONS, 0.0);
    for s in 0..n {
        t.values[s * N_ACTIONS + (s * 5 + 1) % N_ACTIONS] = 1.0;
    }
    let path = dir.join("qtable.bin");
    save_q(&path, &t, &QMeta { attention, trials: 0, config: LearnConfig::default() }).unwrap();
    (path, t)
}

/// Length (decisions) and outcome of the greedy oracle trial from `seed`,
/// without rendering.
fn greedy_trial(scene: &Scene, table: &QTable, seed: u64) -> (usize, Outcome) {
    let mut env = VecEnv::new(None, scene, ObsMode::Oracle, true, 1).unwrap();
    env.reset(0, &mut StdRng::seed_from_u64(seed)).unwrap();
    let q = Quantizer::new(&scene.state, true).unwrap();
    let mut prev = None;
    for k in 1.. {
        let f = env.observe().unwrap()[0].features;
        let a = table.greedy(q.quantize(&f, prev.as_ref()));
        prev = Some(f);
        let step = env.step(0, Action::from_index(a).unwrap()).unwrap();
        if step.outcome.is_terminal() {
            return (k, step.outcome);
        }
    }
    unreachable!()
}

fn frames_in(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name().into_string().unwrap();
            n.starts_with("frame_") && n.ends_with(".png")
        })
        .count()
}

#[test]
fn oracle_replay_writes_frames_gif_and_csv_of_the_evaluated_trial() {
    let Some(ctx) = common::gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let obs_scene = load_scene(None).unwrap().resized(160, 120).unwrap();
    let (qtable, table) = hand_made_table(dir.path(), &obs_scene, true);
    let out = dir.path().join("out");
    let mut args = ReplayArgs {
        qtable: Some(qtable),
        run: None,
        seed: 11,
        out: out.clone(),
        scene: None,
        size: (80, 60),
        attention: None,
        obs: Some(ObsMode::Oracle),
        obs_size: None,
        force: false,
    };
    let r = replay(&ctx, &args).unwrap();
    let n = r.rows.len();
    assert!(n >= 2, "{n} frames");
    assert!(r.outcome.is_terminal() && r.rows[n - 1].outcome == r.outcome);
    assert!(r.rows[..n - 1].iter().all(|row| row.outcome == Outcome::Running));
    assert_eq!(r.files, n + 2);
    assert_eq!(frames_in(&out), n);

    // The start is the training distribution's for this seed.
    let field = Field::new(&obs_scene).unwrap();
    let start = field.reset(&mut StdRng::seed_from_u64(11)).unwrap();
    assert_eq!(r.rows[0].robot, start.robot);
    assert_eq!(r.rows[0].ball, [start.ball.x, start.ball.y]);
    // The greedy evaluation of the same start ends the same way (oracle mode is exact).
    let mut env = VecEnv::new(None, &obs_scene, ObsMode::Oracle, true, 1).unwrap();
    let agent = omni_keeper::learn::QLearner::with_table(table.clone(), obs_scene.learning.clone());
    let e = evaluate(&mut env, Some(&agent), Policy::Greedy, &[11]).unwrap();
    let counted = match r.outcome {
        Outcome::Blocked => e.blocked,
        Outcome::Goal => e.goals,
        Outcome::Out => e.out,
        _ => e.timeouts,
    };
    assert_eq!(counted, 1, "{e:?} vs {:?}", r.outcome);
    assert_eq!(greedy_trial(&obs_scene, &table, 11), (n, r.outcome));

    // Frames: the 80x60 omni panel beside the 240 px top-down map, plus the caption strip if any.
    let map = TopDown::new(&obs_scene, MIN_TOPDOWN_HEIGHT);
    let f0 = image::open(out.join(frame_file(0))).unwrap();
    assert_eq!(f0.width(), 80 + 4 + map.width_px);
    assert!(f0.height() == 240 || f0.height() == 240 + 22, "{}", f0.height());

    // The GIF holds every frame (every 2nd of a long replay).
    use image::AnimationDecoder;
    let gif =
        image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(out.join(GIF_FILE)).unwrap()))
            .unwrap();
    let gif_frames = gif.into_frames().collect_frames().unwrap();
    let expected = if n > GIF_MAX_FULL_FRAMES { n.div_ceil(2) } else { n };
    assert_eq!(gif_frames.len(), expected);
    assert_eq!(r.gif_frames, expected);
    assert_eq!(gif_frames[0].buffer().dimensions(), f0.to_rgb8().dimensions());

    // The CSV: a header and one row per frame, the last one terminal.
    let csv = std::fs::read_to_string(out.join(CSV_FILE)).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(
        lines[0].starts_with("frame,t_s,robot_x_mm,robot_y_mm,heading_deg,ball_x_mm,ball_y_mm,focal_mm,action,outcome")
    );
    assert_eq!(lines.len(), n + 1);
    let last: Vec<&str> = lines[n].split(',').collect();
    assert_eq!(last[0], (n - 1).to_string());
    assert!(["blocked", "goal", "out", "timeout"].contains(&last[9]), "{}", lines[n]);
    assert!(lines[1..n].iter().all(|l| l.split(',').nth(9) == Some("running")));
    // Attention on: the focal length follows the ball, so it is not constant.
    assert!(r.rows.iter().any(|row| (row.focal_mm - r.rows[0].focal_mm).abs() > 0.1));
    // Nothing half-written is left behind.
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with('.')));

    // A shorter replay into the same folder leaves no stale frames.
    let short =
        (12..200).find(|&seed| greedy_trial(&obs_scene, &table, seed).0 < n).expect("some start makes a shorter trial");
    args.seed = short;
    // Over an earlier replay only with --force.
    let e = replay(&ctx, &args).unwrap_err().to_string();
    assert!(e.contains("already exists") && e.contains("--force"), "{e}");
    args.force = true;
    let r2 = replay(&ctx, &args).unwrap();
    assert!(r2.rows.len() < n, "seed {short}: {} frames, first replay {n}", r2.rows.len());
    assert_eq!(frames_in(&out), r2.rows.len());
}

fn run(args: &[&str], qtable: &Path, out: &Path) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_omnikeeper"))
        .arg("replay")
        .arg("--qtable")
        .arg(qtable)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn bad_qtables_are_one_line_errors_before_any_gpu_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let check = |(code, err): (Option<i32>, String), what: &str| {
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.starts_with("omnikeeper: error: ") && err.contains(what), "{err}");
    };
    check(run(&[], &dir.path().join("missing.bin"), &out), "not found");
    let junk = dir.path().join("junk.bin");
    std::fs::write(&junk, b"not a table\n\x00\x01").unwrap();
    check(run(&[], &junk, &out), "is not an omni-keeper Q-table");
    // A valid table with one value byte flipped.
    let scene = load_scene(None).unwrap().resized(160, 120).unwrap();
    let (good, _) = hand_made_table(dir.path(), &scene, false);
    let mut bytes = std::fs::read(&good).unwrap();
    *bytes.last_mut().unwrap() ^= 0x40;
    let flipped = dir.path().join("flipped.bin");
    std::fs::write(&flipped, bytes).unwrap();
    check(run(&[], &flipped, &out), "corrupt");
    // An attention-off table replayed with attention on.
    let (n_off, n_on) = (scene.state.num_states(false), scene.state.num_states(true));
    check(
        run(&["--attention", "on"], &good, &out),
        &format!("has {n_off} states × 9 actions, but attention on needs {n_on} states"),
    );
    assert!(!out.exists(), "no output folder for a failed set-up");
}
