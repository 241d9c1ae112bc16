//! The best central (unified) model of a coaxial camera that has no exact
//! one (docs/design.md §10: the sphere, the cone, a pinhole off the
//! hyperboloid's focus): a viewpoint on the mirror axis, `ξ` and `γ`
//! chosen to minimise the image-radius residual over scene points 0.3–6 m
//! away and 0–0.9 m high, and the residual reported.
//!
//! A mirror offset or tilted against the camera has no radial image: its
//! fit takes points at every azimuth, the principal point `(c_x, c_y)` free
//! besides `ξ`, `γ` and the viewpoint (on the camera's axis), and the
//! residual is the image distance.

use nalgebra::Vector3;

use crate::optics::MirrorCamera;

/// A fitted unified model: the viewpoint's height (mm above the floor, on
/// the axis), `ξ`, `γ` (px), the principal point, and its residuals (px)
/// over the sample points: of the image radius (a coaxial camera) or of the
/// image position (a misaligned one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentralFit {
    pub viewpoint_height_mm: f64,
    pub xi: f64,
    pub gamma_px: f64,
    /// Principal point `(u, v)` (px, docs/design.md §3 convention: the image
    /// centre is `(W/2, H/2)`): the image centre for a coaxial camera,
    /// fitted for a misaligned one.
    pub principal_px: (f64, f64),
    /// Whether the principal point was fitted (a misaligned mirror): the
    /// residuals are then of the image position.
    pub principal_fitted: bool,
    pub rms_px: f64,
    pub max_px: f64,
    /// Sample points the camera sees, out of those tried.
    pub points: usize,
}

/// Scene points straight ahead (azimuth 0; a coaxial camera is the same at
/// every azimuth), robot frame, with the image radius (px) the traced
/// camera sees each at.
fn samples(cam: &MirrorCamera) -> Vec<(f64, f64, f64)> {
    let (cx, cy) = cam.centre();
    let mut v = Vec::new();
    for i in 0..48 {
        let d = 300.0 * (20.0f64).powf(i as f64 / 47.0); // 0.3 to 6 m
        for j in 0..10 {
            let z = 900.0 * j as f64 / 9.0;
            if let Some((u, w)) = cam.project(Vector3::new(d, 0.0, z)) {
                v.push((d, z, (u - cx).hypot(w - cy)));
            }
        }
    }
    v
}

/// `γ` by least squares for `ξ` over the samples seen from one viewpoint
/// (`(cos α, sin α, r)` each), and the residuals' sum of squares and
/// largest; `None` where the model cannot image a sample (`ξ ≤ sin α`).
fn solve(seen: &[(f64, f64, f64)], xi: f64) -> Option<(f64, f64, f64)> {
    let (mut num, mut den) = (0.0, 0.0);
    for &(cos_a, sin_a, r) in seen {
        if xi - sin_a <= 1e-9 {
            return None;
        }
        let g = cos_a / (xi - sin_a);
        num += r * g;
        den += g * g;
    }
    let gamma = num / den;
    let (mut sse, mut worst): (f64, f64) = (0.0, 0.0);
    for &(cos_a, sin_a, r) in seen {
        let e = gamma * cos_a / (xi - sin_a) - r;
        sse += e * e;
        worst = worst.max(e.abs());
    }
    Some((gamma, sse, worst))
}

