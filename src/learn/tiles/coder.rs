//! Tile coding (Sutton & Barto, *Reinforcement Learning*, 2nd ed., §9.5.4):
//! each group of inputs is covered by several offset grids (tilings); an
//! input vector activates exactly one tile per group and tiling, and a
//! value is the sum of the active tiles' weights. Nearby inputs share most
//! tiles, so what is learned at one point generalises to its neighbours, and
//! the offsets give a resolution finer than one grid's cells.
//!
//! Layout: group `g`, tiling `t` owns a block of `cells(g) + 1` tiles; the
//! last is the *missing* tile, active when one of the group's inputs is
//! absent (ball or goal not seen, no rate yet). A periodic input (an angle)
//! wraps: its `n` intervals cover (−π, π] and the grid has `n` cells along
//! it; a bounded input has `n` intervals over `[lo, hi]`, values outside
//! clamped, and `n + 1` cells so every offset grid covers the range.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::learn::tiles::TileError;
use crate::learn::tiles::cues::{INPUT_NAMES, Inputs, N_INPUTS};

/// The range of one input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    /// Lower end (the input's unit); ignored for a periodic input.
    pub lo: f64,
    /// Upper end; ignored for a periodic input.
    pub hi: f64,
    /// An angle in rad, wrapping at ±π.
    pub periodic: bool,
}

/// One group: which inputs, with how many intervals each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Group {
    /// Input indices ([`crate::learn::tiles::cues`] constants).
    pub inputs: Vec<usize>,
    /// Intervals per input, same order.
    pub intervals: Vec<u32>,
}

/// Most tiles one input vector may activate (groups × tilings).
pub const MAX_ACTIVE: usize = 64;

/// A tile coder over [`N_INPUTS`] inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct TileCoder {
    ranges: [Range; N_INPUTS],
    groups: Vec<Group>,
    tilings: u32,
    /// First tile of each group's block of tilings.
    base: Vec<u32>,
    /// Cells of one tiling of each group (without its missing tile).
    cells: Vec<u32>,
    total: u32,
}

impl TileCoder {
    /// Checks the groups against the ranges; `tilings` grids per group.
    pub fn new(ranges: [Range; N_INPUTS], groups: &[Group], tilings: u32) -> Result<Self, TileError> {
        let bad = |m: String| Err(TileError::Config(m));
        if tilings == 0 || groups.is_empty() || groups.len() * tilings as usize > MAX_ACTIVE {
            return bad(format!(
                "{} groups × {tilings} tilings: need at least one of each and at most {MAX_ACTIVE} in all",
                groups.len()
            ));
        }
        for (k, r) in ranges.iter().enumerate() {
            let bounded = r.lo.is_finite() && r.hi.is_finite() && r.lo < r.hi;
            if !r.periodic && !bounded {
                return bad(format!("input {} range [{}, {}] must be finite with lo < hi", INPUT_NAMES[k], r.lo, r.hi));
            }
        }
        let (mut base, mut cells, mut total) = (Vec::new(), Vec::new(), 0u64);
        for (g, grp) in groups.iter().enumerate() {
            if grp.inputs.is_empty() || grp.inputs.len() != grp.intervals.len() {
                return bad(format!("group {g}: {} inputs, {} interval counts", grp.inputs.len(), grp.intervals.len()));
            }
            let mut n = 1u64;
            for (&i, &m) in grp.inputs.iter().zip(&grp.intervals) {
                if i >= N_INPUTS || m == 0 || grp.inputs.iter().filter(|&&j| j == i).count() > 1 {
                    return bad(format!("group {g}: input {i} with {m} intervals (inputs 0..{N_INPUTS}, once each)"));
                }
                n *= if ranges[i].periodic { m as u64 } else { m as u64 + 1 };
            }
            base.push(total as u32);
            cells.push(n as u32);
            total += (n + 1) * tilings as u64;
            if total > u32::MAX as u64 / 16 {
                return bad(format!("group {g}: {total} tiles is too many"));
            }
        }
        Ok(Self { ranges, groups: groups.to_vec(), tilings, base, cells, total: total as u32 })
    }

    /// Number of tiles (weights per action).
    pub fn tiles(&self) -> usize {
        self.total as usize
    }

    /// Tiles active for one input vector: groups × tilings of them.
    pub fn active_count(&self) -> usize {
        self.groups.len() * self.tilings as usize
    }

