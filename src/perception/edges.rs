//! Outline refinement: which pixels along a kept blob's outline belong to it.
//!
//! A colour rule decides each pixel on its own, so an anti-aliased outline
//! pixel, a blend of the blob's colour and the background's, counts only
//! when the blend clears the rule's thresholds. Where that happens depends
//! on the shading and on what lies behind: a lit red ball on green carpet
//! counts from about 53 % coverage, its shaded side only from about 76 %,
//! and against the near-black robot body already from about 21 %. The area
//! comes out biased (measured −6 % to −25 % on rendered fixtures) and the
//! centroid leans to the lit side.
//!
//! This pass re-decides every pixel on the blob's outline, inside or just
//! outside it, by unmixing its colour `c` between the blob's own colour `F`
//! and the background's `B`, both taken from pixels within 2 px that are
//! certainly one or the other: the blend fraction
//! `α = (c − B)·(F − B) / |F − B|²`, averaged over every such (F, B) pair
//! weighted by how well the pair explains `c`, and the pixel belongs to the
//! blob when `α > ½`, i.e. when the blob covers more than half of it (exact
//! halves, common under 2 × 2 supersampling, count on alternate pixels). Over an outline
//! that is straight at the pixel scale this is the pixel centre's side of
//! the outline, so the refined blob approximates the mask of pixel centres
//! inside the object's image (what `labels::ball_mask` computes) whatever
//! the shading and the background.
//!
//! The work is confined to a window around the blob's bounding box and to
//! its outline pixels; it reuses its buffers across frames.

use super::ImageView;

/// A pixel's place relative to the unrefined blob.
const FAR: u8 = 0; // outside, no member among its 8 neighbours: background
const NEAR: u8 = 1; // outside, touching the blob: a candidate to join
const RIM: u8 = 2; // member with a non-member neighbour: a candidate to leave
const CORE: u8 = 3; // member whose in-image neighbours are all members: blob colour

/// Margin (px) of the window around the blob's bounding box: a candidate
/// lies up to 1 px outside the box and looks 2 px further.
const MARGIN: u32 = 3;
/// Half-size (px) of the square about a candidate where `F` and `B` are taken.
const REACH: i64 = 2;
/// Smallest `|F − B|` (8-bit levels) for which the unmixing is trusted; below
/// it the colour rule's decision stands.
const MIN_CONTRAST: f32 = 12.0;

/// Half-width of the band of blend fractions about ½ that count as a tie:
/// two 8-bit levels of a 200-level contrast.
const TIE: f32 = 0.01;

/// Scale (8-bit levels) of the misfit that weighs each (core, background)
/// pair: about 1.5 σ of the noisiest sensor the fixtures use (σ = 10).
const RESIDUAL_SCALE: f32 = 15.0;

/// Largest misfit (8-bit levels, Euclidean over the three channels) of the
/// best (blob, background) blend for a pixel to count as that blend: a true
/// blend under σ = 10 sensor noise misses by about 17 levels; a pixel that
/// no blend explains (a third surface within reach, such as a sliver of
/// grey wall between the goal's shaded blue and the black mirror holder)
/// keeps the colour rule's verdict instead of being unmixed.
const MAX_MISFIT: f32 = 4.0 * RESIDUAL_SCALE;

/// A pixel rectangle `[x0, x1) × [y0, y1)` of the image (px).
#[derive(Debug, Clone, Copy)]
pub(super) struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    /// The bounding box `[u_min, u_max] × [v_min, v_max]` (inclusive) grown
    /// by [`MARGIN`] and clipped to a `width × height` image.
    pub fn around(u_min: u32, v_min: u32, u_max: u32, v_max: u32, width: u32, height: u32) -> Self {
        Self {
            x0: u_min.saturating_sub(MARGIN),
            y0: v_min.saturating_sub(MARGIN),
            x1: (u_max + 1 + MARGIN).min(width),
            y1: (v_max + 1 + MARGIN).min(height),
        }
    }

    fn width(&self) -> usize {
        (self.x1 - self.x0) as usize
    }

    fn height(&self) -> usize {
        (self.y1 - self.y0) as usize
    }
}

/// Scratch buffers of the refinement, reused across frames.
#[derive(Debug, Clone, Default)]
pub(super) struct EdgeRefiner {
    /// Membership of the unrefined blob over the window padded by 1 px.
    member: Vec<u8>,
    /// [`FAR`], [`NEAR`], [`RIM`] or [`CORE`], per window pixel.
    classes: Vec<u8>,
    /// Refined membership per window pixel.
    keep: Vec<bool>,
}

