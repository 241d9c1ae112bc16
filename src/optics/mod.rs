//! Any omni camera of docs/design.md §10: a mirror of revolution (hyperbolic,
//! spherical, conic, parabolic), possibly offset and tilted against the
//! camera, seen from below by a perspective pinhole or a telecentric lens.
//! Pure math in f64: the plain-Rust twin of the shader's general path
//! (`trace_general` in `shaders/omni.wgsl`), and the forward map (world point
//! → pixel) that the scene's checks take.
//!
//! Every mirror here but a turned profile ([`Profile`]) is a quadric of
//! revolution through its vertex `V` (the lowest point of the aligned
//! mirror, on the axis):
//! `x² + y² + A z² + B z = 0`, with `z` the height above `V` and `x, y` in
//! the robot frame (docs/design.md §1: `x` along the heading, `y` to its
//! left), plus the sheet that is the mirror (`z` between `z_min` and `z_max`)
//! and its rim (`x² + y² ≤ rim²`). The camera sits on the axis below `V`.

use nalgebra::{Matrix3, Vector3};

use crate::geometry::{ImagePoint, OmniCamera, Pose, image_polar};

mod calibrated;
mod files;
mod models;
mod profile;

pub use calibrated::{
    CalibratedCamera, CameraModel, FileFormat, Intrinsics, LensModel, Looking, kb_theta_d, kb_theta_max,
};
pub use files::{CalibrationFileError, parse_camera, read_camera_file};
pub use models::{MeiModel, OcamModel, PIXEL_CENTRE_OFFSET_PX, file_to_spec_px, spec_to_file_px};
pub use profile::{MAX_PROFILE_POINTS, Profile};

/// How the camera forms its image (`[camera] lens`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lens {
    /// A pinhole at the camera height: sensor point `(x_s, y_s)` at focal
    /// length `f` looks along `(y_s, −x_s, f)`.
    Perspective,
    /// An orthographic (telecentric) lens: sensor point `(x_s, y_s)` looks
    /// straight up from `(y_s, −x_s) / m`, magnification `m = f · k`.
    Telecentric {
        /// `k` (1/mm): the magnification per mm of focal length.
        magnification_per_mm: f64,
    },
}

/// A mirror surface, in its own frame (origin at the vertex, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadric {
    /// `A` of `x² + y² + A z² + B z = 0` (dimensionless).
    pub a: f64,
    /// `B` (mm).
    pub b: f64,
    /// The mirror is the part with `z_min ≤ z ≤ z_max` (mm above the vertex).
    pub z_min: f64,
    pub z_max: f64,
    /// Rim radius (mm): beyond it the black holder is seen.
    pub rim: f64,
}

impl Quadric {
    /// A hyperboloid `(x²+y²)/a² − Z²/b² = −1` (upper sheet, `Z` from its
    /// centre), `a2`, `b2` in mm².
    pub fn hyperbolic(a2: f64, b2: f64, rim: f64) -> Self {
        let b = b2.sqrt();
        // Z = z + b: x² + y² − (a²/b²)(z + b)² + a² = x² + y² − (a²/b²) z² − 2 (a²/b) z.
        Quadric { a: -a2 / b2, b: -2.0 * a2 / b, z_min: -b, z_max: f64::INFINITY, rim }
    }

    /// The lower cap of a sphere of radius `r` (mm).
    pub fn spherical(r: f64, rim: f64) -> Self {
        Quadric { a: 1.0, b: -2.0 * r, z_min: f64::NEG_INFINITY, z_max: r, rim }
    }

    /// A cone with its apex down, the surface at `half_angle` (rad) to the axis.
    pub fn conic(half_angle: f64, rim: f64) -> Self {
        let k = half_angle.tan().powi(2);
        Quadric { a: -k, b: 0.0, z_min: 0.0, z_max: f64::INFINITY, rim }
    }

    /// A paraboloid `z = ρ² / (2h)` from its vertex, `h` (mm) its parameter
    /// (the focus lies `h/2` above the vertex).
    pub fn parabolic(h: f64, rim: f64) -> Self {
        Quadric { a: 0.0, b: -2.0 * h, z_min: f64::NEG_INFINITY, z_max: f64::INFINITY, rim }
    }

