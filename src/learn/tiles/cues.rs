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
//! For a coaxial mirror that eq. 1 does not describe (docs/design.md §10)
//! the same reading comes from a radial table of the traced camera:
//! the scene ray of the image radius `r` at focal length `f` depends on
//! `r / f` alone (the pinhole's ray scales with `f`, a telecentric lens's
//! magnification too), so one table of rays over `r / f`, interpolated
//! linearly, meets the height `z` wherever the ray leaves the mirror.
//!
//! Any other camera (a mirror offset or tilted against the camera, a
//! calibrated camera: its image need not be radial, and image angles are
//! not bearings) is read in two dimensions: the feature's polar position
//! about the principal point is its pixel `u = c_x − r sin θ`, `v = c_y − r cos θ`
//! (docs/design.md §3), the camera at the frame's focal length gives that
//! pixel's robot-frame ray ([`Optics::robot_ray`]), and the ray meets the
//! height `z` at a floor point whose polar coordinates in the robot frame
//! are both the distance and the bearing.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::geometry::{Mirror, wrap_pi};
use crate::optics::{Optics, SceneCamera};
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
    /// How image positions become floor positions.
    inverse: Inverse,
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

/// How a [`CueReader`] inverts the camera (module doc).
#[derive(Debug, Clone, PartialEq)]
enum Inverse {
    /// Eq. 1 inverted: the default camera.
    Eq1,
    /// The radial table of a coaxial traced mirror.
    Radial(RadialTable),
    /// Each pixel's own ray, of this camera at another focal length: a
    /// misaligned mirror, or any camera not radial about the image centre.
    Rays(Box<SceneCamera>),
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
    /// The reader of `scene`'s camera, at `scene`'s image size: eq. 1, a
    /// coaxial mirror's radial table, or any other camera's rays.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        let inverse = if scene.is_eq1() {
            Inverse::Eq1
        } else {
            match scene.optics(scene.camera.focal_mm)? {
                SceneCamera::Traced(c) if c.aligned() => Inverse::Radial(RadialTable::of(scene)?),
                SceneCamera::Eq1(_) => Inverse::Eq1,
                cam => Inverse::Rays(Box::new(cam)),
            }
        };
        Ok(Self {
            inverse,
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
    /// `r_px` with focal length `focal_mm` (module doc), in `[0, max]`. A
    /// camera read by its rays ([`CueReader::sighting`]) is read here along
    /// image-up (`θ = 0`).
    pub fn ground_distance(&self, r_px: f64, focal_mm: f64, z_mm: f64) -> f64 {
        if let Inverse::Rays(cam) = &self.inverse {
            return self.by_ray(cam, r_px, 0.0, focal_mm, z_mm).distance_mm;
        }
        if r_px.is_nan() || r_px <= 0.0 {
            return 0.0;
        }
        if let Inverse::Radial(t) = &self.inverse {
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

    /// Where a point at height `z_mm` (mm) lies on the floor, seen at image
    /// position `(r_px, theta_rad)` (px, rad; about the image centre, CCW
    /// from image-up) with focal length `focal_mm` (mm): the image angle as
    /// the bearing and [`CueReader::ground_distance`] for a radial camera
    /// (eq. 1, a coaxial mirror), the pixel's ray for any other.
    pub fn sighting(&self, r_px: f64, theta_rad: f64, focal_mm: f64, z_mm: f64) -> Sighting {
        match &self.inverse {
            Inverse::Rays(cam) => self.by_ray(cam, r_px, theta_rad, focal_mm, z_mm),
            Inverse::Eq1 | Inverse::Radial(_) => {
                Sighting { bearing_rad: theta_rad, distance_mm: self.ground_distance(r_px, focal_mm, z_mm) }
            }
        }
    }

    /// [`CueReader::sighting`] through the ray of the pixel at `(r_px,
    /// theta_rad)` of `base` at focal length `focal_mm`. A ray at or above
    /// the horizon reads as the cap along its own bearing; a pixel with no
    /// ray (the holder) as the cap along the image angle; a position that is
    /// not a number as distance 0, as the other paths read it.
    fn by_ray(&self, base: &SceneCamera, r_px: f64, theta_rad: f64, focal_mm: f64, z_mm: f64) -> Sighting {
        if r_px.is_nan() || r_px < 0.0 || !theta_rad.is_finite() {
            return Sighting { bearing_rad: theta_rad, distance_mm: 0.0 };
        }
        let cam = base.at_focal(focal_mm);
        // Features are about the principal point: the image centre of a
        // mirror camera, a calibrated camera's own (docs/design.md §10.1).
        let (cx, cy) = Optics::centre(&cam);
        let (s, c) = theta_rad.sin_cos();
        let (u, v) = (cx - r_px * s, cy - r_px * c);
        let Some((o, d)) = cam.robot_ray(u, v) else {
            return Sighting { bearing_rad: theta_rad, distance_mm: self.max_mm };
        };
        if d.z >= 0.0 || z_mm >= o.z {
            return Sighting { bearing_rad: wrap_pi(d.y.atan2(d.x)), distance_mm: self.max_mm };
        }
        let t = (z_mm - o.z) / d.z;
        let (x, y) = (o.x + t * d.x, o.y + t * d.y);
        Sighting { bearing_rad: wrap_pi(y.atan2(x)), distance_mm: x.hypot(y).min(self.max_mm) }
    }

    /// The ball and goal positions of a frame with `features`, taken at
    /// focal length `focal_mm`.
    pub fn read(&self, features: &ImageFeatures, focal_mm: f64) -> Cue {
        let f = focal_mm;
        Cue {
            ball: features.ball.map(|b| self.sighting(b.r_px, b.theta_rad, f, self.ball_z_mm)),
            goal: features.goal.map(|g| self.sighting(g.r_px, g.theta_rad, f, 0.0)),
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