impl EdgeRefiner {
    /// Refines the blob made of `runs` (`(y, x0, x1)`: columns `[x0, x1)` of
    /// image row `y`, all inside `win`) and calls `emit(y, x0, x1)` for each
    /// run of the refined blob, row by row. Pixels for which
    /// `excluded(x, y, colour)` is true (the other colour's) never join. Returns `None`, without
    /// emitting anything, when there is no background pixel to unmix against
    /// (the blob fills its window): the caller keeps the blob as it was.
    /// Otherwise returns the blob's sub-pixel area (px): the sum over the
    /// window of each pixel's blob share, 1 inside, `α` (clamped to 0–1)
    /// along the outline.
    pub fn refine(
        &mut self,
        img: &ImageView<'_>,
        win: Window,
        runs: impl Iterator<Item = (u32, u32, u32)>,
        excluded: impl Fn(u32, u32, [u8; 3]) -> bool,
        mut emit: impl FnMut(u32, u32, u32),
    ) -> Option<f64> {
        let Self { member, classes, keep } = self;
        let (w, h) = (win.width(), win.height());
        // Membership padded by one pixel all round: 1 member, 0 not (in the
        // image but outside the blob or the window), UNKNOWN outside the
        // image, which is not background: a blob cut by the frame has no
        // outline along the cut.
        const UNKNOWN: u8 = 2;
        let pw = w + 2;
        member.clear();
        member.resize(pw * (h + 2), 0);
        let (left, top) = (win.x0 == 0, win.y0 == 0);
        let (right, bottom) = (win.x1 == img.width, win.y1 == img.height);
        for py in 0..h + 2 {
            if (py == 0 && top) || (py == h + 1 && bottom) {
                member[py * pw..(py + 1) * pw].fill(UNKNOWN);
            }
            if left {
                member[py * pw] = UNKNOWN;
            }
            if right {
                member[py * pw + w + 1] = UNKNOWN;
            }
        }
        for (y, x0, x1) in runs {
            let row = ((y - win.y0) as usize + 1) * pw + 1;
            member[row + (x0 - win.x0) as usize..row + (x1 - win.x0) as usize].fill(1);
        }

        // Classify.
        let mut far_n = 0u32;
        classes.clear();
        classes.resize(w * h, FAR);
        for y in 0..h {
            let (up, mid, down) = (&member[y * pw..], &member[(y + 1) * pw..], &member[(y + 2) * pw..]);
            for x in 0..w {
                let n = [up[x], up[x + 1], up[x + 2], mid[x], mid[x + 2], down[x], down[x + 1], down[x + 2]];
                let all = n.iter().all(|&m| m != 0);
                let any = n.contains(&1);
                let class = match (mid[x + 1] == 1, all, any) {
                    (true, true, _) => CORE,
                    (true, false, _) => RIM,
                    (false, _, true) => NEAR,
                    (false, _, false) => FAR,
                };
                classes[y * w + x] = class;
                far_n += u32::from(class == FAR);
            }
        }
        if far_n == 0 {
            return None;
        }
        // Fallbacks where a pixel has no core or background pixel within
        // reach: the means over the window, computed on first need. A blob
        // too thin to have a core pixel stands for itself.
        let mut means: Option<([f32; 3], [f32; 3])> = None;
        let mut window_means = || {
            *means.get_or_insert_with(|| {
                let core = if classes.contains(&CORE) { CORE } else { RIM };
                let mean_of = |class: u8| {
                    let (mut sum, mut n) = ([0.0f32; 3], 0u32);
                    for (k, _) in classes.iter().enumerate().filter(|(_, c)| **c == class) {
                        add(&mut sum, colour(img, win.x0 + (k % w) as u32, win.y0 + (k / w) as u32));
                        n += 1;
                    }
                    scale(sum, 1.0 / n as f32)
                };
                (mean_of(core), mean_of(FAR))
            })
        };

        keep.clear();
        keep.resize(w * h, false);
        let mut coverage = 0.0f64;
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                let class = classes[k];
                // The blob's share of the pixel (0–1).
                let share = match class {
                    CORE => 1.0,
                    FAR => 0.0,
                    _ => {
                        let c = colour(img, win.x0 + x as u32, win.y0 + y as u32);
                        if class == NEAR && excluded(win.x0 + x as u32, win.y0 + y as u32, c.map(|v| v as u8)) {
                            0.0
                        } else {
                            let alpha = unmix(img, classes, win, x, y, c).or_else(|| {
                                let f = local_mean(img, classes, win, x, y, CORE);
                                let b = local_mean(img, classes, win, x, y, FAR);
                                let (f, b) = match (f, b) {
                                    (Some(f), Some(b)) => (f, b),
                                    (f, b) => {
                                        let (cf, cb) = window_means();
                                        (f.unwrap_or(cf), b.unwrap_or(cb))
                                    }
                                };
                                unmix_with(c, f, b)
                            });
                            let alpha = alpha.filter(|(_, res2)| *res2 <= MAX_MISFIT * MAX_MISFIT).map(|(a, _)| a);
                            alpha.map_or(if class == RIM { 1.0 } else { 0.0 }, |a| a.clamp(0.0, 1.0))
                        }
                    }
                };
                // A blend of about half and half is a tie (2×2 supersampling
                // makes many): the pixel's centre is as likely out as in, so
                // alternate pixels (a checkerboard) count and ties add no bias.
                keep[k] =
                    share > 0.5 + TIE || (share >= 0.5 - TIE && (win.x0 as usize + x + win.y0 as usize + y) % 2 == 0);
                coverage += f64::from(share);
            }
        }
        for y in 0..h {
            let row = &keep[y * w..(y + 1) * w];
            let mut x = 0;
            while x < w {
                if !row[x] {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < w && row[x] {
                    x += 1;
                }
                emit(win.y0 + y as u32, win.x0 + x0 as u32, win.x0 + x as u32);
            }
        }
        Some(coverage)
    }
}

