//! The oracle: image features (docs/design.md §5) of a frame from the scene geometry
//! alone, without rendering.
//!
//! Two implementations of the same measures:
//!
//! - [`mask_features`], the reference: every pixel centre of the ball's and
//!   the goal's bounding boxes is back-projected through the inverse of eq. 1
//!   and its ray traced against the ball sphere, the goal's faces, the floor
//!   and the robot body ([`crate::labels`]'s analytic masks).
//! - [`Oracle`], the fast path of `--obs oracle`: the same pixel centres, but
//!   tested against the objects' **image regions in closed form**, with no
//!   ray tracing, **row by row** ([`rows`]: on a row every boundary of the
//!   ball's and the goal's regions is a conic or a line, so each row's
//!   pixels are a few runs whose ends are roots of quadratics, and their
//!   moments follow from the ends).
//!
//! # The image regions in closed form
//!
//! The mirror has a single viewpoint, the focus `F_m`, so a pixel sees along
//! one direction `d` from `F_m` and an object's image region is the set of
//! pixels whose direction lies in the object's *cone of directions* from
//! `F_m`. Inverting eq. 1 for a pixel at sensor position `(x_s, y_s)` (mm),
//! `r = |(x_s, y_s)|`, gives `tan γ = f / r` and
//! `tan α = (k_a tan γ − k_b sec γ)`, `k_a = (b²+c²)/(b²−c²)`,
//! `k_b = 2bc/(b²−c²)` (eq. 1 is an involution, see
//! [`crate::geometry::Mirror::alpha_from_tan_gamma`]). Scaled by `r / cos α`
//! (a positive factor, so every test below keeps its sign) the direction is
//!
//! ```text
//! d = (y_s, −x_s, r·tan α),   r·tan α = k_a f − k_b sqrt(r² + f²)
//! ```
//!
//! in the mirror frame (`X` ahead, `Y` left, `Z` up): one square root per
//! pixel, no trigonometry. Against it:
//!
//! - **ball**: the sphere of centre `C` (from `F_m`) and radius `ρ` is met by
//!   the ray `d` iff `C·d > 0` and `(C·d)² ≥ (|C|² − ρ²)|d|²` (the ray–sphere
//!   discriminant);
//! - **goal**: every ray from the field side through the mouth rectangle
//!   meets an inside face or the goal's floor (a straight line leaves the
//!   convex goal box once), and the floor is carpet. So the blue region is
//!   the cone over the mouth rectangle **minus** the cone over the goal's
//!   floor rectangle (rays through the mouth that land on the floor inside
//!   the goal), minus the ball's cone (the ball stands in front of every
//!   inside face). A cone over a convex polygon `q₁…q₄` is the set of `d`
//!   with `nᵢ·d > 0` for the four edge normals `nᵢ = qᵢ × qᵢ₊₁` (oriented
//!   inwards): four dot products;
//! - **robot body**: the body is a cylinder coaxial with the mirror, below
//!   `F_m`, so it hides exactly the directions below the elevation of its top
//!   edge: the disc of image radius `r_body` around the centre;
//! - **mirror rim**: `tan γ < tan γ_rim`, the outside of the disc of radius
//!   `r_rim`; **frame**: the pixel grid itself.
//!
//! The rows visited are those of a polar box `r ∈ [r₀, r₁]`, `ψ ∈ [ψ₀, ψ₁]`
//! that holds the region exactly: the ball's azimuth range is `ψ_C ± asin(ρ /
//! R_C)` (`R_C` its horizontal distance) and its elevation range `α_C ± β`,
//! `sin β = ρ / |C|`; the goal mouth's azimuths are those of its posts and
//! its elevations run from the bottom edge's to the top edge's at the edge's
//! nearest point. The goal's rows are cut to the box's azimuths (its posts'
//! planes, exact) and the ball's rows need no cut (its test is exact on
//! the whole row).
//!
//! # Error bound
//!
//! The tests decide the same sets of pixel centres as the ray-traced masks:
//! each is the same inequality, rearranged. A pixel can differ only where
//! its centre lies within the rounding error of `f64` (≈ 1e-12 px) of a
//! region boundary (or within 1e-9 px of a post's image, see
//! `PolarBox::row_span`). One case breaks the cone picture: a ball across
//! the goal line beside a post can lie partly behind a side wall, and the
//! cones cannot say which of the two is in front. When part of the ball lies
//! behind the line outside the goal box, the pixels in both the mouth's and
//! the ball's cones are ray traced as the mask oracle does.
//!
//! The rows find the ends of their runs as roots of the same inequalities
//! ([`rows`]); a pixel centre within 1e-7 px of a computed root is decided
//! by the per-pixel `f64` test above, so the pixel sets are those of the
//! `f64` tests. `tests/oracle.rs` holds the two against each other on
//! random-policy frames: every ball and goal mask and every quantized state
//! identical.
//!
//! Why not a continuous outline (Green's theorem on a few boundary points)?
//! At the training resolution (160×120, one sample per pixel) the quantizer's
//! no-change bands are below a pixel (`[state]` in the scene file). The
//! pixel-sampled centroid differs from the continuous one by about a tenth
//! of a pixel for a small ball, so the change substates of a continuous
//! oracle would disagree with the pixel masks (and with the rendered image,
//! which samples the same pixel centres) on a large share of the steps
//! without attention (docs/design.md §12). The segmenter sees pixels, so the
//! oracle counts pixels.

