//! The ball's and the goal's pixel moments row by row, without visiting
//! their pixels.
//!
//! On one pixel row (sensor ordinate `y_s`, mm) every test of the two
//! regions is a sign test of a function of the sensor abscissa `x` alone,
//! and each cuts the row into at most three pieces whose ends follow in
//! closed form:
//!
//! - a **plane** `n · d > 0` (the mouth's bottom and top, the goal floor's
//!   three other edges) reads, with `d = (y_s, −x, r tan α)` and
//!   `r tan α = k_a f − k_b s`, `s = √(x² + y_s² + f²)`,
//!
//!   ```text
//!   p(x) = a₀ + a₁ x − m s,   a₀ = n_x y_s + n_z k_a f,  a₁ = −n_y,  m = n_z k_b.
//!   ```
//!
//!   `s` is convex in `x`, so `p` is concave for `m > 0` (positive on one
//!   interval) and convex for `m < 0` (negative on one interval). Its roots
//!   solve `a₀ + a₁ x = m s`; squared, `(a₁² − m²) x² + 2 a₀ a₁ x + a₀² −
//!   m² (y_s² + f²) = 0`, whose roots with `(a₀ + a₁ x) m > 0` are `p`'s
//!   (the others solve `a₀ + a₁ x = −m s`). Which side is positive follows
//!   from the curvature, or for one root from `p`'s slope at `±∞`,
//!   `a₁ ∓ m`;
//! - the **ball** (`C · d > 0` and `(C · d)² ≥ k |d|²`, `k = |C|² − ρ²`)
//!   is a test of the same form: the pixel direction's length is
//!   `|d| = |k_a| s − |k_b| f` (`k_a² − k_b² = 1`, and `|k_a| s > |k_b| f`),
//!   so with `C · d > 0` the test reads `C · d ≥ √k |d|`, that is
//!
//!   ```text
//!   a₀ = C_x y_s + f (C_z k_a + √k |k_b|),  a₁ = −C_y,  m = C_z k_b + √k |k_a|
//!   ```
//!
//!   in `p(x)` above (`p > 0` implies `C · d > 0`). This is the unified
//!   model's statement that a sphere's outline images to a conic;
//! - the **posts** are vertical planes through the axis: straight lines in
//!   the image ([`super::PolarBox::row_span`]);
//! - the **rim** and the **body's disc** are circles: `|x| ≤ √(r²_rim − y_s²)`
//!   and `|x| > √(r²_body − y_s²)`.
//!
//! So the row's part of the goal region is a union of a few intervals
//! ([`Spans`]), and the pixel centres `i + ½` in an interval are a run of
//! consecutive columns: their count, the sum of their indices and the
//! smallest `|du|` follow from its two ends. The ball's run is cut out of
//! the goal's; only where part of the ball may be behind a side wall are
//! the ball's columns of the goal's rows tested one by one
//! ([`super::View::ball_hides`] ray traces them).
//!
//! # Exactness
//!
//! The pixel sets are those of the per-pixel `f64` tests
//! ([`super::View::open_goal`], [`super::View::in_ball`] and the circles),
//! which decide the same
//! inequalities: a run's end can differ only where a pixel centre lies
//! within the rounding error of a root. The roots are computed with the
//! cancellation-free quadratic formula; wherever a pixel centre lies within
//! [`DOUBT_PX`] of a run's end (or of a nearly double root, where the roots
//! themselves are ill-conditioned) that pixel is decided by the per-pixel
//! `f64` test instead. `tests/oracle.rs` checks the masks against the
//! ray-traced oracle.

use super::{PolarBox, View, centres_within, max_f, min_f};
use crate::labels::MaskMoments;
use nalgebra::Vector3;
use spans::{Half, Span, Spans};

/// A pixel centre closer than this (px) to a computed end of a run is
/// decided by the per-pixel test: far above the roots' rounding error
/// (about 1e-12 px).
const DOUBT_PX: f64 = 1e-7;

