//! The best central (unified) model of a coaxial camera that has no exact
//! one (docs/design.md §10: the sphere, the cone, a pinhole off the
//! hyperboloid's focus): a viewpoint on the mirror axis, `ξ` and `γ`
//! chosen to minimise the image-radius residual over scene points 0.3–6 m
//! away and 0–0.9 m high, and the residual reported.

use nalgebra::Vector3;

use crate::optics::MirrorCamera;

/// A fitted unified model: the viewpoint's height (mm above the floor, on
/// the axis), `ξ`, `γ` (px), and its image-radius residuals (px) over the
/// sample points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentralFit {
    pub viewpoint_height_mm: f64,
    pub xi: f64,
    pub gamma_px: f64,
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

/// The best central fit of the coaxial traced camera `cam`; `None` when it
/// sees too few of the sample points.
pub fn fit_central(cam: &MirrorCamera) -> Option<CentralFit> {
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
        rms_px: (sse / s.len() as f64).sqrt(),
        max_px,
        points: s.len(),
    })
}
