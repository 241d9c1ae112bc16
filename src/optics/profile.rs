//! A turned mirror given by points of its profile (`[mirror] profile_mm`,
//! docs/design.md §10): its monotone cubic and the f64 trace of a ray to it.

use nalgebra::Vector3;

/// Most points of a turned profile (`[mirror] profile_mm`).
pub const MAX_PROFILE_POINTS: usize = 64;

/// A turned mirror given as points `(ρ, z)` of its profile, the vertex at
/// `ρ = 0`, `z` above it: a monotone cubic (Fritsch–Butland slopes, slope 0
/// on the axis, where the surface of revolution is smooth), heights never
/// falling outwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// `(ρ, z, dz/dρ)` at each knot (mm, mm, unitless); `n` of them used.
    knots: [[f64; 3]; MAX_PROFILE_POINTS],
    n: usize,
    /// Rim radius (mm), at most the last knot's ρ.
    pub rim: f64,
}

impl Profile {
    /// The profile through `points` (`(ρ, z)`, mm, ρ strictly increasing from
    /// 0, z not decreasing; checked by the scene), cut at `rim`.
    pub fn new(points: &[[f64; 2]], rim: f64) -> Self {
        let n = points.len().min(MAX_PROFILE_POINTS);
        let p = &points[..n];
        let z0 = p[0][1];
        let delta: Vec<f64> = p.windows(2).map(|w| (w[1][1] - w[0][1]) / (w[1][0] - w[0][0])).collect();
        let mut knots = [[0.0; 3]; MAX_PROFILE_POINTS];
        for k in 0..n {
            let slope = if k == 0 {
                0.0
            } else if k == n - 1 {
                // The three-point end slope, kept monotone.
                let (h1, h0) = (p[k][0] - p[k - 1][0], p[k - 1][0] - p[k - 2][0]);
                let (d1, d0) = (delta[k - 1], delta[k - 2]);
                let m = ((2.0 * h1 + h0) * d1 - h1 * d0) / (h1 + h0);
                if m * d1 <= 0.0 {
                    0.0
                } else if d0 * d1 <= 0.0 && m.abs() > 3.0 * d1.abs() {
                    3.0 * d1
                } else {
                    m
                }
            } else {
                let (h0, h1) = (p[k][0] - p[k - 1][0], p[k + 1][0] - p[k][0]);
                let (d0, d1) = (delta[k - 1], delta[k]);
                if d0 * d1 <= 0.0 { 0.0 } else { 3.0 * (h0 + h1) / ((2.0 * h1 + h0) / d0 + (h1 + 2.0 * h0) / d1) }
            };
            knots[k] = [p[k][0], p[k][1] - z0, slope];
        }
        Profile { knots, n, rim }
    }

    /// The knots `(ρ, z, dz/dρ)` (mm, mm above the vertex, unitless).
    pub fn knots(&self) -> &[[f64; 3]] {
        &self.knots[..self.n]
    }

    /// The cubic piece that serves radius `rho` (mm): the one from knot `i`
    /// to knot `i + 1`, the first or the last beyond the knots.
    pub fn piece(&self, rho: f64) -> usize {
        self.knots[..self.n].partition_point(|q| q[0] <= rho).clamp(1, self.n - 1) - 1
    }

    /// Height above the vertex (mm) and slope at radius `rho` (mm, within the profile).
    pub fn eval(&self, rho: f64) -> (f64, f64) {
        let k = &self.knots[..self.n];
        let i = self.piece(rho);
        let ([x0, y0, m0], [x1, y1, m1]) = (k[i], k[i + 1]);
        let h = x1 - x0;
        let t = (rho - x0) / h;
        let (t2, t3) = (t * t, t * t * t);
        let z = (2.0 * t3 - 3.0 * t2 + 1.0) * y0
            + (t3 - 2.0 * t2 + t) * h * m0
            + (-2.0 * t3 + 3.0 * t2) * y1
            + (t3 - t2) * h * m1;
        let dz = ((6.0 * t2 - 6.0 * t) * y0
            + (3.0 * t2 - 4.0 * t + 1.0) * h * m0
            + (-6.0 * t2 + 6.0 * t) * y1
            + (3.0 * t2 - 2.0 * t) * h * m1)
            / h;
        (z, dz)
    }

