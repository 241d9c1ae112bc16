//! The per-pixel tests of [`super::View::ball_scan`] in `f32`, four pixels side
//! by side, with a doubt band: a test whose `f32` value lies within its
//! band of zero is decided again in `f64`, by exactly the arithmetic of the
//! one-pixel-at-a-time path, so the pixel sets are those of the `f64`
//! tests.
//!
//! # The bands
//!
//! One rearrangement first: with the default mirror `k_a ≈ k_b` (−10.74
//! and −10.69), so `r tan α = k_a f − k_b √(r² + f²)` cancels to a few
//! hundredths of its terms and would lose that much precision in `f32`.
//! The lanes use the same value as
//!
//! ```text
//! r tan α = ((k_a² − k_b²) f² − k_b² r²) / (k_a f + k_b √(r² + f²))
//! ```
//!
//! whose denominator adds terms of one sign (`k_a`, `k_b` share the sign of
//! `b² − c²`) and whose numerator's constant `(k_a − k_b)(k_a + k_b) f²` is
//! formed in `f64`.
//!
//! With `u = 2⁻²⁴` the unit round-off of `f32`, every input of a test (the
//! pixel's `x_s`, `y_s`, the direction's `r tan α`, the constants rounded
//! from `f64`) carries an error of a few `u` of its bound, and each test is
//! a short sum of products, so its absolute error is a few `u` times the sum
//! of the absolute values of its terms. Inside the rim (the only pixels
//! whose decision counts) those sums are bounded per frame: `|x_s|, |y_s| ≤
//! R` (the rim's sensor radius) and `|r tan α| ≤ T = (|k_a² − k_b²| f² +
//! k_b² R²) / ((|k_a| + |k_b|) f)`, so
//!
//! - a plane `n · d`: `M = (|n_x| + |n_y|) R + |n_z| T`;
//! - the ball's `C · d` the same with `C`, and its discriminant `(C·d)² −
//!   k |d|²` at most `M_C² + k (R² + T²)`;
//! - the rim's and the body's `r² − r²_edge`: at most `r²_rim`.
//!
//! Worked through, the errors are at most about 10 `u` times `M` for a
//! plane, 25 `u` times its bound for the ball's discriminant (the two
//! squares cancel near the silhouette) and 3 `u` times `r²_rim` for the
//! circles. The band is [`TOL`] `= 2⁻¹⁷` (128 `u`) times the bound: above
//! every error, so a value outside it has the sign of the exact value (and
//! of the `f64` value, whose error is 2²⁹ times smaller again). In pixels the
//! band is thin: a few hundredths of a pixel for the smallest balls (whose
//! discriminant is small against its terms), so few pixels are tested twice.

use nalgebra::Vector3;
use wide::{CmpGe, CmpGt, CmpLe, CmpLt, f32x4};

/// Pixels tested side by side: one SSE register of `f32` (rows of a small
/// ball are a few pixels long, so wider chunks would mostly be padding).
pub(super) const LANES: usize = 4;

/// Four `f32` lanes; a comparison gives a mask (all bits set where true).
pub(super) type V = f32x4;

/// Relative width of the doubt bands (see the module doc): 2⁻¹⁷ = 128 `u`,
/// five times the error bound of the ball's discriminant (about 25 `u` of
/// its terms' bound) and more for the plane tests (about 10 `u`).
const TOL: f64 = 1.0 / 131072.0;

/// A sign test `n · d > 0` in `f32` and its band.
#[derive(Debug, Clone, Copy)]
pub(super) struct Plane32 {
    n: [V; 3],
    band: V,
}

impl Plane32 {
    /// `n · d` of the directions `d = (y_s, −x_s, r tan α)`, as [`super::side`].
    fn side(&self, px: &Px32) -> V {
        self.n[0] * px.ys - self.n[1] * px.xs + self.n[2] * px.rt
    }
}

/// Four pixels' directions in `f32`: `x_s`, `y_s` (sensor mm), `r tan α`,
/// `r²`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Px32 {
    pub xs: V,
    pub ys: V,
    pub rt: V,
    pub r2: V,
}

/// The ball's cone test in `f32` with its bands.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ball32 {
    c: Plane32,
    k: V,
    band: V,
}