    /// Height above the vertex (mm) of the surface at radius `rho` (mm).
    pub fn height_at(&self, rho: f64) -> f64 {
        // A z² + B z + ρ² = 0 on the mirror's sheet.
        let r2 = rho * rho;
        if self.a == 0.0 {
            return -r2 / self.b;
        }
        let disc = self.b * self.b - 4.0 * self.a * r2;
        let s = disc.max(0.0).sqrt();
        let (z1, z2) = ((-self.b - s) / (2.0 * self.a), (-self.b + s) / (2.0 * self.a));
        // The root on the sheet nearest the vertex.
        [z1, z2]
            .into_iter()
            .filter(|z| *z >= self.z_min - 1e-12 && *z <= self.z_max + 1e-12)
            .min_by(|p, q| p.abs().total_cmp(&q.abs()))
            .unwrap_or(f64::NAN)
    }

    /// The first point of the mirror's sheet hit by `o + t d`, `t > 0`
    /// (vertex frame). `None` when the ray misses the sheet.
    pub fn hit(&self, o: Vector3<f64>, d: Vector3<f64>) -> Option<f64> {
        let qa = d.x * d.x + d.y * d.y + self.a * d.z * d.z;
        let qb = 2.0 * (o.x * d.x + o.y * d.y) + 2.0 * self.a * o.z * d.z + self.b * d.z;
        let qc = o.x * o.x + o.y * o.y + self.a * o.z * o.z + self.b * o.z;
        let on_sheet = |t: f64| {
            let z = o.z + t * d.z;
            t > 0.0 && z >= self.z_min && z <= self.z_max
        };
        let scale = d.norm_squared();
        if qa.abs() <= 1e-9 * scale {
            let t = -qc / qb;
            return on_sheet(t).then_some(t);
        }
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        // The stable pair of roots.
        let q = -0.5 * (qb + qb.signum() * disc.sqrt());
        let (t1, t2) = (q / qa, qc / q);
        let (lo, hi) = (t1.min(t2), t1.max(t2));
        [lo, hi].into_iter().find(|&t| on_sheet(t))
    }

    /// The surface normal at `p` (not normalised; towards `−z` at the vertex).
    pub fn normal(&self, p: Vector3<f64>) -> Vector3<f64> {
        Vector3::new(2.0 * p.x, 2.0 * p.y, 2.0 * self.a * p.z + self.b)
    }
}

/// A mirror's surface: a quadric of revolution, or a turned profile.
/// (The profile's knots stay inline, so that a camera is `Copy`; it is made
/// per frame at most.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    Quadric(Quadric),
    Profile(Profile),
}

impl Surface {
    /// Rim radius (mm).
    pub fn rim(&self) -> f64 {
        match self {
            Surface::Quadric(q) => q.rim,
            Surface::Profile(p) => p.rim,
        }
    }

    /// Height above the vertex (mm) at radius `rho` (mm).
    pub fn height_at(&self, rho: f64) -> f64 {
        match self {
            Surface::Quadric(q) => q.height_at(rho),
            Surface::Profile(p) => p.eval(rho).0,
        }
    }

    /// The first hit of `o + t d` (vertex frame), `t > 0`.
    pub fn hit(&self, o: Vector3<f64>, d: Vector3<f64>) -> Option<f64> {
        match self {
            Surface::Quadric(q) => q.hit(o, d),
            Surface::Profile(p) => p.hit(o, d),
        }
    }

    /// A normal at surface point `p` (not normalised).
    pub fn normal(&self, p: Vector3<f64>) -> Vector3<f64> {
        match self {
            Surface::Quadric(q) => q.normal(p),
            Surface::Profile(pr) => {
                let rho = p.x.hypot(p.y);
                if rho <= 0.0 {
                    return Vector3::new(0.0, 0.0, -1.0);
                }
                let s = pr.eval(rho).1;
                Vector3::new(s * p.x / rho, s * p.y / rho, -1.0)
            }
        }
    }
}

/// A scene ray leaving the mirror, in the robot frame (mm; `z` above the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneRay {
    /// Where it leaves the mirror.
    pub origin: Vector3<f64>,
    /// Its unit direction.
    pub dir: Vector3<f64>,
}

/// A complete mirror camera at one focal length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorCamera {
    pub surface: Surface,
    /// Mirror frame to robot frame: `p = rot · p_mirror + shift`; the
    /// vertex sits at `shift` (its height above the floor, mm, is `shift.z`).
    pub rot: Matrix3<f64>,
    pub shift: Vector3<f64>,
    pub lens: Lens,
    /// Height of the pinhole (perspective) or of the lens (telecentric) above the floor (mm).
    pub camera_height: f64,
    /// Focal length (mm).
    pub focal: f64,
    /// Pixel pitch (mm) and image size (px).
    pub pitch: f64,
    pub width: u32,
    pub height: u32,
}

