//! Mirror geometry: the single-viewpoint hyperbolic catadioptric camera of
//! docs/design.md §2–§3, in plain `f64` Rust.
//!
//! This module is the oracle. The GPU renderer never calls these functions to
//! draw (it traces rays through the mirror surface); its tests hold its output
//! against them.
//!
//! Frames (docs/design.md §1): world in mm with `z` up; the mirror frame has its origin at
//! the hyperboloid centre, `X` along the robot heading, `Y` to its left, `Z` up.
//! Image: `u` right, `v` down, origin at the top-left corner, pixels in px.

use std::f64::consts::{PI, TAU};

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Angle `a` (rad) folded into (−π, π]; an angle already there is returned
/// unchanged (bit for bit). The crate's one angle wrap.
pub fn wrap_pi(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = a.rem_euclid(TAU); // [0, 2π)
    if w > PI { w - TAU } else { w }
}

/// Image polar coordinates (docs/design.md §3) of the offset `(dx, dy)` (px) of an image
/// point from the image centre: `r = hypot(dx, dy)` (px) and
/// `θ = atan2(−dx, −dy)` (rad), counter-clockwise from image-up in (−π, π]
/// (image-left +π/2, image-down π; −0 is returned as +0). The crate's one
/// image-polar conversion.
pub fn image_polar(dx: f64, dy: f64) -> (f64, f64) {
    let t = (-dx).atan2(-dy) + 0.0; // + 0.0 turns −0 into +0
    (dx.hypot(dy), if t <= -PI { t + TAU } else { t })
}

/// Robot pose on the floor (docs/design.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Robot centre, world x (mm).
    pub x: f64,
    /// Robot centre, world y (mm).
    pub y: f64,
    /// Heading, counter-clockwise from world +x (rad).
    pub heading: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self { x, y, heading }
    }

    /// A world point (mm) expressed in the robot's floor frame: `x` forward,
    /// `y` left, `z` unchanged (height above the floor, mm).
    pub fn world_to_robot(&self, p: Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.heading.sin_cos();
        let dx = p.x - self.x;
        let dy = p.y - self.y;
        Vector3::new(c * dx + s * dy, -s * dx + c * dy, p.z)
    }

    /// Inverse of [`Pose::world_to_robot`].
    pub fn robot_to_world(&self, p: Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.heading.sin_cos();
        Vector3::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y, p.z)
    }

    /// Ground distance (mm) from the robot centre to a world point.
    pub fn ground_distance(&self, p: Vector2<f64>) -> f64 {
        ((p.x - self.x).powi(2) + (p.y - self.y).powi(2)).sqrt()
    }
}

/// The hyperbolic mirror `(X²+Y²)/a² − Z²/b² = −1`, upper sheet, mounted with its
/// centre `height` mm above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mirror {
    /// a² (mm²), default 233.3.
    pub a2: f64,
    /// b² (mm²), default 1135.7.
    pub b2: f64,
    /// Height of the hyperboloid centre above the floor, `h` (mm), default 250.
    pub height: f64,
    /// Radius of the mirror rim (mm), default 9; beyond it the holder is seen.
    pub rim_radius: f64,
}

impl Mirror {
    /// Focal distance `c = sqrt(a² + b²)` (mm): the mirror focus is at `Z = +c`,
    /// the camera pinhole at `Z = −c`.
    pub fn c(&self) -> f64 {
        (self.a2 + self.b2).sqrt()
    }

    pub fn b(&self) -> f64 {
        self.b2.sqrt()
    }

    /// Mirror surface height `Z` (mm, mirror frame) at radius `r` (mm).
    pub fn surface_z(&self, r: f64) -> f64 {
        self.b() * (1.0 + r * r / self.a2).sqrt()
    }