/// A plane's test `n · d > 0` prepared for rows: the constants of `p(x)`
/// and of its squared root equation (module doc) that do not depend on
/// the row.
#[derive(Debug, Clone, Copy)]
pub(super) struct RowPlane {
    /// `n_x` and `n_z k_a f` (mm): `a₀ = n_x y_s + n_z k_a f`.
    nx: f64,
    c0: f64,
    /// `a₁ = −n_y`, `m = n_z k_b`, `m²`, and `a₁² − m²` with its inverse.
    a1: f64,
    m: f64,
    m2: f64,
    qa: f64,
    inv_qa: f64,
    /// `a₁² − m²` is small against its terms: the roots take the
    /// cancellation-free formula (a division per row) instead of the
    /// inverse.
    stable: bool,
    /// `p > 0` at `x → +∞` (with one root: right of it).
    right_pos: bool,
    /// `1 / pitch` (px/mm).
    inv_pitch: f64,
}

impl RowPlane {
    /// The plane of normal `n` at focal length `f` (mm).
    pub(super) fn new(n: &Vector3<f64>, f: f64, ka: f64, kb: f64, pitch: f64) -> Self {
        Self::of(n.x, n.z * ka * f, -n.y, n.z * kb, pitch)
    }

    /// The ball's test (the module doc's "ball"): centre `c` from the focus
    /// (mm), `k = |C|² − ρ²` (mm², positive: the focus is outside the ball).
    pub(super) fn ball(c: &Vector3<f64>, k: f64, f: f64, ka: f64, kb: f64, pitch: f64) -> Self {
        let rk = k.sqrt();
        Self::of(c.x, f * (c.z * ka + rk * kb.abs()), -c.y, c.z * kb + rk * ka.abs(), pitch)
    }

    /// The test `p(x) = nx y_s + c0 + a1 x − m s > 0` (module doc).
    fn of(nx: f64, c0: f64, a1: f64, m: f64, pitch: f64) -> Self {
        let qa = a1 * a1 - m * m;
        let right = a1 - m; // p's slope at +∞ (s ≈ x)
        Self {
            nx,
            c0,
            a1,
            m,
            m2: m * m,
            qa,
            inv_qa: 1.0 / qa,
            stable: qa.abs() < 1e-6 * (a1 * a1 + m * m),
            // With one root the two ends have opposite signs.
            right_pos: if right != 0.0 { right > 0.0 } else { a1 + m > 0.0 },
            inv_pitch: 1.0 / pitch,
        }
    }

    /// Where the test holds on the row of sensor ordinate `ys` (mm), `q =
    /// y_s² + f²` (mm²), in column offsets `du = x / pitch` (px).
    #[inline(always)]
    fn half(&self, ys: f64, q: f64) -> Half {
        let a0 = self.nx * ys + self.c0;
        if self.m == 0.0 {
            // A plane through the axis: a line.
            return match (self.a1 == 0.0, a0 > 0.0) {
                (true, true) => Half::All,
                (true, false) => Half::Nothing,
                (false, _) => {
                    let x = -a0 / self.a1 * self.inv_pitch;
                    if self.a1 > 0.0 {
                        Half::Inside(x, f64::INFINITY, DOUBT_PX)
                    } else {
                        Half::Inside(f64::NEG_INFINITY, x, DOUBT_PX)
                    }
                }
            };
        }
        let (qb, qc) = (a0 * self.a1, a0 * a0 - self.m2 * q);
        let disc = qb * qb - self.qa * qc;
        if disc < 0.0 {
            return self.constant(a0, q);
        }
        let w = -(qb + disc.sqrt().copysign(qb));
        let (x0, x1) =
            if self.stable { (w / self.qa, qc / w) } else { (w * self.inv_qa, -(w + 2.0 * qb) * self.inv_qa) };
        // Roots of a₀ + a₁ x = +m s only. Only the stable formula can divide
        // by zero (otherwise |a₁² − m²| is bounded away from 0), so only its
        // roots need the finiteness check.
        let ok = |x: f64| (a0 + self.a1 * x) * self.m > 0.0;
        // Nearly double roots are ill-conditioned (an error of about √ε of
        // the terms): widen their doubt.
        let doubt = if disc < 1e-8 * max_f(qb * qb, (self.qa * qc).abs()) { 1e-2 } else { DOUBT_PX };
        let roots = if self.stable { (x0.is_finite() && ok(x0), x1.is_finite() && ok(x1)) } else { (ok(x0), ok(x1)) };
        let (x0, x1) = (x0 * self.inv_pitch, x1 * self.inv_pitch);
        match roots {
            (false, false) => self.constant(a0, q),
            (true, true) => {
                let (lo, hi) = if x0 < x1 { (x0, x1) } else { (x1, x0) };
                // Concave p (m > 0) is positive between its roots.
                if self.m > 0.0 { Half::Inside(lo, hi, doubt) } else { Half::Outside(lo, hi, doubt) }
            }
            (a, _) => {
                let x = if a { x0 } else { x1 };
                if self.right_pos {
                    Half::Inside(x, f64::INFINITY, doubt)
                } else {
                    Half::Inside(f64::NEG_INFINITY, x, doubt)
                }
            }
        }
    }