/// The rotation of `tilt` (rad): first about `x`, then about `y`.
pub fn tilt_matrix(tilt: [f64; 2]) -> Matrix3<f64> {
    let (sx, cx) = tilt[0].sin_cos();
    let (sy, cy) = tilt[1].sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, -sx, 0.0, sx, cx);
    let ry = Matrix3::new(cy, 0.0, sy, 0.0, 1.0, 0.0, -sy, 0.0, cy);
    ry * rx
}

impl MirrorCamera {
    /// Principal point (px): the image centre.
    pub fn centre(&self) -> (f64, f64) {
        (self.width as f64 / 2.0, self.height as f64 / 2.0)
    }

    /// The camera's ray through sensor point `(u, v)` (px, continuous), in
    /// the robot frame: origin and direction (not normalised).
    pub fn camera_ray(&self, u: f64, v: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (cx, cy) = self.centre();
        let xs = (u - cx) * self.pitch;
        let ys = (cy - v) * self.pitch;
        match self.lens {
            Lens::Perspective => (Vector3::new(0.0, 0.0, self.camera_height), Vector3::new(ys, -xs, self.focal)),
            Lens::Telecentric { magnification_per_mm } => {
                let m = self.focal * magnification_per_mm;
                (Vector3::new(ys / m, -xs / m, self.camera_height), Vector3::new(0.0, 0.0, 1.0))
            }
        }
    }

    /// The scene ray of image point `(u, v)` (px): the camera ray reflected
    /// by the mirror. `None` where the camera sees the holder (outside the
    /// rim, or past the mirror).
    pub fn pixel_ray(&self, u: f64, v: f64) -> Option<SceneRay> {
        let (p, dl) = self.meet(u, v, 1.0)?;
        if p.x * p.x + p.y * p.y > self.surface.rim() * self.surface.rim() {
            return None;
        }
        Some(self.reflect(p, dl))
    }

    /// Where the camera ray through `(u, v)` (px) meets the mirror's surface
    /// continued to `reach` times the rim, and the ray's direction, both in
    /// the mirror's frame (mm).
    fn meet(&self, u: f64, v: f64, reach: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (o, d) = self.camera_ray(u, v);
        let rt = self.rot.transpose();
        let (ol, dl) = (rt * (o - self.shift), rt * d);
        let t = match self.surface {
            Surface::Quadric(q) => q.hit(ol, dl)?,
            Surface::Profile(p) => p.hit_within(ol, dl, reach * p.rim)?,
        };
        Some((ol + t * dl, dl))
    }

    /// The scene ray (robot frame) of a camera ray along `dl` that meets the
    /// mirror at `p` (both in the mirror's frame): reflected about the
    /// surface normal there.
    pub fn reflect(&self, p: Vector3<f64>, dl: Vector3<f64>) -> SceneRay {
        let n = self.surface.normal(p);
        let r = dl - (2.0 * dl.dot(&n) / n.norm_squared()) * n;
        SceneRay { origin: self.rot * p + self.shift, dir: (self.rot * r).normalize() }
    }

    /// Where the camera ray through `(u, v)` (px) meets the mirror's surface
    /// continued to `reach` times the rim: in the robot frame and in the
    /// mirror's (mm).
    pub fn surface_point(&self, u: f64, v: f64, reach: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (p, _) = self.meet(u, v, reach)?;
        Some((self.rot * p + self.shift, p))
    }

    /// Whether the mirror is coaxial with the camera (no offset, no tilt).
    pub fn aligned(&self) -> bool {
        self.rot == Matrix3::identity() && self.shift.x == 0.0 && self.shift.y == 0.0
    }