mod rows;

use nalgebra::{Vector2, Vector3};

use rows::{RowPlane, floor_i};

use crate::geometry::Pose;
use crate::labels::MaskMoments;
use crate::quantize::{GoalPolar, ImageFeatures, Polar};
use crate::scene::{Scene, SceneError};

/// What can go wrong in the oracle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OracleError {
    /// An impossible camera (focal length out of the zoom range).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The closed form needs the mirror focus in front of the goal mouth and
    /// below the goal's roof (then only the mouth shows the goal's inside).
    #[error(
        "closed-form oracle: mirror focus at y = {y_mm} mm, height {z_mm} mm; it must lie in front of the goal \
         mouth (y > 0) and below the roof (height < {roof_mm} mm)"
    )]
    Viewpoint { y_mm: f64, z_mm: f64, roof_mm: f64 },
}

/// The closed-form oracle of a scene (see the module doc): constants fixed
/// once, then [`Oracle::features`] per frame, with no allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Oracle {
    scene: Scene,
    /// Inverse eq. 1 coefficients `k_a`, `k_b` (dimensionless).
    ka: f64,
    kb: f64,
    /// Pixel pitch (mm).
    pitch: f64,
    /// Image size (px).
    width: u32,
    height: u32,
    /// Image centre (px).
    cx: f64,
    cy: f64,
    /// `tan γ` of the ray through the mirror rim.
    tan_g_rim: f64,
    /// Height of the mirror focus above the floor (mm).
    focus_z: f64,
    /// `tan γ` of the ray to the robot body's top edge (eq. 1 of its
    /// elevation from the focus).
    tan_g_body: f64,
    /// Ball radius (mm).
    ball_r: f64,
    /// Goal half width, depth and height (mm).
    gw: f64,
    gd: f64,
    gh: f64,
}

/// An annular sector of the image about its centre: radii `r0..r1` (px),
/// azimuths from `start` counter-clockwise by at most π to `end` (unit
/// vectors `(cos ψ, sin ψ)`), or all azimuths.
#[derive(Debug, Clone, Copy)]
struct PolarBox {
    r0: f64,
    r1: f64,
    sweep: Option<([f64; 2], [f64; 2])>,
    /// The sweep's sides on a row ([`PolarBox::row_span`]).
    lines: [Line; 2],
}

/// A side of a sweep on the rows: `du = slope · dv` (px), bounding `du`
/// from above or below.
#[derive(Debug, Clone, Copy)]
struct Line {
    slope: f64,
    side: Side,
}

#[derive(Debug, Clone, Copy)]
enum Side {
    Upper,
    Lower,
    None,
}