    /// No root: one sign on the whole row.
    fn constant(&self, a0: f64, q: f64) -> Half {
        let right = self.a1 - self.m;
        let positive = if right != 0.0 { right > 0.0 } else { a0 - self.m * q.sqrt() > 0.0 };
        if positive { Half::All } else { Half::Nothing }
    }
}

/// The goal floor's cone on a row: where its three planes hold within `(a, b)`.
enum FloorRun {
    Empty,
    /// One interval (the usual case: every plane's half an interval).
    One(Span),
    /// Several: they are in the interval set passed in.
    Many,
}

/// The goal floor's cone on the row `(ys, q)` within `(a, b)` (column
/// offsets, px): the intersection of the planes' halves, kept as one
/// interval while each half is one (no interval set to maintain), and in
/// `spans` once a half is the outside of an interval. The same set, ends and
/// doubts as applying every half to `spans` in turn.
fn floor_run(planes: &[RowPlane; 3], ys: f64, q: f64, a: f64, b: f64, spans: &mut Spans) -> FloorRun {
    let mut cur = Span { a, b, da: 0.0, db: 0.0 };
    // NaN ends: empty, as `Spans::reset` has it.
    if a.is_nan() || b.is_nan() || a >= b {
        return FloorRun::Empty;
    }
    for (k, fp) in planes.iter().enumerate() {
        match fp.half(ys, q) {
            Half::Inside(ha, hb, d) => {
                if !cur.keep(ha, hb, d) {
                    return FloorRun::Empty;
                }
            }
            Half::All => {}
            Half::Nothing => return FloorRun::Empty,
            h @ Half::Outside(..) => {
                spans.reset(cur.a, cur.b, cur.da, cur.db);
                spans.apply(h);
                for fp in &planes[k + 1..] {
                    if spans.n == 0 {
                        break;
                    }
                    spans.apply(fp.half(ys, q));
                }
                return if spans.n == 0 { FloorRun::Empty } else { FloorRun::Many };
            }
        }
    }
    FloorRun::One(cur)
}

/// The column-offset range `(du0, du1)` (px) of the polar box `pb` on the
/// row at offset `dv` (px), widened by a pixel; `None` off it. A superset of
/// the box's columns: its inner circle is not cut out.
fn ball_columns(pb: &PolarBox, dv: f64) -> Option<(f64, f64)> {
    let w1 = pb.r1 * pb.r1 - dv * dv;
    if w1 < 0.0 {
        return None;
    }
    let (sa, sb) = pb.row_span(dv);
    let w1 = w1.sqrt();
    let (a, b) = (max_f(sa, -w1) - 1.0, min_f(sb, w1) + 1.0);
    (a < b).then_some((a, b))
}

/// `⌊x⌋` as an integer (saturating), without the libm call `f64::floor`
/// costs on the baseline x86-64 target.
pub(super) fn floor_i(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_sub((x < t as f64) as i64)
}