    /// Writes the active tiles of `x` into `out` (cleared first), group by
    /// group, tiling by tiling: the same position always belongs to the same
    /// group and tiling.
    pub fn active(&self, x: &Inputs, out: &mut Vec<u32>) {
        out.clear();
        let t_n = self.tilings as f64;
        for (g, grp) in self.groups.iter().enumerate() {
            let block = self.cells[g] + 1;
            let missing = grp.inputs.iter().any(|&i| x[i].is_none());
            for t in 0..self.tilings {
                let start = self.base[g] + t * block;
                if missing {
                    out.push(start + self.cells[g]);
                    continue;
                }
                let mut idx = 0u64;
                for (d, (&i, &m)) in grp.inputs.iter().zip(&grp.intervals).enumerate() {
                    let r = &self.ranges[i];
                    let v = x[i].expect("checked above");
                    // Asymmetric offsets (1, 3, 5, … times 1/T of a cell per
                    // input) keep the tilings from lining up along diagonals.
                    let off = ((2 * d + 1) as f64 * t as f64 / t_n).fract();
                    let (cell, n) = if r.periodic {
                        let u = (v + PI).rem_euclid(2.0 * PI) / (2.0 * PI) * m as f64 + off;
                        ((u.floor() as u64) % m as u64, m as u64)
                    } else {
                        let u = ((v - r.lo) / (r.hi - r.lo)).clamp(0.0, 1.0) * m as f64 + off;
                        ((u.floor() as u64).min(m as u64), m as u64 + 1)
                    };
                    idx = idx * n + cell;
                }
                out.push(start + idx as u32);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coder() -> TileCoder {
        let angle = Range { lo: 0.0, hi: 0.0, periodic: true };
        let lin = Range { lo: 0.0, hi: 10.0, periodic: false };
        let ranges = [angle, angle, lin, lin, lin, lin];
        let groups =
            [Group { inputs: vec![0, 2], intervals: vec![4, 5] }, Group { inputs: vec![3], intervals: vec![2] }];
        TileCoder::new(ranges, &groups, 4).unwrap()
    }

    #[test]
    fn one_tile_per_group_and_tiling_inside_its_block() {
        let c = coder();
        // Group 0: 4 · 6 cells + 1 missing = 25 per tiling; group 1: 3 + 1.
        assert_eq!(c.tiles(), 25 * 4 + 4 * 4);
        let mut out = Vec::new();
        for v in [-3.0, 0.0, 1.0, 3.1, 9.99] {
            let x = [Some(v), None, Some(v * 3.0), Some(v + 2.0), None, None];
            c.active(&x, &mut out);
            assert_eq!(out.len(), 8);
            for (k, &i) in out.iter().enumerate() {
                let (g, t) = (k / 4, k as u32 % 4);
                let (lo, n) = if g == 0 { (t * 25, 24) } else { (100 + t * 4, 3) };
                assert!(i >= lo && i < lo + n, "tile {i} of group {g} tiling {t} outside [{lo}, {})", lo + n);
            }
        }
    }

    #[test]
    fn missing_input_activates_the_missing_tile() {
        let c = coder();
        let mut out = Vec::new();
        c.active(&[None, None, Some(1.0), Some(1.0), None, None], &mut out);
        assert_eq!(&out[..4], &[24, 49, 74, 99]);
        assert!(out[4..].iter().all(|&i| (i - 100) % 4 != 3));
    }

    #[test]
    fn angles_wrap_and_near_inputs_share_tiles() {
        let c = coder();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        // Just either side of ±π: the same tiles (the seam is no boundary).
        c.active(&[Some(PI - 1e-9), None, Some(5.0), Some(5.0), None, None], &mut a);
        c.active(&[Some(-PI + 1e-9), None, Some(5.0), Some(5.0), None, None], &mut b);
        let shared = a.iter().zip(&b).filter(|(x, y)| x == y).count();
        assert!(shared >= 7, "{a:?} {b:?}");
        // Far apart: no tile of group 0 shared.
        c.active(&[Some(0.0), None, Some(1.0), Some(5.0), None, None], &mut a);
        c.active(&[Some(PI / 2.0 + 0.2), None, Some(8.0), Some(5.0), None, None], &mut b);
        assert!(a[..4].iter().zip(&b[..4]).all(|(x, y)| x != y));
        // A small step moves only some tilings' tiles.
        c.active(&[Some(0.1), None, Some(5.0), Some(5.0), None, None], &mut a);
        c.active(&[Some(0.1), None, Some(5.6), Some(5.0), None, None], &mut b);
        let moved = a[..4].iter().zip(&b[..4]).filter(|(x, y)| x != y).count();
        assert!((1..4).contains(&moved), "{moved} of 4 tilings moved");
    }

    #[test]
    fn bad_groups_are_named() {
        let r = Range { lo: 0.0, hi: 1.0, periodic: false };
        let e = TileCoder::new([r; 6], &[Group { inputs: vec![7], intervals: vec![2] }], 4).unwrap_err();
        assert!(e.to_string().contains("input 7"), "{e}");
        let e = TileCoder::new([r; 6], &[Group { inputs: vec![1, 1], intervals: vec![2, 2] }], 4).unwrap_err();
        assert!(e.to_string().contains("once each"), "{e}");
    }
}