    /// Paper eq. 1: the elevation `γ` of the camera ray (seen from the pinhole
    /// `F_c`) for a scene direction of elevation `α` seen from the mirror focus
    /// `F_m`. Returns `tan γ`.
    pub fn tan_gamma_from_alpha(&self, alpha: f64) -> f64 {
        let (b2, c) = (self.b2, self.c());
        let b = self.b();
        ((b2 + c * c) * alpha.tan() - 2.0 * b * c / alpha.cos()) / (b2 - c * c)
    }

    /// Inverse of eq. 1: scene elevation `α` (rad, from `F_m`, positive up) of the
    /// direction that the camera ray of elevation `γ` (`tan γ > 0`) sees.
    ///
    /// The map `tan α ↦ tan γ` of eq. 1 is an involution on the two foci of a
    /// hyperbola (swap the roles of `F_m` and `F_c`), so the same formula inverts
    /// it; `tests::eq1_is_an_involution` checks that numerically.
    pub fn alpha_from_tan_gamma(&self, tan_gamma: f64) -> f64 {
        self.tan_alpha_from_tan_gamma(tan_gamma).atan()
    }

    /// `tan α` of [`Mirror::alpha_from_tan_gamma`], without the arctangent.
    pub fn tan_alpha_from_tan_gamma(&self, tan_gamma: f64) -> f64 {
        let (b2, c) = (self.b2, self.c());
        let b = self.b();
        let sec_g = (1.0 + tan_gamma * tan_gamma).sqrt();
        ((b2 + c * c) * tan_gamma - 2.0 * b * c * sec_g) / (b2 - c * c)
    }

    /// `tan γ` of the camera ray that meets the mirror rim.
    pub fn tan_gamma_rim(&self) -> f64 {
        (self.surface_z(self.rim_radius) + self.c()) / self.rim_radius
    }

    /// Highest scene elevation (rad) the mirror sees, at its rim.
    pub fn max_elevation(&self) -> f64 {
        let r = self.rim_radius;
        ((self.surface_z(r) - self.c()) / r).atan()
    }
}

/// The pinhole camera under the mirror: sensor size and pitch (docs/design.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Square pixel pitch (mm), default 0.0075 (7.5 µm).
    pub pitch: f64,
}

impl Sensor {
    /// Image centre (px): the principal point, where the mirror axis is seen.
    pub fn centre(&self) -> (f64, f64) {
        (self.width as f64 / 2.0, self.height as f64 / 2.0)
    }
}

/// Where a scene point lands in the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePoint {
    /// Column (px, right), continuous; pixel `i` spans `[i, i+1)`.
    pub u: f64,
    /// Row (px, down), continuous.
    pub v: f64,
    /// Distance from the image centre (px).
    pub r_px: f64,
    /// Image angle (rad), counter-clockwise from image-up, in (−π, π].
    pub theta: f64,
    /// Whether the point lies within the mirror rim (otherwise the holder hides it).
    pub within_rim: bool,
}

impl ImagePoint {
    /// Whether the point falls inside a `w`×`h` image.
    pub fn in_frame(&self, w: u32, h: u32) -> bool {
        self.u >= 0.0 && self.v >= 0.0 && self.u < w as f64 && self.v < h as f64
    }
}

/// Mirror, sensor and focal length together: a complete omni camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OmniCamera {
    pub mirror: Mirror,
    pub sensor: Sensor,
    /// Focal length `f` (mm).
    pub focal: f64,
}

impl OmniCamera {
    /// Image radius (px) of a point at mirror-frame elevation `α` (rad, from `F_m`).
    pub fn radius_px_from_alpha(&self, alpha: f64) -> f64 {
        self.focal / self.mirror.tan_gamma_from_alpha(alpha) / self.sensor.pitch
    }