/// The per-frame constants: camera, the cones of the ball, mouth and goal
/// floor, all in the mirror frame from the focus.
struct View<'a> {
    o: &'a Oracle,
    /// Focal length (mm).
    f: f64,
    /// Squared sensor radii (mm²) of the rim and of the body's edge.
    rim2: f64,
    body2: f64,
    /// Ball centre from the focus (mm) and `|C|² − ρ²` (mm²).
    c: Vector3<f64>,
    k: f64,
    /// The ball's test prepared for rows ([`RowPlane::ball`]), for its own
    /// rows and the goal's.
    ball_row: RowPlane,
    /// Inward edge normals of the mouth's cone (bottom, right post, top, left
    /// post) and the goal floor's (front = the mouth's bottom, right, back,
    /// left).
    mouth: [Vector3<f64>; 4],
    floor: [Vector3<f64>; 4],
    /// The posts' bases `(∓w/2, 0, 0)` from the focus (mm).
    posts: [Vector3<f64>; 2],
    /// Some when part of the ball lies behind the goal line outside the goal
    /// box, where a side wall may hide it: the robot pose and the ball centre
    /// (world mm) for the ray-traced decision.
    straddle: Option<(Pose, Vector3<f64>)>,
}

/// Inward edge normals of the cone over the convex polygon `q` (directions
/// from the apex).
fn cone(q: [Vector3<f64>; 4]) -> [Vector3<f64>; 4] {
    let mean = (q[0] + q[1] + q[2] + q[3]) / 4.0;
    std::array::from_fn(|i| {
        let n = q[i].cross(&q[(i + 1) % 4]);
        if n.dot(&mean) < 0.0 { -n } else { n }
    })
}

/// Eq. 1 with the inverse's coefficients `k_a`, `k_b` (it is an
/// involution): `tan γ` of a scene direction of elevation `tan α`.
fn tan_gamma(ka: f64, kb: f64, tan_a: f64) -> f64 {
    ka * tan_a - kb * (1.0 + tan_a * tan_a).sqrt()
}

/// `n · d` for the pixel direction `d = (y_s, −x_s, r tan α)` (module doc),
/// written out so that the row-constant `n.x · y_s` leaves the inner loop.
fn side(n: &Vector3<f64>, xs: f64, ys: f64, rt: f64) -> f64 {
    n.x * ys - n.y * xs + n.z * rt
}

impl Oracle {
    /// The oracle of `scene`, which must be valid ([`Scene::validate`]).
    pub fn new(scene: &Scene) -> Result<Self, OracleError> {
        scene.validate()?;
        scene.require_eq1("the closed-form oracle (--obs oracle; --obs oracle-mask and image serve every camera)")?;
        let mirror = scene.mirror();
        let (b2, c) = (mirror.b2, mirror.c());
        let (b, den) = (mirror.b(), mirror.b2 - c * c);
        let focus_z = mirror.height + c;
        let sensor = scene.sensor();
        let (cx, cy) = sensor.centre();
        let body_tan = (scene.robot.height_mm - focus_z) / scene.robot.radius_mm;
        let (ka, kb) = ((b2 + c * c) / den, 2.0 * b * c / den);
        Ok(Self {
            scene: scene.clone(),
            ka,
            kb,
            pitch: sensor.pitch,
            width: sensor.width,
            height: sensor.height,
            cx,
            cy,
            tan_g_rim: mirror.tan_gamma_rim(),
            focus_z,
            tan_g_body: tan_gamma(ka, kb, body_tan),
            ball_r: scene.ball.radius_mm,
            gw: scene.goal.width_mm / 2.0,
            gd: scene.goal.depth_mm,
            gh: scene.goal.height_mm,
        })
    }

    /// The scene this oracle was built for.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Image features of a robot at `pose` (mm, rad) with the ball centre at
    /// `ball` (mm, floor plane), at focal length `focal_mm` (mm, checked
    /// against the zoom range): the measures of [`mask_features`], equal to
    /// them (see the module doc).
    pub fn features(&self, pose: &Pose, ball: Vector2<f64>, focal_mm: f64) -> Result<ImageFeatures, OracleError> {
        let (b, g) = self.moments(pose, ball, focal_mm)?;
        Ok(features_of((self.cx, self.cy), self.scene.perception.min_area_px, &b, &g))
    }

