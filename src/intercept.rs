//! A hand-written keeper that cheats: it reads the simulator's true positions
//! (no camera, no learning) and drives to where it can meet the ball's path
//! first. It is the upper reference for the learners, showing how much of the
//! task is reachable at all at these speeds (docs/design.md §7 defaults: ball 600 mm/s,
//! wheels 500 mm/s, so the keeper is the slower of the two).
//!
//! Each step, unless the ball's path already passes within reach, it looks
//! along the path `b + v t` (mm, s) up to the goal line for the earliest time
//! `t` at which it could be within reach
//! of the ball (body radius + ball radius, less a margin) having turned in
//! place towards the point and driven straight to it, forwards or backwards
//! (whichever needs the smaller turn). It then steers towards that point:
//! turning in place when far off its bearing, an arc (one wheel driven) when
//! a little off, straight otherwise, and it stops once there. Where no point
//! is reachable in time it goes for the point where the path crosses the goal
//! line.

use std::f64::consts::PI;

use nalgebra::Vector2;

use crate::geometry::wrap_pi;
use crate::sim::{Action, Field, Wheel, World};

/// Share of the reach (body + ball radius) the keeper aims to get inside, so
/// that a small steering error still leaves the ball touching the body.
const REACH_MARGIN: f64 = 0.5;
/// Heading error (rad) above which the keeper turns in place.
const TURN_IN_PLACE: f64 = 0.35;
/// Heading error (rad) above which it drives an arc rather than straight.
const ARC: f64 = 0.08;

/// Heading error towards `d` (mm), driving forwards or backwards, whichever
/// needs less turning: `(error rad, +1 forwards / −1 backwards)`.
fn bearing(heading: f64, d: Vector2<f64>) -> (f64, f64) {
    let e = wrap_pi(d.y.atan2(d.x) - heading);
    if e.abs() <= PI / 2.0 { (e, 1.0) } else { (wrap_pi(e - PI), -1.0) }
}

/// The point (mm) the keeper heads for: the earliest point of the ball's path
/// it can reach in time, else where the path meets the goal line.
pub fn target(field: &Field, world: &World) -> Vector2<f64> {
    let (b, v) = (world.ball, world.ball_velocity);
    let r = &world.robot;
    let p = Vector2::new(r.x, r.y);
    let reach = REACH_MARGIN * (field.robot_radius + field.ball_radius);
    let turn_rate = 2.0 * field.wheel_speed / field.track; // rad/s, in place
    let t_end = if v.y < 0.0 { b.y / -v.y } else { field.max_steps as f64 * field.dt };
    // Already in the way: the path's closest approach before the goal line is
    // within reach, so standing still blocks.
    let vv = v.norm_squared();
    let t_close = if vv > 0.0 { ((p - b).dot(&v) / vv).clamp(0.0, t_end) } else { 0.0 };
    let close = b + v * t_close;
    if (close - p).norm() <= reach {
        return close;
    }
    let mut t = 0.0;
    while t <= t_end {
        let q = b + v * t;
        let d = q - p;
        let dist = (d.norm() - reach).max(0.0);
        let (e, _) = bearing(r.heading, d);
        let need = if dist > 0.0 { e.abs() / turn_rate + dist / field.wheel_speed } else { 0.0 };
        if need <= t {
            return q;
        }
        t += field.dt;
    }
    b + v * t_end
}

/// The action the cheating keeper takes in `world`.
pub fn intercept(field: &Field, world: &World) -> Action {
    let r = &world.robot;
    let d = target(field, world) - Vector2::new(r.x, r.y);
    // The path passes well inside the reach: the ball will run into the body.
    if d.norm() <= REACH_MARGIN * (field.robot_radius + field.ball_radius) {
        return Action::STOP;
    }
    let (e, dir) = bearing(r.heading, d);
    let (f, s, b) = (Wheel::Forward, Wheel::Stop, Wheel::Backward);
    let (drive, turn_ccw) = if dir > 0.0 { (f, true) } else { (b, false) };
    let (left, right) = if e.abs() > TURN_IN_PLACE {
        // In place: right forward, left back turns counter-clockwise.
        if e > 0.0 { (b, f) } else { (f, b) }
    } else if e.abs() > ARC {
        // One wheel driven: forwards, the right wheel turns CCW; backwards,
        // the left wheel does.
        match (e > 0.0, turn_ccw) {
            (true, true) | (false, false) => (s, drive),
            _ => (drive, s),
        }
    } else {
        (drive, drive)
    };
    Action { left, right }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::sim::Outcome;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    fn run(field: &Field, mut w: World) -> Outcome {
        loop {
            let a = intercept(field, &w);
            let s = field.step(&mut w, a).unwrap();
            if s.outcome.is_terminal() {
                return s.outcome;
            }
        }
    }

    #[test]
    fn arcs_turn_the_way_they_should() {
        // Each steering choice, simulated one step, reduces the heading error.
        let field = Field::new(&Scene::default()).unwrap();
        for (heading, goal) in [
            (0.0, (1000.0, 300.0)),
            (0.0, (1000.0, -300.0)),
            (PI, (1000.0, 300.0)),
            (PI, (1000.0, -300.0)),
            (0.0, (0.0, 1000.0)),
            (0.0, (0.0, -1000.0)),
        ] {
            let robot = crate::geometry::Pose::new(0.0, 2000.0, heading);
            let d = Vector2::new(goal.0, goal.1);
            let ball = Vector2::new(goal.0, 2000.0 + goal.1);
            let w = field.place(robot, ball, Vector2::zeros()).unwrap();
            let a = intercept(&field, &w);
            let mut w2 = w.clone();
            field.step(&mut w2, a).unwrap();
            let (e0, _) = bearing(heading, d);
            let moved = Vector2::new(goal.0 - (w2.robot.x - robot.x), goal.1 - (w2.robot.y - robot.y));
            let (e1, _) = bearing(w2.robot.heading, moved);
            assert!(e1.abs() < e0.abs(), "heading {heading}, to {goal:?}: {a:?} error {e0:.3} → {e1:.3}");
        }
    }

    #[test]
    fn a_ball_rolling_at_a_standing_keeper_is_blocked_by_standing() {
        let field = Field::new(&Scene::default()).unwrap();
        let robot = crate::geometry::Pose::new(0.0, 600.0, 0.3);
        let w = field.place(robot, Vector2::new(0.0, 2000.0), field.aim(Vector2::new(0.0, 2000.0), 0.0)).unwrap();
        assert_eq!(intercept(&field, &w), Action::STOP);
        assert_eq!(run(&field, w), Outcome::Blocked);
    }

    #[test]
    fn it_blocks_far_more_than_standing_still() {
        let field = Field::new(&Scene::default()).unwrap();
        let mut rng = StdRng::seed_from_u64(5);
        let n = 1000;
        let (mut blocked, mut still) = (0, 0);
        for _ in 0..n {
            let w = field.reset(&mut rng).unwrap();
            blocked += (run(&field, w.clone()) == Outcome::Blocked) as u32;
            let mut s = w;
            still += loop {
                let st = field.step(&mut s, Action::STOP).unwrap();
                if st.outcome.is_terminal() {
                    break (st.outcome == Outcome::Blocked) as u32;
                }
            };
        }
        eprintln!("intercept blocks {blocked} of {n}, standing still {still}");
        assert!(blocked > 3 * still && blocked as f64 > 0.5 * n as f64, "{blocked} vs {still}");
    }
}
