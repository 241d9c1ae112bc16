//! The per-pixel colour rule: which pixels are ball red or goal blue.

use crate::scene::{Channel, ColourRule};

impl Channel {
    /// Byte index of the channel in a pixel.
    pub(crate) fn index(self) -> usize {
        match self {
            Channel::Red => 0,
            Channel::Green => 1,
            Channel::Blue => 2,
        }
    }
}

impl ColourRule {
    /// The rule as the renderer's batched GPU perception takes it:
    /// `[channel index, min_level, min_margin, round(min_ratio·256)]`, the
    /// same quantisation as the CPU segmenter's, so both classify alike.
    pub fn gpu_words(&self) -> [u32; 4] {
        let r = Rule::new(self);
        [self.channel.index() as u32, r.level as u32, r.margin as u32, r.ratio_q8 as u32]
    }
}

/// A [`ColourRule`] in the integer form of the per-pixel test.
///
/// The dominant channel is picked with a byte mask rather than an index so
/// that the row loop has no data-dependent indexing and vectorises, which
/// indexing by channel does not.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rule {
    /// 0xFF for the dominant channel, 0 for the others.
    mask: [u8; 3],
    level: u8,
    margin: u8,
    /// `min_ratio · 256`, rounded (0–256).
    ratio_q8: u16,
}

impl Rule {
    pub(super) fn new(r: &ColourRule) -> Self {
        let k = r.channel.index();
        Self {
            mask: std::array::from_fn(|i| if i == k { 0xFF } else { 0 }),
            level: r.min_level,
            margin: r.min_margin,
            ratio_q8: (r.min_ratio * 256.0).round() as u16,
        }
    }

    /// Class test of one pixel (outside the vectorised row loop).
    pub(super) fn hit_rgb(&self, [r, g, b]: [u8; 3]) -> bool {
        self.hit([r, g, b], [r.saturating_sub(g.max(b)), g.saturating_sub(r.max(b)), b.saturating_sub(r.max(g))])
    }

    /// Branch-free class test of pixel `px`, given `lead[k]`, the margin
    /// (saturating at 0) of channel `k` over the larger other channel.
    #[inline(always)]
    pub(super) fn hit(&self, px: [u8; 3], lead: [u8; 3]) -> bool {
        let m = self.mask;
        let d = (px[0] & m[0]) | (px[1] & m[1]) | (px[2] & m[2]);
        let diff = (lead[0] & m[0]) | (lead[1] & m[1]) | (lead[2] & m[2]);
        // diff ≥ ratio·d as diff·256 ≥ ratio_q8·d; both sides ≤ 65280, so
        // the wrapping multiply never wraps (it only spares the overflow
        // check of debug builds, which would stop vectorisation).
        (d >= self.level) & (diff >= self.margin) & ((u16::from(diff) << 8) >= self.ratio_q8.wrapping_mul(u16::from(d)))
    }
}

/// Class byte of a pixel.
pub(super) const NONE: u8 = 0;
pub(super) const BALL: u8 = 1;
pub(super) const GOAL: u8 = 2;

/// Classifies one row into `out` (one class byte per pixel) and returns the
/// OR of the classes, so that an all-background row can be skipped.
#[inline(always)]
pub(super) fn classify_row<const C: usize>(row: &[u8], out: &mut [u8], ball: &Rule, goal: &Rule) -> u8 {
    let mut any = NONE;
    let (ball, goal) = (*ball, *goal);
    for (p, o) in row.chunks_exact(C).zip(out.iter_mut()) {
        let (r, g, b) = (p[0], p[1], p[2]);
        let lead = [r.saturating_sub(g.max(b)), g.saturating_sub(r.max(b)), b.saturating_sub(r.max(g))];
        let is_ball = ball.hit([r, g, b], lead);
        let is_goal = goal.hit([r, g, b], lead) & !is_ball;
        let c = (u8::from(is_ball) * BALL) | (u8::from(is_goal) * GOAL);
        *o = c;
        any |= c;
    }
    any
}