    /// Analytic projection (paper eq. 1) of a point given in mirror-frame
    /// coordinates (mm). `None` for a point on the axis or above the mirror focus
    /// horizon where eq. 1 has no image (`tan γ ≤ 0`).
    pub fn project_mirror(&self, p: Vector3<f64>) -> Option<ImagePoint> {
        let c = self.mirror.c();
        let rr = (p.x * p.x + p.y * p.y).sqrt();
        if rr <= 0.0 {
            return None;
        }
        let alpha = (p.z - c).atan2(rr);
        let tan_g = self.mirror.tan_gamma_from_alpha(alpha);
        // Not `tan_g <= 0.0`: a NaN must give no image point either.
        if tan_g.is_nan() || tan_g <= 0.0 {
            return None;
        }
        let r_px = self.focal / tan_g / self.sensor.pitch;
        let psi = p.y.atan2(p.x);
        let (cx, cy) = self.sensor.centre();
        Some(ImagePoint {
            u: cx - r_px * psi.sin(),
            v: cy - r_px * psi.cos(),
            r_px,
            theta: psi,
            within_rim: tan_g >= self.mirror.tan_gamma_rim(),
        })
    }

    /// Projects a world point (mm) seen by a robot at `pose`.
    pub fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<ImagePoint> {
        let q = pose.world_to_robot(p);
        self.project_mirror(Vector3::new(q.x, q.y, q.z - self.mirror.height))
    }

    /// Inverse projection of an image point `(u, v)` (px, continuous): the unit
    /// direction, in the mirror frame, of the scene ray leaving the mirror focus
    /// `F_m = (0, 0, c)`. `None` outside the mirror rim or at the exact centre.
    pub fn back_project(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let (cx, cy) = self.sensor.centre();
        // Sensor coordinates: image right / image up (docs/design.md §3).
        let xs = (u - cx) * self.sensor.pitch;
        let ys = (cy - v) * self.sensor.pitch;
        let r = (xs * xs + ys * ys).sqrt();
        if r <= 0.0 {
            return None;
        }
        let tan_g = self.focal / r;
        if tan_g < self.mirror.tan_gamma_rim() {
            return None;
        }
        // cos α and sin α from tan α directly (|α| < π/2): no trigonometry,
        // this runs per pixel in the analytic masks.
        let tan_a = self.mirror.tan_alpha_from_tan_gamma(tan_g);
        let ca = 1.0 / (1.0 + tan_a * tan_a).sqrt();
        // Azimuth psi: x_s = −r sin ψ, y_s = r cos ψ.
        let (cos_psi, sin_psi) = (ys / r, -xs / r);
        Some(Vector3::new(ca * cos_psi, ca * sin_psi, tan_a * ca))
    }

    /// Where the viewing ray of image point `(u, v)` meets the floor, in world mm.
    /// `None` when the ray does not point below the horizon of `F_m`.
    pub fn back_project_to_floor(&self, pose: &Pose, u: f64, v: f64) -> Option<Vector2<f64>> {
        let d = self.back_project(u, v)?;
        if d.z >= 0.0 {
            return None;
        }
        let zf = self.mirror.c() + self.mirror.height; // F_m height above floor
        let t = zf / -d.z;
        let w = pose.robot_to_world(Vector3::new(t * d.x, t * d.y, 0.0));
        Some(Vector2::new(w.x, w.y))
    }

    /// Image radius (px) of the horizon (`α = 0`).
    pub fn horizon_radius_px(&self) -> f64 {
        self.radius_px_from_alpha(0.0)
    }

    /// Image radius (px) of the mirror rim.
    pub fn rim_radius_px(&self) -> f64 {
        self.focal / self.mirror.tan_gamma_rim() / self.sensor.pitch
    }

    /// The world-frame origin (mm) of scene rays: the mirror focus `F_m`.
    pub fn focus_world(&self, pose: &Pose) -> Vector3<f64> {
        Vector3::new(pose.x, pose.y, self.mirror.height + self.mirror.c())
    }

    /// Focal length (mm) that puts a point of mirror elevation `alpha` at image
    /// radius `r_px`: `f = r · pitch · tan γ(α)`.
    pub fn focal_for_radius(&self, alpha: f64, r_px: f64) -> f64 {
        r_px * self.sensor.pitch * self.mirror.tan_gamma_from_alpha(alpha)
    }
}