    /// Moments of the ball's and the goal's pixel masks: those of
    /// [`crate::labels::ball_moments`] and [`crate::labels::goal_moments`].
    pub fn moments(
        &self,
        pose: &Pose,
        ball: Vector2<f64>,
        focal_mm: f64,
    ) -> Result<(MaskMoments, MaskMoments), OracleError> {
        self.scene.check_focal(focal_mm)?;
        if !(pose.y > 0.0 && self.focus_z < self.gh) {
            return Err(OracleError::Viewpoint { y_mm: pose.y, z_mm: self.focus_z, roof_mm: self.gh });
        }
        let view = self.view(pose, ball, focal_mm);
        let ball_box = view.ball_box();
        // The ball's rows, once: its own mask's and those the goal's cut it from.
        let ball_frame = view.row_frame(&ball_box);
        let ball_m = ball_frame.as_ref().map_or_else(MaskMoments::default, |rf| view.ball_rows(rf));
        let goal_box = view.goal_box(pose);
        let goal_m = view.goal_rows(&goal_box, &view.floor_box(pose, &goal_box), &ball_box, ball_frame.as_ref());
        Ok((ball_m, goal_m))
    }

    fn view(&self, pose: &Pose, ball: Vector2<f64>, f: f64) -> View<'_> {
        // Mirror frame from the focus: the robot frame, lowered by the focus
        // height ([`Pose::world_to_robot`] with its sine and cosine taken once).
        let (s, co) = pose.heading.sin_cos();
        let at = |x: f64, y: f64, z: f64| {
            let (dx, dy) = (x - pose.x, y - pose.y);
            Vector3::new(co * dx + s * dy, -s * dx + co * dy, z - self.focus_z)
        };
        let c = at(ball.x, ball.y, self.ball_r);
        let (gw, gd, gh) = (self.gw, self.gd, self.gh);
        let (p0, p1) = (at(-gw, 0.0, 0.0), at(gw, 0.0, 0.0));
        let mouth = cone([p0, p1, at(gw, 0.0, gh), at(-gw, 0.0, gh)]);
        let floor = cone([p0, p1, at(gw, -gd, 0.0), at(-gw, -gd, 0.0)]);
        let r_sensor = |tan_g: f64| f / tan_g;
        let (rim2, body2) = (r_sensor(self.tan_g_rim).powi(2), r_sensor(self.tan_g_body).powi(2));
        let k = c.norm_squared() - self.ball_r * self.ball_r;
        View {
            o: self,
            f,
            rim2,
            body2,
            c,
            k,
            ball_row: RowPlane::ball(&c, k, f, self.ka, self.kb, self.pitch),
            mouth,
            floor,
            posts: [p0, p1],
            straddle: (len(ball.y.max(0.0), (self.gw - ball.x.abs()).max(0.0)) < self.ball_r)
                .then(|| (*pose, Vector3::new(ball.x, ball.y, self.ball_r))),
        }
    }

    /// Eq. 1: `tan γ` of a scene direction of elevation `tan α`.
    fn tan_gamma(&self, tan_a: f64) -> f64 {
        tan_gamma(self.ka, self.kb, tan_a)
    }
}

