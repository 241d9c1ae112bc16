use super::*;
use rand::SeedableRng;
use rand::rngs::StdRng;

fn field() -> Field {
    Field::new(&Scene::default()).unwrap()
}

/// Runs `world` to its end under a fixed action; returns outcome and steps.
fn run(f: &Field, w: &mut World, a: Action) -> Outcome {
    loop {
        let s = f.step(w, a).unwrap();
        if s.outcome.is_terminal() {
            return s.outcome;
        }
    }
}

#[test]
fn defaults_derive_the_start_radius_from_the_field_width() {
    let f = field();
    assert_eq!(f.start_radius, 2287.5);
    assert_eq!(f.max_steps, 300);
}

#[test]
fn ball_starts_on_the_half_circle_robot_inside_it() {
    let f = field();
    let mut rng = StdRng::seed_from_u64(7);
    let n = 2000;
    let (mut sum, mut q1, mut q2) = (0.0, 0, 0);
    for _ in 0..n {
        let w = f.reset(&mut rng).unwrap();
        // 1e-9 mm: f64 rounding of R·(cos, sin).
        assert!((w.ball.norm() - 2287.5).abs() < 1e-9, "{:?}", w.ball);
        assert!(w.ball.y > 0.0);
        let ang = w.ball.y.atan2(w.ball.x);
        assert!(ang > 0.0 && ang < PI);
        sum += ang;
        if ang < PI / 2.0 {
            q1 += 1
        } else {
            q2 += 1
        }
        let rp = Vector2::new(w.robot.x, w.robot.y);
        assert!(rp.norm() <= 2287.5 && f.robot_fits(rp.x, rp.y));
        assert!(!f.touching(&w.robot, w.ball));
        assert!((w.ball_velocity.norm() - 600.0).abs() < 1e-9);
        // Aimed into the mouth: the line meets y = 0 within |x| ≤ 750.
        let t = w.ball.y / -w.ball_velocity.y;
        assert!(t > 0.0 && (w.ball.x + t * w.ball_velocity.x).abs() <= 750.0 + 1e-6);
    }
    let mean = sum / n as f64;
    // Uniform on (0, π): sd of the mean = π/√12/√2000 ≈ 0.020 rad; allow 5 sd.
    assert!((mean - PI / 2.0).abs() < 0.1, "mean angle {mean}");
    // Each quarter holds 1000 ± 22 (1 sd); allow far more.
    assert!(q1 > 850 && q2 > 850, "quarters {q1} {q2}");
}

#[test]
fn robot_start_is_area_uniform() {
    // Area-uniform in a disc: P(r < R/√2) = 1/2 before rejection. The
    // rejections (field edges, ball contact) remove a little more of the
    // outer ring, so the inner share lies slightly above one half.
    let f = field();
    let mut rng = StdRng::seed_from_u64(11);
    let n = 4000;
    let inner = (0..n)
        .filter(|_| {
            let w = f.reset(&mut rng).unwrap();
            w.robot.x.hypot(w.robot.y) < 2287.5 / 2f64.sqrt()
        })
        .count();
    let share = inner as f64 / n as f64;
    assert!((0.47..0.62).contains(&share), "inner share {share}");
}

#[test]
fn stationary_robot_on_the_path_blocks() {
    let f = field();
    let ball = Vector2::new(0.0, 2000.0);
    let mut w = f.place(Pose::new(0.0, 800.0, 0.3), ball, f.aim(ball, 0.0)).unwrap();
    assert_eq!(run(&f, &mut w, Action::STOP), Outcome::Blocked);
    // Contact at centre distance 300 mm: ball centre at y = 1100 (± one
    // step of travel is ruled out by the swept test; 1e-6 mm rounding).
    assert!((w.ball.y - 1100.0).abs() < 1e-6, "{:?}", w.ball);
    assert_eq!(Outcome::Blocked.reward(), 1.0);
}

#[test]
fn a_fast_ball_does_not_tunnel_through_the_robot() {
    // 30 m/s moves the ball 1 m per step, far more than the 600 mm contact
    // chord; a test of the end positions only would miss the robot.
    let f = field();
    let ball = Vector2::new(0.0, 3000.0);
    let mut w = f.place(Pose::new(0.0, 1500.0, 0.0), ball, Vector2::new(0.0, -30_000.0)).unwrap();
    assert_eq!(run(&f, &mut w, Action::STOP), Outcome::Blocked);
    assert!((w.ball.y - 1800.0).abs() < 1e-6);
}

#[test]
fn empty_goal_concedes() {
    let f = field();
    let ball = Vector2::new(1500.0, 1500.0);
    let mut w = f.place(Pose::new(-1800.0, 3500.0, 0.0), ball, f.aim(ball, 300.0)).unwrap();
    let o = run(&f, &mut w, Action::STOP);
    assert_eq!(o, Outcome::Goal);
    assert_eq!(o.reward(), -1.0);
    // The ball is left on the line at its target.
    assert!(w.ball.y.abs() < 1e-9 && (w.ball.x - 300.0).abs() < 1e-6);
    // Roll of √(1200² + 1500²) ≈ 1921 mm at 20 mm per step: 97 steps.
    assert_eq!(w.steps, 97);
}