/// Distance `t` along a unit ray `o + t d` to the first hit with a sphere, if
/// any in front of the origin.
pub fn ray_sphere(o: Vector3<f64>, d: Vector3<f64>, centre: Vector3<f64>, radius: f64) -> Option<f64> {
    let oc = o - centre;
    let b = oc.dot(&d);
    let cc = oc.dot(&oc) - radius * radius;
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let t0 = -b - s;
    let t1 = -b + s;
    if t0 > 0.0 {
        Some(t0)
    } else if t1 > 0.0 {
        Some(t1)
    } else {
        None
    }
}

/// Distance `t` to the first hit of a ray with a closed upright cylinder
/// (side and top cap) of the given axis position (mm), radius and height
/// (base on the floor).
pub fn ray_cylinder(o: Vector3<f64>, d: Vector3<f64>, axis: Vector2<f64>, radius: f64, height: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    let ox = o.x - axis.x;
    let oy = o.y - axis.y;
    // Side.
    let a = d.x * d.x + d.y * d.y;
    if a > 1e-12 {
        let b = ox * d.x + oy * d.y;
        let c = ox * ox + oy * oy - radius * radius;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let s = disc.sqrt();
            for t in [(-b - s) / a, (-b + s) / a] {
                let z = o.z + t * d.z;
                if t > 0.0 && (0.0..=height).contains(&z) {
                    best = Some(best.map_or(t, |bt: f64| bt.min(t)));
                }
            }
        }
    }
    // Top cap.
    if d.z.abs() > 1e-12 {
        let t = (height - o.z) / d.z;
        let x = ox + t * d.x;
        let y = oy + t * d.y;
        if t > 0.0 && x * x + y * y <= radius * radius {
            best = Some(best.map_or(t, |bt: f64| bt.min(t)));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_folds_into_half_open_interval() {
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert_eq!(wrap_pi(-0.5), -0.5); // inside: bit for bit
        // 3π − 2π: rem_euclid's rounding is below 1e-15 rad.
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(-2.5 * PI) + 0.5 * PI).abs() < 1e-15);
    }

    #[test]
    fn image_polar_is_counter_clockwise_from_image_up() {
        assert_eq!(image_polar(0.0, -5.0), (5.0, 0.0)); // up
        assert_eq!(image_polar(-10.0, 0.0), (10.0, PI / 2.0)); // left
        assert_eq!(image_polar(10.0, 0.0), (10.0, -PI / 2.0)); // right
        assert_eq!(image_polar(0.0, 2.0), (2.0, PI)); // down, not −π
        assert!(image_polar(0.0, 0.0).1.is_sign_positive());
    }

    fn paper_camera(focal: f64) -> OmniCamera {
        OmniCamera {
            mirror: Mirror { a2: 233.3, b2: 1135.7, height: 250.0, rim_radius: 9.0 },
            sensor: Sensor { width: 640, height: 480, pitch: 0.0075 },
            focal,
        }
    }

    #[test]
    fn eq1_is_an_involution() {
        let cam = paper_camera(10.0);
        for i in -80..=13 {
            let alpha = (i as f64).to_radians();
            let tg = cam.mirror.tan_gamma_from_alpha(alpha);
            let back = cam.mirror.alpha_from_tan_gamma(tg);
            assert!((back - alpha).abs() < 1e-9, "alpha {alpha} -> {back}");
        }
    }

    #[test]
    fn project_then_back_project_round_trips() {
        let cam = paper_camera(10.0);
        let pose = Pose::new(100.0, 500.0, 0.7);
        for (x, y) in [(900.0, 1300.0), (-400.0, 200.0), (2000.0, 3000.0), (-1500.0, 600.0)] {
            let p = cam.project_world(&pose, Vector3::new(x, y, 0.0)).unwrap();
            let g = cam.back_project_to_floor(&pose, p.u, p.v).unwrap();
            assert!((g.x - x).abs() < 1e-6 && (g.y - y).abs() < 1e-6, "{x},{y} -> {g:?}");
        }
    }
}