impl View<'_> {
    /// Moments of the goal's pixel mask (the pixels of the polar box `pb`
    /// in the mouth's cone, not in the goal floor's, outside the body's disc,
    /// inside the rim, not hidden by the ball), row by row (module doc).
    /// `floor_box` holds the goal floor's part of `pb`; `ball_box` is the
    /// ball's polar box and `ball_frame` its rows: on them the ball's run is
    /// cut out (its columns are tested one by one where part of the ball may
    /// be behind a side wall).
    // Out of line, as ball_rows: fewer instructions than inlined into
    // `Oracle::moments`, and a profile that splits them.
    #[inline(never)]
    pub(super) fn goal_rows(
        &self,
        pb: &PolarBox,
        floor_box: &PolarBox,
        ball_box: &PolarBox,
        ball_frame: Option<&RowFrame>,
    ) -> MaskMoments {
        let o = self.o;
        let p = o.pitch;
        let Some(rf) = self.row_frame(pb) else {
            return MaskMoments::default();
        };
        // Rows the goal floor cannot reach skip its three planes.
        let floor_rows = self.row_range(floor_box, rf.r0, floor_box.r1.max(rf.r0)).unwrap_or((0, 0));
        let ball_rows = ball_frame.map(|b| (b.j0, b.j1));
        let plane = |n: &Vector3<f64>| RowPlane::new(n, self.f, o.ka, o.kb, p);
        let (bottom, top) = (plane(&self.mouth[0]), plane(&self.mouth[2]));
        let floor_planes = [1, 2, 3].map(|k| plane(&self.floor[k]));
        let f2 = self.f * self.f;
        let (w, cx) = (o.width as i64, o.cx);
        let mut acc = Acc::default();
        let (mut s, mut floor) = (Spans::new(0.0, 0.0, 0.0, 0.0), Spans::new(0.0, 0.0, 0.0, 0.0));
        for j in rf.j0..rf.j1 {
            let dv = j as f64 + 0.5 - o.cy;
            // The posts are exact lines (row_span's slack is their doubt).
            let Some(ys) = self.frame_row(&rf, dv, pb.row_span(dv), &mut s) else {
                continue;
            };
            let q = ys * ys + f2;
            s.apply(bottom.half(ys, q));
            s.apply(top.half(ys, q));
            if s.n == 0 {
                continue;
            }
            // The goal floor's cone: inside its three other planes (it shares
            // the bottom one).
            let lo = s.spans()[0].a;
            let hi = s.spans()[s.n - 1].b;
            if (floor_rows.0..floor_rows.1).contains(&j) {
                // A floor span's cut is in doubt by either of its ends.
                let cut = |s: &mut Spans, fl: &Span| s.cut(fl.a, fl.b, max_f(max_f(fl.da, fl.db), DOUBT_PX));
                match floor_run(&floor_planes, ys, q, lo - 1.0, hi + 1.0, &mut floor) {
                    FloorRun::Empty => {}
                    FloorRun::One(fl) => cut(&mut s, &fl),
                    FloorRun::Many => {
                        for fl in floor.spans() {
                            cut(&mut s, fl);
                        }
                        s.overflow |= floor.overflow;
                    }
                }
            }
            // The ball hides the goal: its run is cut out, or where it may
            // be behind a side wall its columns are decided one by one.
            let on_ball_row = matches!(ball_rows, Some((b0, b1)) if (b0..b1).contains(&j));
            let ball_cols = match (on_ball_row, self.straddle.is_some()) {
                (true, true) => ball_columns(ball_box, dv),
                (true, false) => {
                    s.remove(self.ball_row.half(ys, q));
                    None
                }
                (false, _) => None,
            };
            let exact = |i: i64| self.goal_pixel(i, ys, pb, dv);
            if s.overflow {
                // More pieces than a row's set holds: every pixel of the
                // row's hull by the per-pixel test.
                let (i0, i1) = (floor_i(lo + cx - 0.5), floor_i(hi + cx - 0.5) + 1);
                for i in i0.max(0)..=i1.min(w - 1) {
                    if exact(i) {
                        acc.columns(i, i, cx, j, dv);
                    }
                }
                continue;
            }
            for sp in s.spans() {
                acc.run(sp, cx, w, j, dv, ball_cols, &exact, |i| {
                    let (xs, r2, rt) = self.pixel(i as f64 + 0.5 - cx, ys);
                    self.ball_hides(xs, ys, rt, r2)
                });
            }
        }
        acc.moments()
    }

    /// Moments of the ball's pixel mask (the pixels on the rows `rf` of its
    /// polar box, [`Self::row_frame`], that meet the ball, outside the body's
    /// disc and inside the rim), row by row: on a row the ball's pixels are
    /// one run of its test's [`RowPlane::ball`] (module doc), cut by the
    /// body's disc.
    #[inline(never)]
    pub(super) fn ball_rows(&self, rf: &RowFrame) -> MaskMoments {
        let o = self.o;
        let f2 = self.f * self.f;
        let (w, cx) = (o.width as i64, o.cx);
        let mut acc = Acc::default();
        let mut s = Spans::new(0.0, 0.0, 0.0, 0.0);
        for j in rf.j0..rf.j1 {
            let dv = j as f64 + 0.5 - o.cy;
            let Some(ys) = self.frame_row(rf, dv, (f64::NEG_INFINITY, f64::INFINITY), &mut s) else {
                continue;
            };
            s.apply(self.ball_row.half(ys, ys * ys + f2));
            let exact = |i: i64| {
                let du = i as f64 + 0.5 - cx;
                let (xs, r2, rt) = self.pixel(du, ys);
                (0..w).contains(&i) & (r2 <= self.rim2) & (r2 > self.body2) & self.in_ball(xs, ys, rt, r2)
            };
            for sp in s.spans() {
                acc.run(sp, cx, w, j, dv, None, &exact, |_| false);
            }
        }
        acc.moments()
    }

    /// The rows of the polar box `pb` outside the body's disc; `None` when
    /// none is left.
    // Out of line: inlined twice into `Oracle::moments` it costs more
    // instructions than the calls (callgrind).
    #[inline(never)]
    pub(super) fn row_frame(&self, pb: &PolarBox) -> Option<RowFrame> {
        let p2 = self.o.pitch * self.o.pitch;
        let (rim_px2, body_px2) = (self.rim2 / p2, self.body2 / p2);
        let (r0, r1) = (pb.r0.max(body_px2.sqrt()), pb.r1);
        if r0 >= r1 {
            return None;
        }
        let (j0, j1) = self.row_range(pb, r0, r1)?;
        Some(RowFrame { rim_px2, body_px2, r0, j0, j1 })
    }

    /// The row at offset `dv` (px): its sensor ordinate `y_s` (mm), and in
    /// `s` its set before the object's own tests, the column offsets within
    /// `span` (px) inside the rim and the frame (column centres lie in `(−cx,
    /// w − cx)`) and outside the body's disc; `None` where that is empty.
    #[inline(always)]
    fn frame_row(&self, rf: &RowFrame, dv: f64, (sa, sb): (f64, f64), s: &mut Spans) -> Option<f64> {
        let o = self.o;
        let rim = rf.rim_px2 - dv * dv;
        if rim <= 0.0 {
            return None;
        }
        let rim = rim.sqrt();
        let (a, b) = (max_f(max_f(sa, -rim), -o.cx), min_f(min_f(sb, rim), o.width as f64 - o.cx));
        let on_rim = |x: f64| if x.abs() == rim { DOUBT_PX } else { 0.0 };
        s.reset(a, b, on_rim(a), on_rim(b));
        let body = rf.body_px2 - dv * dv;
        if body > 0.0 {
            let b = body.sqrt();
            s.cut(-b, b, DOUBT_PX);
        }
        (s.n > 0).then_some(-dv * o.pitch)
    }

    /// Rows `j0..j1` (clamped to the image) that the polar box at radii
    /// `r0..r1` (px) can reach; `None` when empty.
    fn row_range(&self, pb: &PolarBox, r0: f64, r1: f64) -> Option<(u32, u32)> {
        let o = self.o;
        let (_, _, dv0, dv1) = pb.bounds(r0, r1);
        let (j0, j1) = centres_within(o.cy + dv0, o.cy + dv1, o.height);
        (j0 < j1).then_some((j0, j1))
    }

    /// The per-pixel `f64` decision of the goal's pixel at column `i` on the
    /// row of offset `dv` (px), ordinate `ys` (mm), where a run's end is in doubt.
    fn goal_pixel(&self, i: i64, ys: f64, pb: &PolarBox, dv: f64) -> bool {
        let o = self.o;
        if i < 0 || i >= o.width as i64 {
            return false;
        }
        let du = i as f64 + 0.5 - o.cx;
        let (sa, sb) = pb.row_span(dv);
        let (xs, r2, rt) = self.pixel(du, ys);
        (du >= sa) & (du <= sb) & (r2 <= self.rim2) & (r2 > self.body2) & self.open_goal(xs, ys, rt)
            && !self.ball_hides(xs, ys, rt, r2)
    }
}