fn colour(img: &ImageView<'_>, x: u32, y: u32) -> [f32; 3] {
    let i = (y as usize * img.width as usize + x as usize) * img.channels;
    [f32::from(img.data[i]), f32::from(img.data[i + 1]), f32::from(img.data[i + 2])]
}

/// Blend fraction of `c` between background `b` and blob colour `f`, and the
/// distance (8-bit levels) of `c` from the blend at that fraction (clamped to
/// 0–1); `None` when `f` and `b` are too alike to tell apart.
fn unmix_with(c: [f32; 3], f: [f32; 3], b: [f32; 3]) -> Option<(f32, f32)> {
    let d = sub(f, b);
    let dd = dot(d, d);
    if dd < MIN_CONTRAST * MIN_CONTRAST {
        return None;
    }
    let alpha = dot(sub(c, b), d) / dd;
    let a = alpha.clamp(0.0, 1.0);
    let e = sub(c, [b[0] + a * d[0], b[1] + a * d[1], b[2] + a * d[2]]);
    Some((alpha, dot(e, e)))
}

/// Blend fraction of `c` (the pixel at window `(x, y)`) between the blob and
/// its background, from every pair of a core pixel and a background pixel
/// within [`REACH`], each pair weighted by how well it explains `c` as a
/// blend of the two. So where two backgrounds meet (carpet and a white
/// line) the one actually behind the pixel wins, where the blob's shading
/// changes (lit top, shaded rim) the nearby shade wins, and among alike
/// pairs the sensor noise averages out. With it, the smallest squared misfit
/// of any pair (8-bit levels²). `None` without a usable pair.
fn unmix(img: &ImageView<'_>, classes: &[u8], win: Window, x: usize, y: usize, c: [f32; 3]) -> Option<(f32, f32)> {
    const N: usize = ((2 * REACH + 1) * (2 * REACH + 1)) as usize;
    let (w, h) = (win.width() as i64, win.height() as i64);
    let (x, y) = (x as i64, y as i64);
    let (mut fg, mut nf, mut bg, mut nb) = ([[0.0f32; 3]; N], 0, [[0.0f32; 3]; N], 0);
    for ny in (y - REACH).max(0)..=(y + REACH).min(h - 1) {
        for nx in (x - REACH).max(0)..=(x + REACH).min(w - 1) {
            let class = classes[(ny * w + nx) as usize];
            if class == CORE || class == FAR {
                let p = colour(img, win.x0 + nx as u32, win.y0 + ny as u32);
                if class == CORE {
                    fg[nf] = p;
                    nf += 1;
                } else {
                    bg[nb] = p;
                    nb += 1;
                }
            }
        }
    }
    let (mut sum, mut weight, mut best) = (0.0f32, 0.0f32, f32::INFINITY);
    for f in &fg[..nf] {
        for b in &bg[..nb] {
            if let Some((alpha, res2)) = unmix_with(c, *f, *b) {
                let wt = weight_of(res2);
                sum += wt * alpha;
                weight += wt;
                best = best.min(res2);
            }
        }
    }
    (weight > 0.0).then(|| (sum / weight, best))
}

/// Mean colour of the window pixels of `class` within [`REACH`] of `(x, y)`.
fn local_mean(img: &ImageView<'_>, classes: &[u8], win: Window, x: usize, y: usize, class: u8) -> Option<[f32; 3]> {
    let (w, h) = (win.width() as i64, win.height() as i64);
    let (x, y) = (x as i64, y as i64);
    let (mut sum, mut n) = ([0.0f32; 3], 0u32);
    for ny in (y - REACH).max(0)..=(y + REACH).min(h - 1) {
        for nx in (x - REACH).max(0)..=(x + REACH).min(w - 1) {
            if classes[(ny * w + nx) as usize] == class {
                add(&mut sum, colour(img, win.x0 + nx as u32, win.y0 + ny as u32));
                n += 1;
            }
        }
    }
    (n > 0).then(|| scale(sum, 1.0 / n as f32))
}

fn add(acc: &mut [f32; 3], c: [f32; 3]) {
    acc.iter_mut().zip(c).for_each(|(a, c)| *a += c);
}

fn scale(c: [f32; 3], s: f32) -> [f32; 3] {
    c.map(|v| v * s)
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Weight of a pair whose blend misses `c` by `res2` (squared 8-bit levels):
/// `(1 + q/4)^−4` with `q = res2 / 2s²`, a cheap stand-in for `exp(−q)` with
/// the same start and a heavier tail, so that some pair always counts.
fn weight_of(res2: f32) -> f32 {
    let t = 1.0 + res2 * (1.0 / (8.0 * RESIDUAL_SCALE * RESIDUAL_SCALE));
    let t2 = t * t;
    1.0 / (t2 * t2)
}