    /// The image point `(u, v)` (px) at which a robot-frame point `p` (mm)
    /// is seen; `None` where no mirror point reflects it into the camera.
    /// Aligned mirrors: bisection on the radius along the point's azimuth
    /// (the reflected ray turns monotonically across the mirror);
    /// misaligned: Gauss–Newton from the aligned solution, or through
    /// steps of the misalignment from there, or from a coarse search.
    pub fn project(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        if !self.aligned() {
            let aligned =
                MirrorCamera { rot: Matrix3::identity(), shift: Vector3::new(0.0, 0.0, self.shift.z), ..*self };
            // Near the rim the aligned mirror may not see the point, or its
            // pixel may not lead there: then the best pixel of a coarse grid
            // over the rim's image.
            let start = aligned.project(p);
            if let Some(px) = start.and_then(|g| self.refine(p, g)) {
                return Some(px);
            }
            // Too far for one step: the misalignment brought in by quarters,
            // each solution the next one's start.
            let axis = nalgebra::Rotation3::from_matrix(&self.rot).scaled_axis();
            let part = |s: f64| MirrorCamera {
                rot: *nalgebra::Rotation3::new(axis * s).matrix(),
                shift: Vector3::new(s * self.shift.x, s * self.shift.y, self.shift.z),
                ..*self
            };
            let stepped = start
                .and_then(|g| [0.25, 0.5, 0.75].into_iter().try_fold(g, |px, s| part(s).refine(p, px)))
                .and_then(|g| self.refine(p, g));
            if stepped.is_some() {
                return stepped;
            }
            let (c, r) = (self.centre(), self.rim_radius_px().min(4.0 * (self.width + self.height) as f64));
            let (start, miss) = self.coarse(p, c, r)?;
            // A grazing point may need a start closer than a cell: then a
            // finer grid over the best cell and its neighbours, unless no
            // ray came near (a cell's rays are hundredths of a radian apart).
            return self
                .refine(p, start)
                .or_else(|| if miss < 0.1 { self.refine(p, self.coarse(p, start, 3.0 * r / 96.0)?.0) } else { None });
        }
        let (cx, cy) = self.centre();
        let psi = p.y.atan2(p.x);
        // Image direction of azimuth ψ: x_s = −r sin ψ, y_s = r cos ψ.
        let at = |r: f64| (cx - r * psi.sin(), cy - r * psi.cos());
        // Signed side of p from the ray at radius r, in the vertical plane of ψ.
        let side = |r: f64| -> Option<f64> {
            let (u, v) = at(r);
            let ray = self.pixel_ray(u, v)?;
            let w = p - ray.origin;
            let (h, q) = (Vector3::new(psi.cos(), psi.sin(), 0.0), Vector3::z());
            let (dr, dz) = (ray.dir.dot(&h), ray.dir.dot(&q));
            let (wr, wz) = (w.dot(&h), w.dot(&q));
            Some(dr * wz - dz * wr)
        };
        let r_max = self.rim_radius_px();
        let mut hi = r_max * (1.0 - 1e-9);
        // Shrink hi until the ray exists (the rim's image is a bound).
        let mut s_hi = side(hi);
        while s_hi.is_none() && hi > 1e-9 * r_max {
            hi *= 0.999;
            s_hi = side(hi);
        }
        let s_hi = s_hi?;
        // The bracket's inner end: close to the axis, but a cone's rays
        // near its apex are ill-conditioned (two roots meet), so the nearest
        // radius only where the farther ones do not bracket the point.
        let (mut lo, s_lo) = [1e-3, 1e-4, 1e-5, 1e-6]
            .into_iter()
            .filter_map(|k| side(k * r_max).map(|s| (k * r_max, s)))
            .find(|(_, s)| s.signum() != s_hi.signum())?;
        // To the last bits of the radius, no further.
        while hi - lo > 1e-13 * r_max {
            let mid = 0.5 * (lo + hi);
            let s = side(mid)?;
            if s.signum() == s_lo.signum() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(at(0.5 * (lo + hi)))
    }

    /// Gauss–Newton on `(u, v)` for the pixel whose scene ray passes through
    /// `p` (misaligned mirrors), from `start`; steps that leave the mirror
    /// are halved.
    fn refine(&self, p: Vector3<f64>, start: (f64, f64)) -> Option<(f64, f64)> {
        let miss = |u: f64, v: f64| -> Option<Vector3<f64>> {
            let ray = self.pixel_ray(u, v)?;
            let w = (p - ray.origin).normalize();
            Some(w - ray.dir)
        };
        // A derivative by a one-sided difference, to whichever side stays on the mirror.
        let slope = |u: f64, v: f64, e: Vector3<f64>, along: (f64, f64)| -> Option<Vector3<f64>> {
            let h = 1e-4;
            miss(u + h * along.0, v + h * along.1)
                .map(|m| (m - e) / h)
                .or_else(|| miss(u - h * along.0, v - h * along.1).map(|m| (e - m) / h))
        };
        let (mut u, mut v) = start;
        let mut e = miss(u, v)?;
        for _ in 0..40 {
            if e.norm() < 1e-13 {
                break;
            }
            let du = slope(u, v, e, (1.0, 0.0))?;
            let dv = slope(u, v, e, (0.0, 1.0))?;
            // Normal equations of the 3×2 system [du dv] δ = −e.
            let (a, b, c) = (du.dot(&du), du.dot(&dv), dv.dot(&dv));
            let (g1, g2) = (-du.dot(&e), -dv.dot(&e));
            let det = a * c - b * b;
            if det.abs() < 1e-300 {
                return None;
            }
            let (mut su, mut sv) = ((c * g1 - b * g2) / det, (a * g2 - b * g1) / det);
            let mut next = None;
            for _ in 0..30 {
                if let Some(m) = miss(u + su, v + sv) {
                    next = Some(m);
                    break;
                }
                (su, sv) = (su / 2.0, sv / 2.0);
            }
            e = next?;
            (u, v) = (u + su, v + sv);
        }
        (e.norm() < 1e-9).then_some((u, v))
    }

    /// The pixel of a 96 × 96 grid over the square of half side `r` (px)
    /// about `(cx, cy)` whose scene ray passes nearest `p`, and how near:
    /// `|unit(p − origin) − dir|`.
    fn coarse(&self, p: Vector3<f64>, (cx, cy): (f64, f64), r: f64) -> Option<((f64, f64), f64)> {
        let n = 96;
        let mut best: Option<(f64, (f64, f64))> = None;
        for j in 0..n {
            for i in 0..n {
                let (u, v) =
                    (cx - r + 2.0 * r * (i as f64 + 0.5) / n as f64, cy - r + 2.0 * r * (j as f64 + 0.5) / n as f64);
                let Some(ray) = self.pixel_ray(u, v) else { continue };
                let miss = ((p - ray.origin).normalize() - ray.dir).norm();
                if best.is_none_or(|(m, _)| miss < m) {
                    best = Some((miss, (u, v)));
                }
            }
        }
        best.map(|(m, px)| (px, m))
    }

    /// An upper bound of the rim's image radius (px) about the image centre.
    pub fn rim_radius_px(&self) -> f64 {
        let rim = self.surface.rim();
        let r_off = (self.shift.x.powi(2) + self.shift.y.powi(2)).sqrt();
        match self.lens {
            Lens::Perspective => {
                // The rim's lowest point over the camera bounds the angle.
                let z_rim = self.surface.height_at(rim);
                let tilt = self.rot[(2, 2)].clamp(-1.0, 1.0).acos();
                let drop = rim * tilt.sin();
                let below = self.shift.z + z_rim - drop - self.camera_height;
                if below <= 0.0 {
                    return f64::INFINITY;
                }
                self.focal * (rim + r_off) / below / self.pitch
            }
            Lens::Telecentric { magnification_per_mm } => {
                self.focal * magnification_per_mm * (rim + r_off) / self.pitch
            }
        }
    }
}

#[cfg(test)]
mod tests;

/// A robot-frame ray `(o, d)` of a robot at `pose` in the world: turned by
/// the heading, whose `(sin, cos)` is `sc` (taken once per frame, out of the
/// per-pixel loops), and moved to the robot's place.
pub fn ray_to_world(
    pose: &Pose,
    (s, c): (f64, f64),
    (o, d): (Vector3<f64>, Vector3<f64>),
) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(pose.x + (c * o.x - s * o.y), pose.y + (s * o.x + c * o.y), o.z),
        Vector3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z),
    )
}