/// The best `(ξ, γ, SSE, max)` at viewpoint height `z0`: a grid over `ξ`,
/// then golden-section refinement. The samples' elevations from the
/// viewpoint are taken once here, not per `ξ` tried.
fn best_xi(s: &[(f64, f64, f64)], z0: f64) -> Option<(f64, f64, f64, f64)> {
    let seen: Vec<(f64, f64, f64)> = s
        .iter()
        .map(|&(d, z, r)| {
            let (sin_a, cos_a) = (z - z0).atan2(d).sin_cos();
            (cos_a, sin_a, r)
        })
        .collect();
    let s = &seen;
    let cost = |xi: f64| solve(s, xi).map_or(f64::INFINITY, |(_, sse, _)| sse);
    let (lo, hi) = (0.0, 4.0);
    let n = 80;
    let k = (0..=n).min_by(|&a, &b| {
        let x = |i: usize| lo + (hi - lo) * i as f64 / n as f64;
        cost(x(a)).total_cmp(&cost(x(b)))
    })?;
    let step = (hi - lo) / n as f64;
    let xi = golden(cost, (lo + step * (k as f64 - 1.0)).max(lo), (lo + step * (k as f64 + 1.0)).min(hi));
    let (gamma, sse, worst) = solve(s, xi)?;
    Some((xi, gamma, sse, worst))
}

