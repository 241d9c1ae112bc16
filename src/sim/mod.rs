//! Field simulation (docs/design.md §7): a ball rolling at the goal and a two-wheel robot.
//!
//! Pure kinematics on the floor plane, world frame of docs/design.md §1 (mm, s, rad): origin
//! at the centre of the goal mouth, `x` along the goal line, `y` into the field.
//! This module knows nothing of images. All numbers come from a [`Scene`]
//! ([`Field::new`]); a step takes all its state explicitly
//! ([`Field::step`]`(&mut World, Action)`), and randomness only enters through
//! the rng handed to [`Field::reset`], so a trial is deterministic for a seed.
//!
//! Model:
//! - Ball: a point of radius `ball.radius_mm` moving at constant velocity; it
//!   starts uniformly on the half circle of radius [`SimConfig::start_radius_mm`]
//!   around the goal centre (`y > 0`) and rolls at `ball.speed_mm_s` towards a
//!   uniform random point of the goal mouth. There is no friction, bounce or
//!   deflection: touching the robot ends the trial.
//! - Robot: differential drive, wheel speeds `±robot.wheel_speed_mm_s` or 0,
//!   track `robot.track_mm`, integrated exactly along its arc each step. Its body
//!   (a disc of `robot.radius_mm`) is kept inside the field, which also keeps it
//!   out of the goal (the goal lies behind the line, `y < 0`).
//! - Events per step, earliest first (a tie goes to the block): the ball touches
//!   the body ([`Outcome::Blocked`]), its centre crosses the goal line inside the
//!   mouth ([`Outcome::Goal`]), its centre leaves the field anywhere else
//!   ([`Outcome::Out`]); otherwise [`Outcome::Timeout`] at the time limit.

use std::f64::consts::PI;

use nalgebra::Vector2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, wrap_pi};
use crate::learn::N_ACTIONS;
pub use crate::scene::SimConfig;
use crate::scene::{Scene, SceneError};

/// What can go wrong in the simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A simulation parameter is impossible.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Rejection sampling found no start with the robot inside the field and
    /// clear of the ball.
    #[error("no valid start found in {tries} tries (robot must lie inside the field and clear of the ball)")]
    NoValidStart { tries: u32 },
    /// A hand-placed start is impossible.
    #[error("invalid start: {reason}")]
    InvalidStart { reason: String },
    /// [`Field::step`] was called on a trial that has already ended.
    #[error("the trial has already ended ({outcome:?})")]
    Finished { outcome: Outcome },
}

/// How a trial stands after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The trial goes on.
    Running,
    /// The ball touched the robot body: success, reward +1.
    Blocked,
    /// The ball's centre crossed the goal line inside the mouth: failure, reward −1.
    Goal,
    /// The ball's centre left the field elsewhere: neither, reward 0.
    Out,
    /// The time limit passed: neither, reward 0.
    Timeout,
}

impl Outcome {
    /// Reward of docs/design.md §9: +1 on a block, −1 on a goal, 0 otherwise.
    pub fn reward(self) -> f64 {
        match self {
            Outcome::Blocked => 1.0,
            Outcome::Goal => -1.0,
            _ => 0.0,
        }
    }

    /// Whether the trial has ended.
    pub fn is_terminal(self) -> bool {
        self != Outcome::Running
    }

    /// `running`, `blocked`, `goal`, `out` or `timeout`, as in the CSV files
    /// and the serialised form.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Running => "running",
            Outcome::Blocked => "blocked",
            Outcome::Goal => "goal",
            Outcome::Out => "out",
            Outcome::Timeout => "timeout",
        }
    }
}

/// Command of one wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wheel {
    /// `+wheel_speed_mm_s`.
    Forward,
    /// 0.
    Stop,
    /// `−wheel_speed_mm_s`.
    Backward,
}

impl Wheel {
    /// The three commands, in index order 0, 1, 2.
    pub const ALL: [Wheel; 3] = [Wheel::Forward, Wheel::Stop, Wheel::Backward];

    /// +1, 0 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Wheel::Forward => 1.0,
            Wheel::Stop => 0.0,
            Wheel::Backward => -1.0,
        }
    }

    /// `fwd`, `stop` or `back`.
    pub fn name(self) -> &'static str {
        match self {
            Wheel::Forward => "fwd",
            Wheel::Stop => "stop",
            Wheel::Backward => "back",
        }
    }

    fn index(self) -> usize {
        match self {
            Wheel::Forward => 0,
            Wheel::Stop => 1,
            Wheel::Backward => 2,
        }
    }
}

