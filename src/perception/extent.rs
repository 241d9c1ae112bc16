//! The goal's extent: its nearest radius and angular width about the image centre.

use std::f64::consts::{PI, TAU};

use super::runs::Run;
use crate::geometry::{image_polar, wrap_pi};

/// Pass 2, over the runs of the kept goal component only: the smallest
/// radius of a pixel centre (px) and the angular width (rad) about the
/// image centre `(cx, cy)` (px). `arcs` is reused scratch.
pub(super) fn goal_extent<'a>(
    goal_runs: impl Iterator<Item = &'a Run>,
    (cx, cy): (f64, f64),
    arcs: &mut Vec<(f64, f64)>,
) -> (f64, f64) {
    let mut min_r2 = f64::INFINITY;
    arcs.clear();
    // The pixel centre column nearest cx is floor(cx).
    let near = cx.floor();
    for run in goal_runs {
        let dy = f64::from(run.y) + 0.5 - cy;
        let (a, b) = (f64::from(run.x0), f64::from(run.x1 - 1));
        let ux = near.clamp(a, b) + 0.5 - cx;
        min_r2 = min_r2.min(ux * ux + dy * dy);

        let (dxa, dxb) = (a + 0.5 - cx, b + 0.5 - cx);
        if dy == 0.0 {
            // The run lies on the horizontal line through the centre:
            // its pixels look straight left (+π/2) or right (−π/2).
            if dxa < 0.0 {
                arcs.push((PI / 2.0, PI / 2.0));
            }
            if dxb > 0.0 {
                arcs.push((-PI / 2.0, -PI / 2.0));
            }
            continue;
        }
        // Off that line the direction turns monotonically along the run
        // through less than π, so the run covers the shorter arc between
        // its end pixels.
        let (ta, tb) = (image_polar(dxa, dy).1, image_polar(dxb, dy).1);
        let d = wrap_pi(tb - ta);
        let (start, len) = if d >= 0.0 { (ta, d) } else { (tb, -d) };
        let end = start + len;
        if end > PI {
            arcs.push((start, PI));
            arcs.push((-PI, end - TAU));
        } else {
            arcs.push((start, end));
        }
    }
    (min_r2.sqrt(), TAU - max_gap(arcs))
}

/// Largest gap (rad) on the circle left uncovered by `arcs`, each
/// `[start, end]` with `−π ≤ start ≤ end ≤ π`. 2π when there are none.
fn max_gap(arcs: &mut [(f64, f64)]) -> f64 {
    if arcs.is_empty() {
        return TAU;
    }
    arcs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut gap: f64 = 0.0;
    let mut reach = arcs[0].1;
    for &(s, e) in &arcs[1..] {
        if s > reach {
            gap = gap.max(s - reach);
        }
        reach = reach.max(e);
    }
    // The gap across the ±π seam, from the furthest end round to the first start.
    gap.max(arcs[0].0 + TAU - reach)
}
