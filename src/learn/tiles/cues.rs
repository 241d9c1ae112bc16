//! What the camera tells the tile learner: ball and goal bearings and ground
//! distances read from one frame's image features and the focal length it
//! was taken with, and their rates of change over the last few frames.
//!
//! A distance is the inverse of the mirror projection (docs/design.md §2, eq. 1): the
//! image radius `r` (px) at focal length `f` (mm) gives the camera ray's
//! elevation `tan γ = f / (r · pitch)`, eq. 1 inverted gives the scene
//! elevation `α` from the mirror focus, and a point at known height `z` (the
//! ball's centre, the goal's foot on the floor) then lies at ground distance
//! `R = (z − z_F) / tan α` from the robot axis, `z_F` the focus height. With
//! attention control the servo holds `r` near its target and the distance is
//! carried by `f`; the same formula reads it either way. No world state is
//! used: only a frame's [`ImageFeatures`], its focal length and camera
//! constants of the scene.
//!
//! For a mirror that eq. 1 does not describe (docs/design.md §10; coaxial
//! only) the same reading comes from a radial table of the traced camera:
//! the scene ray of the image radius `r` at focal length `f` depends on
//! `r / f` alone (the pinhole's ray scales with `f`, a telecentric lens's
//! magnification too), so one table of rays over `r / f`, interpolated
//! linearly, meets the height `z` wherever the ray leaves the mirror.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::geometry::{Mirror, wrap_pi};
use crate::optics::Optics;
use crate::quantize::ImageFeatures;
use crate::scene::{Scene, SceneError};

/// Number of continuous inputs of the tile coder ([`Inputs`]).
pub const N_INPUTS: usize = 6;

/// Input index: ball bearing θ_b (rad, CCW from the robot's heading, periodic).
pub const BALL_BEARING: usize = 0;
/// Input index: ball bearing minus goal bearing, wrapped (rad, periodic); ±π
/// puts the robot on the line between ball and goal.
pub const BALL_GOAL_ANGLE: usize = 1;
/// Input index: ball ground distance (mm).
pub const BALL_DISTANCE: usize = 2;
/// Input index: goal ground distance (mm), to the goal's nearest seen point.
pub const GOAL_DISTANCE: usize = 3;
/// Input index: rate of the ball–goal angle (rad/s): the ball drifting
/// across the line of sight, free of the robot's own turning.
pub const ANGLE_RATE: usize = 4;
/// Input index: rate of the ball distance (mm/s), negative when it closes.
pub const DISTANCE_RATE: usize = 5;

/// Names of the inputs, by index, as the config and README spell them.
pub const INPUT_NAMES: [&str; N_INPUTS] =
    ["ball_bearing", "ball_goal_angle", "ball_distance", "goal_distance", "angle_rate", "distance_rate"];

/// One value per input; `None` where the frame does not show it (ball or
/// goal not seen, no earlier sighting for a rate).
pub type Inputs = [Option<f64>; N_INPUTS];

/// Polar position on the floor, robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sighting {
    /// Bearing (rad), CCW from the robot's heading, in (−π, π].
    pub bearing_rad: f64,
    /// Ground distance from the robot axis (mm).
    pub distance_mm: f64,
}

/// One frame, as positions.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Cue {
    pub ball: Option<Sighting>,
    pub goal: Option<Sighting>,
}

/// Reads [`Cue`]s from observations with the scene's camera constants.
#[derive(Debug, Clone, PartialEq)]
pub struct CueReader {
    mirror: Mirror,
    /// The traced camera's rays where eq. 1 does not hold.
    table: Option<RadialTable>,
    /// Pixel pitch at the training resolution (mm).
    pitch_mm: f64,
    /// Height of the ball's centre (mm): the ball radius.
    ball_z_mm: f64,
    /// Distances are capped here (mm): the field diagonal; a ray at or above
    /// the horizon reads as this far.
    max_mm: f64,
    /// Seconds per frame.
    dt_s: f64,
}

/// Scene rays of a coaxial traced camera by image radius per mm of focal
/// length: entry `k` is the ray at `r / f = k · step` (px/mm), as (origin's
/// distance from the axis, origin's height, direction's outward and up
/// components; mm and unit), `None` past the mirror.
#[derive(Debug, Clone, PartialEq)]
struct RadialTable {
    step: f64,
    rays: Vec<Option<[f64; 4]>>,
}

impl RadialTable {
    const ENTRIES: usize = 2048;

    fn of(scene: &Scene) -> Result<Self, SceneError> {
        let f = scene.camera.focal_mm;
        let cam = scene.mirror_camera(f)?;
        let (cx, cy) = Optics::centre(&cam);
        let r_max = cam.rim_radius_px().min(4.0 * f64::from(cam.width + cam.height));
        let step = r_max / f / (Self::ENTRIES - 1) as f64;
        // Image-up is the heading: these rays lie in the robot's x–z plane.
        let rays = (0..Self::ENTRIES)
            .map(|k| cam.pixel_ray(cx, cy - k as f64 * step * f).map(|r| [r.origin.x, r.origin.z, r.dir.x, r.dir.z]))
            .collect();
        Ok(Self { step, rays })
    }