/// One of the 9 actions: a command per wheel, held for one step.
///
/// Index `3 · left + right` with forward = 0, stop = 1, backward = 2; so 0 is
/// straight ahead, 4 is standing still, 8 is straight back, 2 (left forward,
/// right back) turns clockwise in place, 6 counter-clockwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Action {
    /// Left wheel command.
    pub left: Wheel,
    /// Right wheel command.
    pub right: Wheel,
}

impl Action {
    /// Both wheels stopped (index 4).
    pub const STOP: Action = Action { left: Wheel::Stop, right: Wheel::Stop };

    /// All 9 actions in index order.
    pub fn all() -> [Action; N_ACTIONS] {
        std::array::from_fn(|i| Action::from_index(i).expect("index < 9"))
    }

    /// The action of index `i` (< [`N_ACTIONS`]).
    pub fn from_index(i: usize) -> Option<Action> {
        (i < N_ACTIONS).then(|| Action { left: Wheel::ALL[i / 3], right: Wheel::ALL[i % 3] })
    }

    /// Dense index in `0..9`.
    pub fn index(self) -> usize {
        3 * self.left.index() + self.right.index()
    }

    /// A short description of the action of index `i`, e.g. `L fwd, R back`
    /// (`invalid action i` for an index ≥ [`N_ACTIONS`]).
    pub fn name_of(i: usize) -> String {
        match Action::from_index(i) {
            Some(a) => format!("L {}, R {}", a.left.name(), a.right.name()),
            None => format!("invalid action {i}"),
        }
    }

    /// Left and right wheel ground speeds (mm/s) at `wheel_speed` (mm/s).
    pub fn wheel_speeds(self, wheel_speed: f64) -> (f64, f64) {
        (self.left.sign() * wheel_speed, self.right.sign() * wheel_speed)
    }
}

/// Differential-drive kinematics, integrated exactly over `dt` (s): with
/// `v = (v_l + v_r)/2` (mm/s) and `ω = (v_r − v_l)/track` (rad/s, CCW) held
/// constant, the robot moves along a circular arc (a straight line if `ω = 0`).
/// Returns the new pose, heading wrapped to (−π, π].
pub fn drive(pose: &Pose, v_left: f64, v_right: f64, track: f64, dt: f64) -> Pose {
    let v = 0.5 * (v_left + v_right);
    let omega = (v_right - v_left) / track;
    let phi0 = pose.heading;
    let phi1 = phi0 + omega * dt;
    let (dx, dy) = if (omega * dt).abs() < 1e-12 {
        (v * dt * phi0.cos(), v * dt * phi0.sin())
    } else {
        let rho = v / omega;
        (rho * (phi1.sin() - phi0.sin()), -rho * (phi1.cos() - phi0.cos()))
    };
    Pose::new(pose.x + dx, pose.y + dy, wrap_pi(phi1))
}

/// The state of one trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Robot pose (mm, rad).
    pub robot: Pose,
    /// Ball centre on the floor plane (mm).
    pub ball: Vector2<f64>,
    /// Ball velocity (mm/s).
    pub ball_velocity: Vector2<f64>,
    /// Steps taken so far.
    pub steps: u32,
    /// How the trial stands.
    pub outcome: Outcome,
}

impl World {
    /// Simulated time since the start (s) at step length `dt` (s).
    pub fn time_s(&self, dt: f64) -> f64 {
        self.steps as f64 * dt
    }
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// How the trial stands after the step.
    pub outcome: Outcome,
    /// [`Outcome::reward`] of this step's outcome.
    pub reward: f64,
}

/// The field, goal, ball and robot parameters of a scene, checked once.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Half the field width (mm): the field spans `x ∈ [−half_width, half_width]`.
    pub half_width: f64,
    /// Field length (mm): `y ∈ [0, length]`.
    pub length: f64,
    /// Half the goal mouth (mm): the mouth spans `x ∈ [−mouth_half, mouth_half]`, `y = 0`.
    pub mouth_half: f64,
    /// Ball radius (mm).
    pub ball_radius: f64,
    /// Ball rolling speed (mm/s).
    pub ball_speed: f64,
    /// Robot body radius (mm).
    pub robot_radius: f64,
    /// Wheel ground speed when driven (mm/s).
    pub wheel_speed: f64,
    /// Wheel track (mm).
    pub track: f64,
    /// Time step (s).
    pub dt: f64,
    /// Steps after which a running trial times out: `⌈time_limit / dt⌉`.
    pub max_steps: u32,
    /// Start circle radius (mm).
    pub start_radius: f64,
}