/// What the analytic labels and masks ([`crate::labels`]) need of a camera,
/// whichever it is: eq. 1's closed form ([`OmniCamera`]) or the traced
/// mirror ([`MirrorCamera`]), through [`SceneCamera`].
pub trait Optics {
    /// Image size (px).
    fn size(&self) -> (u32, u32);
    /// Principal point (px).
    fn centre(&self) -> (f64, f64);
    /// The robot-frame ray (origin, unit direction; mm) of image point
    /// `(u, v)` (px); `None` where the holder is seen. [`ray_to_world`]
    /// places it.
    fn robot_ray(&self, u: f64, v: f64) -> Option<(Vector3<f64>, Vector3<f64>)>;
    /// Where world point `p` (mm) is seen by a robot at `pose`, and from
    /// which point of the mirror (world mm) its line of sight leaves.
    fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<(ImagePoint, Vector3<f64>)>;
    /// Whether the image is radial about the principal point, an image
    /// angle there being the bearing (a coaxial camera). `false` unless a
    /// camera says so: then its users read bearings from its rays, which
    /// serves any camera.
    fn radial(&self) -> bool {
        false
    }
}

impl Optics for OmniCamera {
    fn size(&self) -> (u32, u32) {
        (self.sensor.width, self.sensor.height)
    }