impl View<'_> {
    /// Image radius (px) of elevation `tan α`, capped at the rim (beyond it,
    /// and where eq. 1 has no image, nothing is seen).
    fn radius_px(&self, tan_a: f64) -> f64 {
        let o = self.o;
        let tg = o.tan_gamma(tan_a);
        let rim = self.f / o.tan_g_rim / o.pitch;
        if tg.is_nan() || tg <= o.tan_g_rim { rim } else { (self.f / tg / o.pitch).min(rim) }
    }

    /// The `f64` direction of the pixel centre at column offset `du` (px) on
    /// the row of sensor ordinate `ys` (mm): `x_s` (mm), `r²` (mm²) and `r
    /// tan α` (mm) of the module doc, the one form every per-pixel `f64`
    /// decision uses.
    fn pixel(&self, du: f64, ys: f64) -> (f64, f64, f64) {
        let o = self.o;
        let xs = du * o.pitch;
        let r2 = xs * xs + ys * ys;
        (xs, r2, o.ka * self.f - o.kb * (r2 + self.f * self.f).sqrt())
    }

    /// Whether the pixel direction `(y_s, −x_s, r tan α)` (`r2` = `r²`, mm²)
    /// meets the ball. Non-short-circuit `&` throughout the per-pixel tests:
    /// no branch to mispredict at region edges.
    fn in_ball(&self, xs: f64, ys: f64, rt: f64, r2: f64) -> bool {
        let cd = side(&self.c, xs, ys, rt);
        (cd > 0.0) & (cd * cd >= self.k * (r2 + rt * rt))
    }

    /// Whether the pixel direction is in the mouth's cone and not in the
    /// goal floor's: the goal's blue inside unless something stands in front.
    /// The goal rows' azimuth span is the mouth cone's two post planes (vertical
    /// planes through the axis), so only its bottom and top planes are
    /// tested here; the floor cone shares the bottom plane, so its other
    /// three decide.
    fn open_goal(&self, xs: f64, ys: f64, rt: f64) -> bool {
        let [bottom, _, top, _] = &self.mouth;
        let [_, f1, f2, f3] = &self.floor;
        let mouth = (side(bottom, xs, ys, rt) > 0.0) & (side(top, xs, ys, rt) > 0.0);
        let floor = (side(f1, xs, ys, rt) > 0.0) & (side(f2, xs, ys, rt) > 0.0) & (side(f3, xs, ys, rt) > 0.0);
        mouth & !floor
    }

    /// Whether the ball hides the goal's inside from the pixel direction:
    /// it meets the ball, and where part of the ball lies behind the goal
    /// line beside a post (`straddle`, where a side wall may hide it) the
    /// ray traced ([`crate::labels`]) does not meet the goal's inside first.
    fn ball_hides(&self, xs: f64, ys: f64, rt: f64, r2: f64) -> bool {
        if !self.in_ball(xs, ys, rt, r2) {
            return false;
        }
        let Some((pose, ball)) = &self.straddle else {
            return true;
        };
        let d = Vector3::new(ys, -xs, rt).normalize();
        let (s, c) = pose.heading.sin_cos();
        let d = Vector3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
        let cam = Vector3::new(pose.x, pose.y, self.o.focus_z);
        !crate::labels::goal_inside_first(&self.o.scene, pose, cam, d, Some(*ball))
    }

    /// The ball's polar box: azimuths `ψ_C ± asin(ρ / R_C)`, elevations
    /// `α_C ± β` with `sin β = ρ / |C|`.
    fn ball_box(&self) -> PolarBox {
        let (c, rho) = (self.c, self.o.ball_r);
        let rh = len(c.x, c.y);
        let ta = c.z / rh;
        let tb = rho / self.k.sqrt();
        // tan(α_C − β) and tan(α_C + β); a sum past 90° is beyond the rim.
        let lo = (ta - tb) / (1.0 + ta * tb);
        let hi_den = 1.0 - ta * tb;
        let r0 = if 1.0 + ta * tb <= 0.0 { 0.0 } else { self.radius_px(lo) };
        let r1 = if hi_den <= 0.0 { self.radius_px(f64::INFINITY) } else { self.radius_px((ta + tb) / hi_den) };
        let sweep = (rh > rho).then(|| {
            let (s, cs) = (rho / rh, (1.0 - (rho / rh).powi(2)).sqrt());
            let (u, v) = (c.x / rh, c.y / rh);
            ([u * cs + v * s, v * cs - u * s], [u * cs - v * s, v * cs + u * s])
        });
        PolarBox::new(r0, r1, sweep)
    }

    /// The goal mouth's polar box: between its posts' azimuths, from the
    /// bottom edge's lowest elevation to the top edge's highest (both at the
    /// mouth's nearest point to the robot's axis).
    fn goal_box(&self, pose: &Pose) -> PolarBox {
        let o = self.o;
        // The posts' bases are the mouth cone's first two corners.
        let post = |p: Vector3<f64>| {
            let n = len(p.x, p.y);
            [p.x / n, p.y / n]
        };
        let (a, b) = (post(self.posts[0]), post(self.posts[1]));
        let sweep = if a[0] * b[1] - a[1] * b[0] >= 0.0 { (a, b) } else { (b, a) };
        let near = if pose.x.abs() <= o.gw { pose.y } else { len(pose.x.abs() - o.gw, pose.y) };
        PolarBox::new(self.radius_px(-o.focus_z / near), self.radius_px((o.gh - o.focus_z) / near), Some(sweep))
    }

    /// The part of the goal's polar box `goal` where the goal floor can
    /// show: out to the image radius of its farthest corner (a floor point
    /// farther away lies nearer the horizon, so farther out).
    fn floor_box(&self, pose: &Pose, goal: &PolarBox) -> PolarBox {
        let o = self.o;
        let far = len(pose.x.abs() + o.gw, pose.y + o.gd);
        PolarBox::new(goal.r0, self.radius_px(-o.focus_z / far), goal.sweep)
    }
}