    /// Ground distance (mm) of a point at height `z` seen at `r / f = q`.
    fn ground_distance(&self, q: f64, z: f64) -> Option<f64> {
        let x = q / self.step;
        let k = x.floor() as usize;
        let (a, b) = (self.rays.get(k).copied().flatten()?, self.rays.get(k + 1).copied().flatten()?);
        let w = x - k as f64;
        let [o_r, o_z, d_r, d_z]: [f64; 4] = std::array::from_fn(|i| a[i] + w * (b[i] - a[i]));
        (d_z < 0.0 && z < o_z).then(|| o_r + (z - o_z) / d_z * d_r)
    }
}

impl CueReader {
    /// The reader of `scene`'s camera; a coaxial mirror where eq. 1 does not hold.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        let table = if scene.is_eq1() { None } else { Some(RadialTable::of(scene)?) };
        Ok(Self {
            table,
            mirror: scene.mirror(),
            pitch_mm: scene.camera.pixel_pitch_mm,
            ball_z_mm: scene.ball.radius_mm,
            max_mm: scene.field.width_mm.hypot(scene.field.length_mm),
            dt_s: scene.sim.dt_s,
        })
    }

    /// Seconds per frame (for rates).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Ground distance (mm) of a point at height `z_mm` seen at image radius
    /// `r_px` with focal length `focal_mm` (module doc), in `[0, max]`.
    pub fn ground_distance(&self, r_px: f64, focal_mm: f64, z_mm: f64) -> f64 {
        if r_px.is_nan() || r_px <= 0.0 {
            return 0.0;
        }
        if let Some(t) = &self.table {
            let d = t.ground_distance(r_px / focal_mm, z_mm).unwrap_or(self.max_mm);
            return d.clamp(0.0, self.max_mm);
        }
        let tan_g = focal_mm / (r_px * self.pitch_mm);
        let tan_a = self.mirror.tan_alpha_from_tan_gamma(tan_g);
        let z_focus = self.mirror.height + self.mirror.c();
        if tan_a >= 0.0 || z_mm >= z_focus {
            return self.max_mm;
        }
        ((z_mm - z_focus) / tan_a).clamp(0.0, self.max_mm)
    }

    /// The ball and goal positions of a frame with `features`, taken at
    /// focal length `focal_mm`.
    pub fn read(&self, features: &ImageFeatures, focal_mm: f64) -> Cue {
        let f = focal_mm;
        Cue {
            ball: features.ball.map(|b| Sighting {
                bearing_rad: b.theta_rad,
                distance_mm: self.ground_distance(b.r_px, f, self.ball_z_mm),
            }),
            goal: features
                .goal
                .map(|g| Sighting { bearing_rad: g.theta_rad, distance_mm: self.ground_distance(g.r_px, f, 0.0) }),
        }
    }
}

/// The last few frames' cues of one trial, newest first.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    cues: VecDeque<Cue>,
}

impl History {
    /// Adds this frame's cue, keeping `keep` frames (at least 1).
    pub fn push(&mut self, cue: Cue, keep: usize) {
        self.cues.push_front(cue);
        self.cues.truncate(keep.max(1));
    }

    /// Forgets the trial.
    pub fn clear(&mut self) {
        self.cues.clear();
    }

    /// The tile coder's inputs for the newest frame. Rates compare it with
    /// the oldest kept frame that shows what they need (ball, and goal for
    /// the angle), over the frames between; `dt_s` is the frame period.
    pub fn inputs(&self, dt_s: f64) -> Inputs {
        let mut x = [None; N_INPUTS];
        let Some(now) = self.cues.front() else { return x };
        let angle = |c: &Cue| Some(wrap_pi(c.ball?.bearing_rad - c.goal?.bearing_rad));
        if let Some(b) = now.ball {
            x[BALL_BEARING] = Some(b.bearing_rad);
            x[BALL_DISTANCE] = Some(b.distance_mm);
            let back = self.cues.iter().enumerate().skip(1).rev();
            if let Some((k, old)) = back.clone().find(|(_, c)| c.ball.is_some()) {
                let ob = old.ball.expect("found with a ball");
                x[DISTANCE_RATE] = Some((b.distance_mm - ob.distance_mm) / (k as f64 * dt_s));
            }
            if let Some(a) = angle(now) {
                x[BALL_GOAL_ANGLE] = Some(a);
                if let Some((k, a0)) = back.filter_map(|(k, c)| angle(c).map(|a0| (k, a0))).next() {
                    x[ANGLE_RATE] = Some(wrap_pi(a - a0) / (k as f64 * dt_s));
                }
            }
        }
        if let Some(g) = now.goal {
            x[GOAL_DISTANCE] = Some(g.distance_mm);
        }
        x
    }
}