impl Ball32 {
    /// Masks of "meets the ball" (as [`super::View::in_ball`]) and of the bands.
    pub(super) fn test(&self, px: &Px32) -> (V, V) {
        let cd = self.c.side(px);
        let g = cd * cd - self.k * (px.r2 + px.rt * px.rt);
        (cd.cmp_gt(V::ZERO) & g.cmp_ge(V::ZERO), cd.abs().cmp_le(self.c.band) | g.abs().cmp_le(self.band))
    }
}

/// The frame's constants in `f32`: the camera and the bounds of the bands.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame32 {
    /// Pixel pitch (mm), image centre column (px; a multiple of ½, so the
    /// offsets `du` of pixel centres are exact in `f32`), `f²` (mm²), `k_a f`
    /// (mm), `k_b`, `k_b²` and `(k_a² − k_b²) f²` (mm²).
    p: V,
    pub cx: V,
    f2: V,
    kaf: V,
    kb: V,
    kb2: V,
    num: V,
    /// Squared sensor radii of the rim and the body's edge (mm²) and the band
    /// of both tests (mm²).
    rim2: V,
    body2: V,
    r2_band: V,
    /// `R` and `T` of the module doc (mm).
    r: f64,
    t: f64,
}

impl Frame32 {
    /// The constants of a frame: pitch (mm), centre column (px), focal
    /// length (mm), `k_a`, `k_b`, and the squared sensor radii of the rim and
    /// the body (mm²).
    pub(super) fn new(p: f64, cx: f64, f: f64, ka: f64, kb: f64, rim2: f64, body2: f64) -> Self {
        let v = |x: f64| V::splat(x as f32);
        let num = (ka - kb) * (ka + kb) * f * f;
        Self {
            p: v(p),
            cx: v(cx),
            f2: v(f * f),
            kaf: v(ka * f),
            kb: v(kb),
            kb2: v(kb * kb),
            num: v(num),
            rim2: v(rim2),
            body2: v(body2),
            r2_band: v(TOL * rim2),
            r: rim2.sqrt(),
            t: (num.abs() + kb * kb * rim2) / ((ka.abs() + kb.abs()) * f),
        }
    }

    /// `M` of the module doc for the normal `n`.
    fn bound(&self, n: &Vector3<f64>) -> f64 {
        (n.x.abs() + n.y.abs()) * self.r + n.z.abs() * self.t
    }

    fn plane(&self, n: &Vector3<f64>) -> Plane32 {
        let v = |x: f64| V::splat(x as f32);
        Plane32 { n: [v(n.x), v(n.y), v(n.z)], band: v(TOL * self.bound(n)) }
    }

    /// The ball of centre `c` from the focus (mm), `k = |C|² − ρ²` (mm²).
    pub(super) fn ball(&self, c: &Vector3<f64>, k: f64) -> Ball32 {
        let m = self.bound(c);
        let band = TOL * (m * m + k * (self.r * self.r + self.t * self.t));
        Ball32 { c: self.plane(c), k: V::splat(k as f32), band: V::splat(band as f32) }
    }

    /// The directions of the pixels at column offsets `du` (px) on the row
    /// of sensor ordinate `ys` (mm), and the masks of "inside the rim and
    /// outside the body's disc" and of those two tests' doubt.
    pub(super) fn pixels(&self, du: V, ys: V) -> (Px32, V, V) {
        let xs = du * self.p;
        let r2 = xs * xs + ys * ys;
        let rt = (self.num - self.kb2 * r2) / (self.kaf + self.kb * (r2 + self.f2).sqrt());
        let inside = r2.cmp_le(self.rim2) & r2.cmp_gt(self.body2);
        let doubt = (r2 - self.rim2).abs().cmp_le(self.r2_band) | (r2 - self.body2).abs().cmp_le(self.r2_band);
        (Px32 { xs, ys, rt, r2 }, inside, doubt)
    }
}

/// Lane `k` of the mask `m` is set.
pub(super) fn lane(m: V, k: usize) -> bool {
    m.move_mask() & (1 << k) != 0
}

/// `a < b` lanewise, as a mask.
pub(super) fn less(a: V, b: V) -> V {
    a.cmp_lt(b)
}