/// Most tries of the start rejection sampling in [`Field::reset`]; at the
/// defaults about 20 % of draws are rejected, so this is never reached.
pub const MAX_START_TRIES: u32 = 10_000;

impl Field {
    /// Takes the field, goal, ball, robot and sim sections of `scene`. Their
    /// values are checked once, by [`Scene::validate`] (with the `[sim]`
    /// section's [`SimConfig::validate`]); for a scene built by hand that
    /// check runs here too, so a bad value is an error, never a panic.
    pub fn new(scene: &Scene) -> Result<Self, SimError> {
        scene.validate()?;
        let sim = &scene.sim;
        let half_width = scene.field.width_mm / 2.0;
        Ok(Self {
            half_width,
            length: scene.field.length_mm,
            mouth_half: scene.goal.width_mm / 2.0,
            ball_radius: scene.ball.radius_mm,
            ball_speed: scene.ball.speed_mm_s,
            robot_radius: scene.robot.radius_mm,
            wheel_speed: scene.robot.wheel_speed_mm_s,
            track: scene.robot.track_mm,
            dt: sim.dt_s,
            max_steps: sim.max_steps(),
            start_radius: sim.start_radius_mm.unwrap_or(half_width),
        })
    }

    /// Whether the robot body at `(x, y)` (mm) lies wholly inside the field.
    pub fn robot_fits(&self, x: f64, y: f64) -> bool {
        let r = self.robot_radius;
        x.abs() <= self.half_width - r && (r..=self.length - r).contains(&y)
    }

    /// Clamps a robot position (mm) so the body lies inside the field.
    fn clamp_robot(&self, pose: Pose) -> Pose {
        let r = self.robot_radius;
        Pose::new(
            pose.x.clamp(-self.half_width + r, self.half_width - r),
            pose.y.clamp(r, self.length - r),
            pose.heading,
        )
    }

    /// Whether a ball centre (mm) lies on the field.
    fn ball_on_field(&self, b: Vector2<f64>) -> bool {
        b.x.abs() <= self.half_width && (0.0..=self.length).contains(&b.y)
    }

    /// Whether the ball (centre, mm) touches or overlaps the robot body.
    pub fn touching(&self, robot: &Pose, ball: Vector2<f64>) -> bool {
        robot.ground_distance(ball) <= self.robot_radius + self.ball_radius
    }

    /// Velocity (mm/s) of a ball at `ball` rolling at the ball speed towards the
    /// goal-line point `(target_x, 0)` (mm).
    pub fn aim(&self, ball: Vector2<f64>, target_x: f64) -> Vector2<f64> {
        let d = Vector2::new(target_x, 0.0) - ball;
        let n = d.norm();
        if n > 0.0 { d * (self.ball_speed / n) } else { Vector2::zeros() }
    }

    /// A random start (docs/design.md §7): ball angle uniform in (0, π) on the start half
    /// circle; robot area-uniform in the start disc (`r = R·√u`, angle in
    /// [0, π)), heading uniform in [−π, π); the ball aimed at a uniform point of
    /// the mouth. Draws are rejected and redrawn (all of them) while the ball is
    /// off the field, the robot body is not wholly inside the field, or the two
    /// touch. The rng is drawn in a fixed order, so a seed fixes the start.
    pub fn reset<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<World, SimError> {
        let big_r = self.start_radius;
        for _ in 0..MAX_START_TRIES {
            let a_ball: f64 = rng.random_range(0.0..PI);
            let r_robot = big_r * rng.random::<f64>().sqrt();
            let a_robot: f64 = rng.random_range(0.0..PI);
            let heading: f64 = rng.random_range(-PI..PI);
            let target_x: f64 = rng.random_range(-self.mouth_half..=self.mouth_half);
            let ball = Vector2::new(big_r * a_ball.cos(), big_r * a_ball.sin());
            let robot = Pose::new(r_robot * a_robot.cos(), r_robot * a_robot.sin(), heading);
            if a_ball <= 0.0
                || ball.y <= 0.0
                || !self.ball_on_field(ball)
                || !self.robot_fits(robot.x, robot.y)
                || self.touching(&robot, ball)
            {
                continue;
            }
            return Ok(World {
                robot,
                ball,
                ball_velocity: self.aim(ball, target_x),
                steps: 0,
                outcome: Outcome::Running,
            });
        }
        Err(SimError::NoValidStart { tries: MAX_START_TRIES })
    }