/// The minimum of `f` on `[a, b]` by golden-section search.
fn golden(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if f(c) < f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// The best central fit of the traced camera `cam` (a misaligned mirror's
/// with its principal point, [`fit_misaligned`]); `None` when it sees too
/// few of the sample points.
pub fn fit_central(cam: &MirrorCamera) -> Option<CentralFit> {
    if !cam.aligned() {
        return fit_misaligned(cam);
    }
    let s = samples(cam);
    if s.len() < 20 {
        return None;
    }
    // The viewpoint between the camera and well above the mirror.
    let (lo, hi) = (cam.camera_height, cam.shift.z + 10.0 * cam.surface.rim().max(10.0));
    let cost = |z0: f64| best_xi(&s, z0).map_or(f64::INFINITY, |b| b.2);
    let n = 60;
    let at = |i: usize| lo + (hi - lo) * i as f64 / n as f64;
    let k = (0..=n).min_by(|&a, &b| cost(at(a)).total_cmp(&cost(at(b))))?;
    let z0 = golden(cost, at(k.saturating_sub(1)), at((k + 1).min(n)));
    let (xi, gamma, sse, max_px) = best_xi(&s, z0)?;
    Some(CentralFit {
        viewpoint_height_mm: z0,
        xi,
        gamma_px: gamma,
        principal_px: cam.centre(),
        principal_fitted: false,
        rms_px: (sse / s.len() as f64).sqrt(),
        max_px,
        points: s.len(),
    })
}

/// Scene points at 12 azimuths, 24 distances 0.3–6 m and 6 heights 0–0.9 m
/// (robot frame, mm), with the pixel `(u, v)` (px) the traced camera sees
/// each at.
fn samples_2d(cam: &MirrorCamera) -> Vec<(Vector3<f64>, f64, f64)> {
    let mut v = Vec::new();
    for k in 0..12 {
        let (sa, ca) = (k as f64 * std::f64::consts::TAU / 12.0).sin_cos();
        for i in 0..24 {
            let d = 300.0 * (20.0f64).powf(i as f64 / 23.0);
            for j in 0..6 {
                let p = Vector3::new(d * ca, d * sa, 900.0 * j as f64 / 5.0);
                if let Some((u, w)) = cam.project(p) {
                    v.push((p, u, w));
                }
            }
        }
    }
    v
}

/// The unified model's normalised image point of each sample seen from a
/// viewpoint at height `z0` (mm): the unit direction in the camera frame
/// of [`crate::calib`] (`x = −Y`, `y = −X`, `z = −(Z − z0)`), kept with its pixel.
fn directions(s: &[(Vector3<f64>, f64, f64)], z0: f64) -> Vec<(Vector3<f64>, f64, f64)> {
    s.iter().map(|&(p, u, v)| (Vector3::new(-p.y, -p.x, -(p.z - z0)).normalize(), u, v)).collect()
}

/// `γ`, `c_x`, `c_y` by linear least squares for `ξ` over the samples'
/// directions, and the image-distance residuals' sum of squares and
/// largest; `None` where the model cannot image a sample (`z + ξ ≤ 0`).
fn solve_2d(seen: &[(Vector3<f64>, f64, f64)], xi: f64) -> Option<(f64, f64, f64, f64, f64)> {
    let n = seen.len() as f64;
    let mut m = Vec::with_capacity(seen.len());
    for &(s, u, v) in seen {
        let den = s.z + xi;
        if den <= 1e-9 {
            return None;
        }
        m.push((s.x / den, s.y / den, u, v));
    }
    // u = γ a + c_x, v = γ b + c_y: the centred normal equation for γ.
    let mean = m.iter().fold([0.0; 4], |acc, &(a, b, u, v)| [acc[0] + a, acc[1] + b, acc[2] + u, acc[3] + v]);
    let [ma, mb, mu, mv] = mean.map(|x| x / n);
    let (mut num, mut den) = (0.0, 0.0);
    for &(a, b, u, v) in &m {
        num += (a - ma) * (u - mu) + (b - mb) * (v - mv);
        den += (a - ma).powi(2) + (b - mb).powi(2);
    }
    let gamma = num / den;
    let (cx, cy) = (mu - gamma * ma, mv - gamma * mb);
    let (mut sse, mut worst): (f64, f64) = (0.0, 0.0);
    for &(a, b, u, v) in &m {
        let e2 = (gamma * a + cx - u).powi(2) + (gamma * b + cy - v).powi(2);
        sse += e2;
        worst = worst.max(e2.sqrt());
    }
    Some((gamma, cx, cy, sse, worst))
}

/// The best `(ξ, γ, c_x, c_y, SSE, max)` at viewpoint height `z0`, as [`best_xi`].
fn best_xi_2d(s: &[(Vector3<f64>, f64, f64)], z0: f64) -> Option<(f64, [f64; 5])> {
    let seen = directions(s, z0);
    let cost = |xi: f64| solve_2d(&seen, xi).map_or(f64::INFINITY, |r| r.3);
    let (lo, hi) = (0.0, 4.0);
    let n = 80;
    let x = |i: usize| lo + (hi - lo) * i as f64 / n as f64;
    let k = (0..=n).min_by(|&a, &b| cost(x(a)).total_cmp(&cost(x(b))))?;
    let step = (hi - lo) / n as f64;
    let xi = golden(cost, (lo + step * (k as f64 - 1.0)).max(lo), (lo + step * (k as f64 + 1.0)).min(hi));
    let (gamma, cx, cy, sse, worst) = solve_2d(&seen, xi)?;
    Some((xi, [gamma, cx, cy, sse, worst]))
}

/// The best central fit of a misaligned traced camera: the viewpoint on the
/// camera's axis (between the camera and well above the mirror), `ξ`, `γ`
/// and the principal point, minimising the image-distance residual over
/// [`samples_2d`]'s points.
fn fit_misaligned(cam: &MirrorCamera) -> Option<CentralFit> {
    let s = samples_2d(cam);
    if s.len() < 20 {
        return None;
    }
    let (lo, hi) = (cam.camera_height, cam.shift.z + 10.0 * cam.surface.rim().max(10.0));
    let cost = |z0: f64| best_xi_2d(&s, z0).map_or(f64::INFINITY, |b| b.1[3]);
    let n = 60;
    let at = |i: usize| lo + (hi - lo) * i as f64 / n as f64;
    let k = (0..=n).min_by(|&a, &b| cost(at(a)).total_cmp(&cost(at(b))))?;
    let z0 = golden(cost, at(k.saturating_sub(1)), at((k + 1).min(n)));
    let (xi, [gamma, cx, cy, sse, max_px]) = best_xi_2d(&s, z0)?;
    Some(CentralFit {
        viewpoint_height_mm: z0,
        xi,
        gamma_px: gamma,
        principal_px: (cx, cy),
        principal_fitted: true,
        rms_px: (sse / s.len() as f64).sqrt(),
        max_px,
        points: s.len(),
    })
}