/// `√(x² + y²)` for lengths in mm: a square root where `f64::hypot` calls
/// libm's slower overflow-safe routine, which field lengths never need.
#[inline(always)]
fn len(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// `a.max(b)` in one instruction (`maxsd`) where `f64::max` takes five to
/// order NaN; the same value unless `b` is NaN (a NaN `a` gives `b`, as
/// there). The hot loops' second operands are never NaN.
#[inline(always)]
fn max_f(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// `a.min(b)` in one instruction; as [`max_f`], the same unless `b` is NaN.
#[inline(always)]
fn min_f(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The indices `k0..k1` (clamped to `0..n`) of the pixel centres `k + ½`
/// within `[a, b]` (px), with a hair of slack for rounding: the ranges the
/// scans visit (their tests are exact).
fn centres_within(a: f64, b: f64, n: u32) -> (u32, u32) {
    (first_centre(a, n), end_centre(b, n))
}

/// Rounding slack of [`centres_within`] (px).
const CENTRE_SLACK: f64 = 1e-6;

/// The first index `k` (clamped to `0..=n`) with `k + ½ ≥ a` (px).
fn first_centre(a: f64, n: u32) -> u32 {
    floor_i(CENTRE_SLACK - (a - 0.5)).saturating_neg().clamp(0, n as i64) as u32
}

/// One past the last index `k` (clamped to `0..=n`) with `k + ½ ≤ b` (px).
fn end_centre(b: f64, n: u32) -> u32 {
    floor_i(b - 0.5 + CENTRE_SLACK).saturating_add(1).clamp(0, n as i64) as u32
}

impl PolarBox {
    /// The image-offset range `du` (px) of the sweep's azimuths on the row at
    /// offset `dv` (px). A pixel at `(du, dv)` has `(cos ψ, sin ψ) ∝ (−dv,
    /// −du)`, so each side of the sweep is a half-line in `du`: within the
    /// sweep from `s` to `e` when `s₀ du ≤ s₁ dv` and `e₀ du ≥ e₁ dv`.
    /// For the goal these bounds are the mouth cone's post planes, so they
    /// are exact: widened by 1e-9 px against rounding (≈ 1e-13 px) only, so
    /// a pixel centre closer than that to a post's image could count.
    fn row_span(&self, dv: f64) -> (f64, f64) {
        const SLACK: f64 = 1e-9;
        let (mut a, mut b) = (f64::NEG_INFINITY, f64::INFINITY);
        for l in &self.lines {
            let x = l.slope * dv;
            match l.side {
                Side::Upper => b = min_f(x + SLACK, b),
                Side::Lower => a = max_f(x - SLACK, a),
                Side::None => {}
            }
        }
        (a, b)
    }

    /// The box of radii `r0..r1` (px) and azimuths `sweep`, with the
    /// sweep's sides as lines `du = slope · dv`: `s₀ du ≤ s₁ dv` and `e₀ du ≥
    /// e₁ dv`, each an upper or a lower bound on `du` by the sign of its
    /// `du` coefficient (none where that is 0: the side is the row itself).
    fn new(r0: f64, r1: f64, sweep: Option<([f64; 2], [f64; 2])>) -> Self {
        let line = |k: f64, m: f64, le: bool| {
            if k.abs() < 1e-12 {
                return Line { slope: 0.0, side: Side::None };
            }
            Line { slope: m / k, side: if le == (k > 0.0) { Side::Upper } else { Side::Lower } }
        };
        let lines = match sweep {
            Some((s, e)) => [line(s[0], s[1], true), line(e[0], e[1], false)],
            None => [Line { slope: 0.0, side: Side::None }; 2],
        };
        Self { r0, r1, sweep, lines }
    }

    /// Image-offset bounds `(du_min, du_max, dv_min, dv_max)` (px) of the
    /// sector at radii `r0..r1`: its four corners and the cardinal points of
    /// the outer arc within its sweep. Image offsets of `(r, ψ)` are
    /// `(−r sin ψ, −r cos ψ)` (docs/design.md §3).
    fn bounds(&self, r0: f64, r1: f64) -> (f64, f64, f64, f64) {
        let Some((s, e)) = self.sweep else {
            return (-r1, r1, -r1, r1);
        };
        let mut b = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut add = |r: f64, c: [f64; 2]| {
            let (du, dv) = (-r * c[1], -r * c[0]);
            b = (min_f(du, b.0), max_f(du, b.1), min_f(dv, b.2), max_f(dv, b.3));
        };
        for c in [s, e] {
            add(r0, c);
            add(r1, c);
        }
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        for c in [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]] {
            if cross(s, c) >= 0.0 && cross(c, e) >= 0.0 {
                add(r1, c);
            }
        }
        b
    }
}

/// Analytic image features (the oracle) of a robot at `pose` (mm, rad) with the
/// ball centre at `ball` (mm, floor plane), at focal length `focal_mm` (mm,
/// checked against the zoom range).
///
/// The same measures the segmenter takes, on the **analytic masks** of
/// [`crate::labels`] instead of pixels: every pixel centre is back-projected
/// through the inverse of eq. 1 and its ray tested against the scene geometry
/// (in `f64`, no renderer involved):
///
/// - ball: centroid of the pixels whose ray meets the ball before the robot
///   body (docs/design.md §5: the centroid, not the projected centre);
/// - goal: direction of the centroid of the pixels whose ray first meets a
///   painted inside face of the goal, and its distance measure, the smallest
///   image radius of those pixels.
///
/// An object is seen when its mask holds at least `perception.min_area_px`
/// pixels, as for the segmenter.
pub fn mask_features(
    scene: &Scene,
    pose: &Pose,
    ball: Vector2<f64>,
    focal_mm: f64,
) -> Result<ImageFeatures, OracleError> {
    // Every camera: eq. 1 where it holds, the traced mirror elsewhere.
    let cam = scene.optics(focal_mm)?;
    let b = crate::labels::ball_moments(scene, &cam, pose, [ball.x, ball.y]);
    let g = crate::labels::goal_moments(scene, &cam, pose, [ball.x, ball.y]);
    Ok(features_of(crate::optics::Optics::centre(&cam), scene.perception.min_area_px, &b, &g))
}

/// The features of a ball and a goal mask (docs/design.md §5): the ball at its
/// centroid, the goal's direction at its centroid and its distance measure at
/// its smallest radius; an object is seen with at least `min_area_px` pixels.
/// `centre` is the image centre (px).
fn features_of(centre: (f64, f64), min_area_px: u32, b: &MaskMoments, g: &MaskMoments) -> ImageFeatures {
    let (cx, cy) = centre;
    let min = min_area_px.max(1);
    let polar = |(u, v): (f64, f64)| ((u - cx).hypot(v - cy), (cx - u).atan2(cy - v));
    ImageFeatures {
        ball: (b.count >= min).then(|| {
            let (r_px, theta_rad) = polar(b.centroid);
            Polar { r_px, theta_rad }
        }),
        goal: (g.count >= min).then(|| GoalPolar { r_px: g.min_radius, theta_rad: polar(g.centroid).1 }),
    }
}

#[cfg(test)]
mod tests;