    /// A hand-placed start, checked: ball centre on the field (`y > 0`), robot
    /// body inside the field, the two not touching.
    pub fn place(&self, robot: Pose, ball: Vector2<f64>, ball_velocity: Vector2<f64>) -> Result<World, SimError> {
        let bad = |reason: String| Err(SimError::InvalidStart { reason });
        if !(robot.x.is_finite() && robot.y.is_finite() && robot.heading.is_finite()) {
            return bad(format!("robot pose ({}, {}, {}) not finite", robot.x, robot.y, robot.heading));
        }
        if !self.robot_fits(robot.x, robot.y) {
            return bad(format!(
                "robot body at ({}, {}) mm, radius {} mm, not inside the field",
                robot.x, robot.y, self.robot_radius
            ));
        }
        if !(ball.iter().all(|v| v.is_finite()) && ball.y > 0.0 && self.ball_on_field(ball)) {
            return bad(format!("ball at ({}, {}) mm not on the field (y > 0)", ball.x, ball.y));
        }
        if !ball_velocity.iter().all(|v| v.is_finite()) {
            return bad(format!("ball velocity {ball_velocity:?} not finite"));
        }
        if self.touching(&robot, ball) {
            return bad(format!(
                "ball at ({}, {}) mm touches the robot at ({}, {}) mm",
                ball.x, ball.y, robot.x, robot.y
            ));
        }
        Ok(World {
            robot: Pose::new(robot.x, robot.y, wrap_pi(robot.heading)),
            ball,
            ball_velocity,
            steps: 0,
            outcome: Outcome::Running,
        })
    }

    /// Advances `world` by one time step under `action`.
    ///
    /// The robot drives along its exact arc ([`drive`]) and is then clamped into
    /// the field; the ball moves on its straight line. Contact is found with a
    /// swept test on the relative motion over the step (the robot's path taken as
    /// the chord of its arc, which departs from the arc by under 0.1 mm at the
    /// defaults), so a fast step cannot tunnel through the body. The earliest
    /// event of the step wins; the ball is left where it happened.
    pub fn step(&self, world: &mut World, action: Action) -> Result<Step, SimError> {
        if world.outcome.is_terminal() {
            return Err(SimError::Finished { outcome: world.outcome });
        }
        let (vl, vr) = action.wheel_speeds(self.wheel_speed);
        let r0 = world.robot;
        let r1 = self.clamp_robot(drive(&r0, vl, vr, self.track, self.dt));
        let b0 = world.ball;
        let b1 = b0 + world.ball_velocity * self.dt;

        // Earliest event as a fraction of the step in [0, 1].
        let mut event: Option<(f64, Outcome)> = None;
        let mut consider = |t: f64, o: Outcome| {
            if event.is_none_or(|(te, _)| t < te) {
                event = Some((t, o));
            }
        };
        // Swept contact: p(t) = p0 + t·d, first t with |p| ≤ D.
        let p0 = b0 - Vector2::new(r0.x, r0.y);
        let d = (b1 - b0) - Vector2::new(r1.x - r0.x, r1.y - r0.y);
        let reach = self.robot_radius + self.ball_radius;
        let c = p0.norm_squared() - reach * reach;
        if c <= 0.0 {
            consider(0.0, Outcome::Blocked);
        } else {
            let a = d.norm_squared();
            let b = p0.dot(&d);
            let disc = b * b - a * c;
            if a > 0.0 && b < 0.0 && disc >= 0.0 {
                let t = (-b - disc.sqrt()) / a;
                if t <= 1.0 {
                    consider(t, Outcome::Blocked);
                }
            }
        }
        // The ball centre crossing the goal line, the side lines, the far line.
        if b1.y < 0.0 && b0.y >= 0.0 {
            let t = b0.y / (b0.y - b1.y);
            let x = b0.x + t * (b1.x - b0.x);
            let o = if x.abs() <= self.mouth_half { Outcome::Goal } else { Outcome::Out };
            consider(t, o);
        }
        let hw = self.half_width;
        if b1.x.abs() > hw {
            let edge = hw * b1.x.signum();
            let t = ((edge - b0.x) / (b1.x - b0.x)).clamp(0.0, 1.0);
            consider(t, Outcome::Out);
        }
        if b1.y > self.length {
            let t = ((self.length - b0.y) / (b1.y - b0.y)).clamp(0.0, 1.0);
            consider(t, Outcome::Out);
        }

        world.robot = r1;
        world.steps += 1;
        world.outcome = match event {
            Some((t, o)) => {
                world.ball = b0 + (b1 - b0) * t;
                o
            }
            None => {
                world.ball = b1;
                if world.steps >= self.max_steps { Outcome::Timeout } else { Outcome::Running }
            }
        };
        Ok(Step { outcome: world.outcome, reward: world.outcome.reward() })
    }
}

#[cfg(test)]
mod tests;