/// The rows `j0..j1` of an object's polar box and the image's circles on
/// them: squared radii (px²) of the rim and of the body's disc, and the
/// box's inner radius cut to the body's (px).
pub(super) struct RowFrame {
    rim_px2: f64,
    body_px2: f64,
    r0: f64,
    j0: u32,
    j1: u32,
}

/// Running pixel moments: count, twice the sum of column indices (a run's
/// sum is `(i₀ + i₁) n / 2`: kept whole), sum of row indices, smallest
/// squared radius (px², infinite before the first pixel).
#[derive(Debug)]
struct Acc {
    n: u64,
    si2: i64,
    sj: u64,
    rmin2: f64,
}

impl Default for Acc {
    fn default() -> Self {
        Self { n: 0, si2: 0, sj: 0, rmin2: f64::INFINITY }
    }
}

impl Acc {
    fn add(&mut self, i0: i64, i1: i64, j: u32, du_min: f64, dv: f64) {
        let n = (i1 - i0 + 1) as u64;
        self.n += n;
        self.si2 += (i0 + i1) * n as i64;
        self.sj += n * j as u64;
        self.rmin2 = min_f(du_min * du_min + dv * dv, self.rmin2);
    }

    /// Adds the columns `i0..=i1` of row `j` (offset `dv`) analytically.
    fn columns(&mut self, i0: i64, i1: i64, cx: f64, j: u32, dv: f64) {
        if i0 > i1 {
            return;
        }
        let du = |i: i64| i as f64 + 0.5 - cx;
        let (d0, d1) = (du(i0), du(i1));
        let du_min = if d0 >= 0.0 {
            d0
        } else if d1 <= 0.0 {
            -d1
        } else {
            let c = floor_i(cx - 0.5);
            min_f(du(c).abs(), du(c + 1).abs())
        };
        self.add(i0, i1, j, du_min, dv);
    }

