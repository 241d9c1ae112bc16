//! A plain-Rust twin of the GPU moments pass (`render_features` and
//! `reduce_features` in `shaders/omni.wgsl`), for testing it: the colour
//! rule on the frame's 8-bit colour, the per-row sums in the shader's fixed
//! point ([`FIX`] units per px, 32-bit wrapping integers, `f32` offsets) and
//! the reduction into 64-bit (lo, hi) pairs, operation for operation.
//! `tests/moments.rs` holds the GPU to it exactly on rendered frames.

use bytemuck::Zeroable;
use image::RgbImage;

pub use crate::render::RowSums;
use crate::render::{BlobMoments, FeatureGpu, Params};

/// The shader's fixed point (`FIX`): units per px of the coordinate sums.
pub const FIX: f32 = 16.0;
/// The shader's `BIG`: the squared offset of a row without a blue pixel (px²).
const BIG: f32 = 1e30;

/// `is_colour` of the shader: `rule` = (channel, min level, min margin,
/// round(min ratio · 256)) on 8-bit levels held exactly in `f32`.
fn is_colour([r, g, b]: [f32; 3], rule: [u32; 4]) -> bool {
    let (d, m) = match rule[0] {
        0 => (r, g.max(b)),
        1 => (g, r.max(b)),
        _ => (b, r.max(g)),
    };
    let diff = (d - m).max(0.0);
    d >= rule[1] as f32 && diff >= rule[2] as f32 && diff * 256.0 >= rule[3] as f32 * d
}

/// `render_features` for one row: `row` holds its RGB bytes (3 per px),
/// `cx` is the principal point's column (px), the rules are
/// [`crate::scene::ColourRule::gpu_words`].
pub fn row_sums(row: &[u8], cx: f32, red_rule: [u32; 4], blue_rule: [u32; 4]) -> RowSums {
    let mut s = RowSums { blue_du2: BIG, ..RowSums::zeroed() };
    for (x, p) in row.chunks_exact(3).enumerate() {
        let q = [f32::from(p[0]), f32::from(p[1]), f32::from(p[2])];
        // The offsets only where a pixel counts (most do not): the same
        // values, cheaper.
        let fu = || ((x as f32 + 0.5) * FIX) as u32;
        if is_colour(q, red_rule) {
            s.red_n = s.red_n.wrapping_add(1);
            s.red_su = s.red_su.wrapping_add(fu());
        } else if is_colour(q, blue_rule) {
            let du = x as f32 + 0.5 - cx;
            s.blue_n = s.blue_n.wrapping_add(1);
            s.blue_su = s.blue_su.wrapping_add(fu());
            s.blue_du2 = s.blue_du2.min(du * du);
        }
    }
    s
}

/// `reduce_features`: the rows of one frame, top to bottom, with `cy` the
/// principal point's row (px).
pub fn reduce(rows: &[RowSums], cy: f32) -> FeatureGpu {
    let mut f = FeatureGpu { blue_rmin: u32::MAX, ..FeatureGpu::zeroed() };
    // A 64-bit sum as a (lo, hi) pair: carry when lo wraps.
    let add = |lo: &mut u32, hi: &mut u32, v: u32| {
        *lo = lo.wrapping_add(v);
        *hi = hi.wrapping_add(u32::from(*lo < v));
    };
    for (y, r) in rows.iter().enumerate() {
        let fv = ((y as f32 + 0.5) * FIX) as u32;
        let dv = y as f32 + 0.5 - cy;
        f.red_n = f.red_n.wrapping_add(r.red_n);
        add(&mut f.red_su, &mut f.red_su_hi, r.red_su);
        add(&mut f.red_sv, &mut f.red_sv_hi, r.red_n.wrapping_mul(fv));
        f.blue_n = f.blue_n.wrapping_add(r.blue_n);
        add(&mut f.blue_su, &mut f.blue_su_hi, r.blue_su);
        add(&mut f.blue_sv, &mut f.blue_sv_hi, r.blue_n.wrapping_mul(fv));
        if r.blue_n > 0 {
            let rmin = ((r.blue_du2 + dv * dv).sqrt() * FIX) as u32;
            f.blue_rmin = f.blue_rmin.min(rmin);
        }
    }
    f
}

/// The moments the GPU pass computes for a frame it rendered as `img`, with
/// the renderer's uniforms `params` (principal point, colour rules).
pub fn frame_moments(img: &RgbImage, params: &Params) -> BlobMoments {
    let w = img.width() as usize * 3;
    let rows: Vec<RowSums> =
        img.as_raw().chunks_exact(w).map(|row| row_sums(row, params.cx, params.red_rule, params.blue_rule)).collect();
    reduce(&rows, params.cy).moments()
}