#[test]
fn ball_leaving_by_the_side_or_past_the_post_is_out() {
    let f = field();
    let robot = Pose::new(0.0, 3000.0, 0.0);
    let ball = Vector2::new(1500.0, 1000.0);
    let mut w = f.place(robot, ball, Vector2::new(600.0, 0.0)).unwrap();
    assert_eq!(run(&f, &mut w, Action::STOP), Outcome::Out);
    assert!((w.ball.x - 2287.5).abs() < 1e-9);
    // Crossing the goal line beside the mouth.
    let mut w = f.place(robot, ball, f.aim(ball, 1200.0)).unwrap();
    assert_eq!(run(&f, &mut w, Action::STOP), Outcome::Out);
    assert_eq!(Outcome::Out.reward(), 0.0);
}

#[test]
fn a_still_ball_times_out() {
    let f = field();
    let mut w = f.place(Pose::new(0.0, 500.0, 0.0), Vector2::new(1000.0, 2000.0), Vector2::zeros()).unwrap();
    assert_eq!(run(&f, &mut w, Action::STOP), Outcome::Timeout);
    assert_eq!(w.steps, 300);
    assert!((w.time_s(f.dt) - 10.0).abs() < 1e-9);
    assert!(matches!(f.step(&mut w, Action::STOP), Err(SimError::Finished { .. })));
}

#[test]
fn same_seed_same_trial() {
    let f = field();
    let play = |seed: u64| {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut w = f.reset(&mut rng).unwrap();
        let mut trace = vec![w.clone()];
        while !w.outcome.is_terminal() {
            let a = Action::from_index(rng.random_range(0..N_ACTIONS)).unwrap();
            f.step(&mut w, a).unwrap();
            trace.push(w.clone());
        }
        trace
    };
    assert_eq!(play(42), play(42));
    assert_ne!(play(42), play(43));
}

#[test]
fn both_wheels_forward_drive_straight_at_wheel_speed() {
    let f = field();
    let mut w = f.place(Pose::new(0.0, 1000.0, 0.5), Vector2::new(2000.0, 3500.0), Vector2::zeros()).unwrap();
    let a = Action { left: Wheel::Forward, right: Wheel::Forward };
    assert_eq!(a.index(), 0);
    for _ in 0..30 {
        f.step(&mut w, a).unwrap();
    }
    // 1 s at 500 mm/s along heading 0.5 rad.
    assert!((w.robot.x - 500.0 * 0.5f64.cos()).abs() < 1e-9);
    assert!((w.robot.y - 1000.0 - 500.0 * 0.5f64.sin()).abs() < 1e-9);
    assert!((w.robot.heading - 0.5).abs() < 1e-12);
    let back = Action { left: Wheel::Backward, right: Wheel::Backward };
    let p = drive(&w.robot, -500.0, -500.0, 300.0, 1.0);
    assert!((p.x - (w.robot.x - 500.0 * 0.5f64.cos())).abs() < 1e-9);
    assert_eq!(back.index(), 8);
}

#[test]
fn opposite_wheels_turn_in_place() {
    let f = field();
    let start = Pose::new(0.0, 1000.0, 0.0);
    let mut w = f.place(start, Vector2::new(2000.0, 3500.0), Vector2::zeros()).unwrap();
    // Left back, right forward: CCW at 2·500/300 = 10/3 rad/s.
    let ccw = Action { left: Wheel::Backward, right: Wheel::Forward };
    f.step(&mut w, ccw).unwrap();
    assert!((w.robot.heading - 10.0 / 3.0 / 30.0).abs() < 1e-12);
    assert!((w.robot.x - start.x).abs() < 1e-12 && (w.robot.y - start.y).abs() < 1e-12);
    let cw = Action { left: Wheel::Forward, right: Wheel::Backward };
    let p = drive(&start, 500.0, -500.0, 300.0, 0.3);
    assert!((p.heading + 1.0).abs() < 1e-12);
    assert_eq!((ccw.index(), cw.index()), (6, 2));
}

#[test]
fn one_wheel_traces_the_exact_arc() {
    // Right wheel only: pivot on the left wheel, radius track/2 = 150 mm
    // about the centre; a quarter turn takes (π/2)/(500/300) s.
    let t = (PI / 2.0) / (500.0 / 300.0);
    let p = drive(&Pose::new(0.0, 0.0, 0.0), 0.0, 500.0, 300.0, t);
    assert!((p.x - 150.0).abs() < 1e-9 && (p.y - 150.0).abs() < 1e-9, "{p:?}");
    assert!((p.heading - PI / 2.0).abs() < 1e-12);
}

#[test]
fn robot_stays_in_the_field_and_out_of_the_goal() {
    let f = field();
    let mut w = f.place(Pose::new(0.0, 400.0, -PI / 2.0), Vector2::new(2000.0, 3500.0), Vector2::zeros()).unwrap();
    for _ in 0..60 {
        f.step(&mut w, Action::from_index(0).unwrap()).unwrap();
    }
    assert_eq!(w.robot.y, 200.0);
}

#[test]
fn the_nine_actions_are_distinct_and_indexed() {
    let all = Action::all();
    for (i, a) in all.iter().enumerate() {
        assert_eq!(a.index(), i);
    }
    assert_eq!(all[4], Action::STOP);
    assert!(Action::from_index(9).is_none());
}

#[test]
fn bad_parameters_are_named() {
    let mut s = Scene::default();
    s.sim.dt_s = 0.0;
    let e = Field::new(&s).unwrap_err().to_string();
    assert!(e.contains("sim.dt_s"), "{e}");
    let f = field();
    let e = f.place(Pose::new(0.0, 100.0, 0.0), Vector2::new(0.0, 1000.0), Vector2::zeros()).unwrap_err();
    assert!(matches!(e, SimError::InvalidStart { .. }));
}