    /// Adds the pixel centres of the span `sp` (column offsets, px) on row
    /// `j` of the image `w` columns wide: ends in doubt decided by `exact`,
    /// columns within `ball` (offsets, px) decided one by one, keeping those
    /// not `hidden` by the ball.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        sp: &Span,
        cx: f64,
        w: i64,
        j: u32,
        dv: f64,
        ball: Option<(f64, f64)>,
        exact: &impl Fn(i64) -> bool,
        hidden: impl Fn(i64) -> bool,
    ) {
        // Columns i with sp.a < i + ½ − cx < sp.b.
        let (xa, xb) = (sp.a + cx - 0.5, sp.b + cx - 0.5);
        let (t0, t1) = (floor_i(xa), floor_i(xb));
        let mut i0 = t0 + 1;
        let mut i1 = if xb == t1 as f64 { t1 - 1 } else { t1 };
        // The column centre nearest `x` (`⌊x + ½⌋`) when `x` is within `d`
        // of it, from `x`'s floor `t` (the fraction `x − t` is exact): doubts
        // are far below ½.
        let near = |x: f64, t: i64, d: f64| {
            let frac = x - t as f64;
            if d <= 0.0 {
                None
            } else if frac < d {
                Some(t)
            } else if 1.0 - frac < d {
                Some(t + 1)
            } else {
                None
            }
        };
        if let Some(k) = near(xa, t0, sp.da) {
            i0 = if exact(k) { k } else { k + 1 };
        }
        if let Some(k) = near(xb, t1, sp.db) {
            i1 = if exact(k) { k } else { k - 1 };
        }
        let (i0, i1) = (i0.max(0), i1.min(w - 1));
        let Some((ba, bb)) = ball else {
            self.columns(i0, i1, cx, j, dv);
            return;
        };
        let (c0, c1) = (floor_i(ba + cx - 0.5).max(i0), (floor_i(bb + cx - 0.5) + 1).min(i1));
        if c0 > c1 {
            self.columns(i0, i1, cx, j, dv);
            return;
        }
        self.columns(i0, c0 - 1, cx, j, dv);
        for i in c0..=c1 {
            if !hidden(i) {
                self.columns(i, i, cx, j, dv);
            }
        }
        self.columns(c1 + 1, i1, cx, j, dv);
    }

    fn moments(&self) -> MaskMoments {
        if self.n == 0 {
            return MaskMoments::default();
        }
        let mean = |s: f64| s / self.n as f64 + 0.5;
        MaskMoments {
            count: self.n as u32,
            centroid: (mean(self.si2 as f64 / 2.0), mean(self.sj as f64)),
            min_radius: self.rmin2.sqrt(),
        }
    }
}

mod spans;
#[cfg(test)]
mod tests;