    /// The first point of the profile's surface hit by `o + t d`, `t > 0`
    /// (vertex frame), within the rim: marched, then bisected.
    pub fn hit(&self, o: Vector3<f64>, d: Vector3<f64>) -> Option<f64> {
        self.hit_within(o, d, self.rim)
    }

    /// [`Profile::hit`] on the surface within radius `limit` (mm; past the
    /// last knot, its last cubic continued).
    pub fn hit_within(&self, o: Vector3<f64>, d: Vector3<f64>, limit: f64) -> Option<f64> {
        let gap = |t: f64| -> Option<f64> {
            let p = o + t * d;
            let r2 = p.x * p.x + p.y * p.y;
            (r2 <= limit * limit).then(|| p.z - self.eval(r2.sqrt()).0)
        };
        // Far enough to pass the rim's height or leave its cylinder.
        let top = self.eval(limit).0 + 1.0;
        let t_end = if d.z > 0.0 { (top - o.z) / d.z } else { return None };
        // Steps of about 2 mm for the shipped profile: the gap changes sign
        // once per crossing, and a crossing past the rim is caught below.
        let steps = 64;
        let (mut lo, mut hi) = (0.0, None);
        for k in 1..=steps {
            let t = t_end * k as f64 / steps as f64;
            match gap(t) {
                Some(g) if g >= 0.0 => {
                    hi = Some(t);
                    break;
                }
                Some(_) => lo = t,
                None => {
                    // Past the rim: the surface may still be met before the
                    // ray leaves the rim's cylinder, where |o + t d|_xy = limit.
                    let (a, b) = (d.x * d.x + d.y * d.y, o.x * d.x + o.y * d.y);
                    let c = o.x * o.x + o.y * o.y - limit * limit;
                    let mut exit = ((-b + (b * b - a * c).max(0.0).sqrt()) / a).clamp(lo, t);
                    // Rounding may leave the exit a hair outside.
                    for _ in 0..8 {
                        if gap(exit).is_some() {
                            break;
                        }
                        exit = lo + (exit - lo) * (1.0 - 1e-12);
                    }
                    if gap(exit).is_some_and(|g| g >= 0.0) {
                        hi = Some(exit);
                        break;
                    }
                    return None;
                }
            }
        }
        let mut hi = hi?;
        // The crossing: Illinois false position on the bracket [lo, hi]
        // (gap < 0 at lo, ≥ 0 at hi), a bisection where a gap is unknown.
        let (mut g_lo, mut g_hi) = (gap(lo), gap(hi));
        let tol = 1e-13 * t_end.max(1.0);
        let mut last = 0i8;
        for _ in 0..100 {
            if hi - lo <= tol {
                break;
            }
            let mid = match (g_lo, g_hi) {
                (Some(a), Some(b)) if b > a => {
                    let m = hi - b * (hi - lo) / (b - a);
                    if m > lo && m < hi { m } else { 0.5 * (lo + hi) }
                }
                _ => 0.5 * (lo + hi),
            };
            match gap(mid) {
                Some(g) if g >= 0.0 => {
                    (hi, g_hi) = (mid, Some(g));
                    if last == 1 {
                        g_lo = g_lo.map(|v| 0.5 * v);
                    }
                    last = 1;
                }
                g => {
                    (lo, g_lo) = (mid, g);
                    if last == -1 {
                        g_hi = g_hi.map(|v| 0.5 * v);
                    }
                    last = -1;
                }
            }
        }
        Some(hi)
    }
}