    fn centre(&self) -> (f64, f64) {
        self.sensor.centre()
    }

    fn robot_ray(&self, u: f64, v: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        Some((self.focus_world(&Pose::new(0.0, 0.0, 0.0)), self.back_project(u, v)?))
    }

    fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<(ImagePoint, Vector3<f64>)> {
        Some((OmniCamera::project_world(self, pose, p)?, self.focus_world(pose)))
    }

    fn radial(&self) -> bool {
        true
    }
}

impl Optics for MirrorCamera {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn centre(&self) -> (f64, f64) {
        MirrorCamera::centre(self)
    }

    fn robot_ray(&self, u: f64, v: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        self.pixel_ray(u, v).map(|r| (r.origin, r.dir))
    }

    fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<(ImagePoint, Vector3<f64>)> {
        let (u, v) = self.project(pose.world_to_robot(p))?;
        let (cx, cy) = MirrorCamera::centre(self);
        let (r_px, theta) = image_polar(u - cx, v - cy);
        let from = self.pixel_ray(u, v)?.origin;
        Some((ImagePoint { u, v, r_px, theta, within_rim: true }, pose.robot_to_world(from)))
    }

    fn radial(&self) -> bool {
        self.aligned()
    }
}

/// A scene's camera at one focal length: eq. 1 where it holds, the traced
/// mirror elsewhere, or a user's calibrated camera
/// ([`crate::scene::Scene::optics`]).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum SceneCamera {
    Eq1(OmniCamera),
    Traced(MirrorCamera),
    Calibrated(CalibratedCamera),
}

impl SceneCamera {
    /// The same camera at focal length `focal` (mm, not checked against the
    /// zoom range): a copy with the focal length replaced, cheap enough per
    /// frame.
    pub fn at_focal(&self, focal: f64) -> SceneCamera {
        match self {
            SceneCamera::Eq1(c) => SceneCamera::Eq1(OmniCamera { focal, ..*c }),
            SceneCamera::Traced(c) => SceneCamera::Traced(MirrorCamera { focal, ..*c }),
            SceneCamera::Calibrated(c) => SceneCamera::Calibrated(c.at_focal(focal)),
        }
    }
}

impl Optics for SceneCamera {
    fn size(&self) -> (u32, u32) {
        match self {
            SceneCamera::Eq1(c) => c.size(),
            SceneCamera::Traced(c) => Optics::size(c),
            SceneCamera::Calibrated(c) => Optics::size(c),
        }
    }

    fn centre(&self) -> (f64, f64) {
        match self {
            SceneCamera::Eq1(c) => Optics::centre(c),
            SceneCamera::Traced(c) => Optics::centre(c),
            SceneCamera::Calibrated(c) => Optics::centre(c),
        }
    }

    fn robot_ray(&self, u: f64, v: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        match self {
            SceneCamera::Eq1(c) => c.robot_ray(u, v),
            SceneCamera::Traced(c) => c.robot_ray(u, v),
            SceneCamera::Calibrated(c) => c.robot_ray(u, v),
        }
    }

    fn project_world(&self, pose: &Pose, p: Vector3<f64>) -> Option<(ImagePoint, Vector3<f64>)> {
        match self {
            SceneCamera::Eq1(c) => Optics::project_world(c, pose, p),
            SceneCamera::Traced(c) => Optics::project_world(c, pose, p),
            SceneCamera::Calibrated(c) => Optics::project_world(c, pose, p),
        }
    }

    fn radial(&self) -> bool {
        match self {
            SceneCamera::Eq1(c) => c.radial(),
            SceneCamera::Traced(c) => c.radial(),
            // Its pixels' rays say where things are (distortion, skew, a looking-up mirror image).
            SceneCamera::Calibrated(_) => false,
        }
    }
}
