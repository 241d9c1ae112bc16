//! Perception: the colour-blob segmenter of SPEC §5 (red ball, blue goal).
//!
//! It works on any 8-bit RGB(A) image (a rendered frame or a photograph), not
//! on renderer internals. One pass over the image classifies every pixel as
//! ball, goal or neither with a brightness-robust [`ColourRule`], cuts each
//! row into runs of equal class, and joins runs of the same class that touch
//! (8-connectivity: diagonal neighbours join) with a union-find over a reused
//! `Vec<u32>` of run labels. The largest component of each colour with at
//! least [`PerceptionConfig::min_area_px`] pixels is kept. Its outline is
//! then re-decided pixel by pixel ([`PerceptionConfig::refine_edges`],
//! `perception/edges.rs`): an outline pixel belongs to the blob when its
//! colour, unmixed between the blob's and the background's next to it, is
//! more than half the blob's (exact halves count on alternate pixels), which
//! takes the anti-aliasing and shading bias out of the area and the centroid. The result is reported as a [`Blob`]; the
//! goal's kept runs also give its nearest radius and angular width
//! ([`GoalBlob`]).
//!
//! # Conventions (SPEC §3)
//!
//! - Pixel column `i`, row `j` covers `[i, i+1) × [j, j+1)`; its centre is
//!   `(i + 0.5, j + 0.5)`. `u` grows to the right, `v` downwards, origin at the
//!   top-left corner. Every position here is in these pixel coordinates.
//! - Polar coordinates are taken about an image centre `(cx, cy)` (px),
//!   `(W/2, H/2)` unless the caller passes another one. With
//!   `dx = u − cx`, `dy = v − cy`: `r = hypot(dx, dy)` (px) and
//!   `θ = atan2(−dx, −dy)`, counter-clockwise from image-up, in `(−π, π]`:
//!   image-up is 0, image-left +90°, image-right −90°, image-down +180°.
//!   Angles are stored in radians (`*_rad`) and degrees (`*_deg`).
//!
//! The [`Segmenter`] owns all scratch buffers; keep one and reuse it across
//! frames so that steady-state segmentation allocates nothing.

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageEncoder, RgbImage, RgbaImage};
use serde::{Deserialize, Serialize};

mod edges;

use edges::{EdgeRefiner, Window};

/// What can go wrong in perception.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PerceptionError {
    /// The channel count is neither 3 (RGB) nor 4 (RGBA).
    #[error("image has {channels} channels per pixel; need 3 (RGB) or 4 (RGBA)")]
    Channels {
        /// The channel count given.
        channels: usize,
    },
    /// Width or height is zero.
    #[error("image is {width}×{height} px; width and height must be at least 1")]
    EmptyImage {
        /// Width given (px).
        width: u32,
        /// Height given (px).
        height: u32,
    },
    /// The image has more pixels than the segmenter can label (2³² − 1).
    #[error("image is {width}×{height} px; at most 4294967295 pixels are supported")]
    TooLarge {
        /// Width given (px).
        width: u32,
        /// Height given (px).
        height: u32,
    },
    /// The byte buffer does not hold exactly `width × height × channels` bytes.
    #[error("image buffer holds {actual} bytes, but {width}×{height} px × {channels} channels needs {expected}")]
    BufferSize {
        /// Width given (px).
        width: u32,
        /// Height given (px).
        height: u32,
        /// Channels per pixel given.
        channels: usize,
        /// Bytes needed.
        expected: u64,
        /// Bytes in the buffer.
        actual: usize,
    },
    /// The image centre for polar coordinates is not a finite point.
    #[error("image centre ({cx}, {cy}) px is not finite")]
    Centre {
        /// Centre column given (px).
        cx: f64,
        /// Centre row given (px).
        cy: f64,
    },
    /// A perception setting is out of its allowed range.
    #[error("perception key `{key}` = {value}: {reason}")]
    Config {
        /// The key, as written in the `[perception]` table.
        key: &'static str,
        /// The offending value.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The image file could not be opened or read.
    #[error("cannot read image file {}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not an image in a supported format, or it is truncated or corrupt.
    #[error("cannot decode image file {}: {source}", .path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// A mask was asked for before any frame was segmented.
    #[error("no frame has been segmented yet, so there is no mask to write")]
    NoFrame,
    /// The mask PNG could not be written.
    #[error("cannot write mask {}: {source}", .path.display())]
    Write {
        /// The file asked for.
        path: PathBuf,
        /// The I/O (or encoder) error.
        source: std::io::Error,
    },
}

// ---------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------

/// An RGB channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    /// Red, byte 0 of a pixel.
    Red,
    /// Green, byte 1 of a pixel.
    Green,
    /// Blue, byte 2 of a pixel.
    Blue,
}

impl Channel {
    fn index(self) -> usize {
        match self {
            Channel::Red => 0,
            Channel::Green => 1,
            Channel::Blue => 2,
        }
    }
}

/// A brightness-robust colour class: one channel dominates the other two.
///
/// With `d` the dominant channel's level and `m` the larger of the other two
/// (8-bit sRGB levels as stored in the image), a pixel belongs to the class
/// when all of
///
/// - `d ≥ min_level` (not too dark: keeps the black mirror holder and noise
///   on it out),
/// - `d − m ≥ min_margin` (an absolute margin, which bounds the false hits
///   of sensor noise on grey),
/// - `d − m ≥ min_ratio · d` (a relative margin, i.e. the HSV saturation
///   measured against the stronger other channel, which is unchanged when
///   the colour is shaded darker or brighter and also bounds the hue).
///
/// `min_ratio` is applied in steps of 1/256.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColourRule {
    /// The channel that must dominate.
    pub channel: Channel,
    /// Smallest level of the dominant channel (8-bit level, 0–255).
    pub min_level: u8,
    /// Smallest margin of the dominant channel over each other one (8-bit
    /// levels, at least 1 so that the dominant channel is strictly largest).
    pub min_margin: u8,
    /// Smallest margin as a fraction of the dominant level (0–1, unitless).
    pub min_ratio: f64,
}

impl ColourRule {
    /// Default ball rule: red. The ball `[210, 30, 25]` has margin 180 and
    /// ratio 0.86 lit; shaded to 35 % (`[74, 11, 9]`) it keeps margin 63 and
    /// ratio 0.85, so `min_level` 45 / `min_margin` 35 / `min_ratio` 0.40 hold
    /// it with over 2 σ to spare under σ = 10 noise (measured: ≥ 96 % of
    /// noisy 35 %-shade pixels, ≥ 99.9 % at 45 %). Grey, sky, lines and robot
    /// have margin ≈ 0 and carpet is green-dominant; under σ = 10 noise the
    /// worst of them (dark grey) passes about 1 pixel in 1000, isolated.
    pub fn ball_red() -> Self {
        Self { channel: Channel::Red, min_level: 45, min_margin: 35, min_ratio: 0.40 }
    }

    /// Default goal rule: blue. The goal `[30, 60, 200]` has margin 140 and
    /// ratio 0.70; shaded to 45 % (`[14, 27, 90]`) margin 63, at 35 % margin
    /// 49. The absolute margin is lower than the ball's because blue is
    /// darker, and it is bounded below by the robot `[45, 45, 50]`, which is
    /// slightly blue and near-black: `min_margin` 30 keeps its noisy false
    /// hits under 1 % (isolated pixels) while ≥ 98 % of noisy 45 %-shade goal
    /// The rule as the renderer's batched GPU perception takes it:
    /// `[channel index, min_level, min_margin, round(min_ratio·256)]`, the
    /// same quantisation as the CPU segmenter's, so both classify alike.
    pub fn gpu_words(&self) -> [u32; 4] {
        let r = Rule::new(self);
        [self.channel.index() as u32, r.level as u32, r.margin as u32, r.ratio_q8 as u32]
    }

    /// pixels (≥ 90 % at 35 %) still count.
    pub fn goal_blue() -> Self {
        Self { channel: Channel::Blue, min_level: 45, min_margin: 30, min_ratio: 0.40 }
    }

    fn validate(&self, prefix: &'static [&'static str; 2]) -> Result<(), PerceptionError> {
        if self.min_margin == 0 {
            return Err(PerceptionError::Config {
                key: prefix[0],
                value: self.min_margin.to_string(),
                reason: "must be at least 1 so that the dominant channel is strictly largest",
            });
        }
        if !(0.0..=1.0).contains(&self.min_ratio) {
            return Err(PerceptionError::Config {
                key: prefix[1],
                value: self.min_ratio.to_string(),
                reason: "must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// Colour rules and blob limits of the segmenter (the `[perception]` table).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Smallest blob kept (px, default 4: a far ball at f = 10 mm is about
    /// 10 px, while σ = 10 noise makes isolated single false pixels).
    pub min_area_px: u32,
    /// Ball colour, default [`ColourRule::ball_red`].
    pub ball: ColourRule,
    /// Goal colour, default [`ColourRule::goal_blue`].
    pub goal: ColourRule,
    /// Re-decide each kept blob's outline pixels by their blend between the
    /// blob's colour and the local background: a pixel counts when the blob
    /// covers at least half of it (see `perception/edges.rs`). Default on:
    /// it takes the anti-aliasing and shading bias out of the area and the
    /// centroid. Off: the colour rule alone decides, as in the renderer's
    /// batched GPU features.
    pub refine_edges: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self { min_area_px: 4, ball: ColourRule::ball_red(), goal: ColourRule::goal_blue(), refine_edges: true }
    }
}

impl PerceptionConfig {
    /// Rejects settings outside their ranges, naming the key and the value.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        if self.min_area_px == 0 {
            return Err(PerceptionError::Config {
                key: "perception.min_area_px",
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        self.ball.validate(&["perception.ball.min_margin", "perception.ball.min_ratio"])?;
        self.goal.validate(&["perception.goal.min_margin", "perception.goal.min_ratio"])
    }
}

/// A [`ColourRule`] in the integer form of the per-pixel test.
///
/// The dominant channel is picked with a byte mask rather than an index so
/// that the row loop has no data-dependent indexing and vectorises
/// (measured: about 3× faster than indexing by channel).
#[derive(Debug, Clone, Copy)]
struct Rule {
    /// 0xFF for the dominant channel, 0 for the others.
    mask: [u8; 3],
    level: u8,
    margin: u8,
    /// `min_ratio · 256`, rounded (0–256).
    ratio_q8: u16,
}

impl Rule {
    fn new(r: &ColourRule) -> Self {
        let k = r.channel.index();
        Self {
            mask: std::array::from_fn(|i| if i == k { 0xFF } else { 0 }),
            level: r.min_level,
            margin: r.min_margin,
            ratio_q8: (r.min_ratio * 256.0).round() as u16,
        }
    }

    /// Class test of one pixel (outside the vectorised row loop).
    fn hit_rgb(&self, [r, g, b]: [u8; 3]) -> bool {
        self.hit([r, g, b], [r.saturating_sub(g.max(b)), g.saturating_sub(r.max(b)), b.saturating_sub(r.max(g))])
    }

    /// Branch-free class test of pixel `px`, given `lead[k]`, the margin
    /// (saturating at 0) of channel `k` over the larger other channel.
    #[inline(always)]
    fn hit(&self, px: [u8; 3], lead: [u8; 3]) -> bool {
        let m = self.mask;
        let d = (px[0] & m[0]) | (px[1] & m[1]) | (px[2] & m[2]);
        let diff = (lead[0] & m[0]) | (lead[1] & m[1]) | (lead[2] & m[2]);
        // diff ≥ ratio·d as diff·256 ≥ ratio_q8·d; both sides ≤ 65280, so
        // the wrapping multiply never wraps (it only spares the overflow
        // check of debug builds, which would stop vectorisation).
        (d >= self.level) & (diff >= self.margin) & ((u16::from(diff) << 8) >= self.ratio_q8.wrapping_mul(u16::from(d)))
    }
}

// ---------------------------------------------------------------------------
// Input
// ---------------------------------------------------------------------------

/// A borrowed, tightly packed 8-bit RGB or RGBA image (alpha is ignored).
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    data: &'a [u8],
    width: u32,
    height: u32,
    channels: usize,
}

impl<'a> ImageView<'a> {
    /// Wraps `data`, row-major from the top-left pixel, `channels` (3 or 4)
    /// bytes per pixel, no row padding. Checks that `data` holds exactly
    /// `width × height × channels` bytes.
    pub fn new(data: &'a [u8], width: u32, height: u32, channels: usize) -> Result<Self, PerceptionError> {
        if channels != 3 && channels != 4 {
            return Err(PerceptionError::Channels { channels });
        }
        if width == 0 || height == 0 {
            return Err(PerceptionError::EmptyImage { width, height });
        }
        let pixels = u64::from(width) * u64::from(height);
        if pixels > u64::from(u32::MAX) {
            return Err(PerceptionError::TooLarge { width, height });
        }
        let expected = pixels * channels as u64;
        if data.len() as u64 != expected {
            return Err(PerceptionError::BufferSize { width, height, channels, expected, actual: data.len() });
        }
        Ok(Self { data, width, height, channels })
    }

    /// Width (px).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height (px).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Bytes per pixel (3 or 4).
    pub fn channels(&self) -> usize {
        self.channels
    }
}

impl<'a> From<&'a RgbImage> for ImageView<'a> {
    fn from(img: &'a RgbImage) -> Self {
        Self { data: img.as_raw(), width: img.width(), height: img.height(), channels: 3 }
    }
}

impl<'a> From<&'a RgbaImage> for ImageView<'a> {
    fn from(img: &'a RgbaImage) -> Self {
        Self { data: img.as_raw(), width: img.width(), height: img.height(), channels: 4 }
    }
}

/// Loads an image file of any supported format (PNG, JPEG, GIF; detected
/// from the content, not the extension) as 8-bit RGB.
///
/// A missing or unreadable file gives [`PerceptionError::Read`]; a file that
/// is not an image, or is truncated or corrupt, gives
/// [`PerceptionError::Decode`]. It never panics on bad input.
pub fn load_image(path: &Path) -> Result<RgbImage, PerceptionError> {
    let read = |source| PerceptionError::Read { path: path.to_path_buf(), source };
    let reader = image::ImageReader::open(path).map_err(read)?.with_guessed_format().map_err(read)?;
    let img = reader.decode().map_err(|source| PerceptionError::Decode { path: path.to_path_buf(), source })?;
    Ok(img.into_rgb8())
}

// ---------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------

/// The two colour classes of the segmenter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colour {
    /// Ball red ([`PerceptionConfig::ball`]).
    Ball,
    /// Goal blue ([`PerceptionConfig::goal`]).
    Goal,
}

/// Bounding box of a blob: inclusive pixel indices (px).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct BBox {
    /// Leftmost column.
    pub u_min: u32,
    /// Top row.
    pub v_min: u32,
    /// Rightmost column.
    pub u_max: u32,
    /// Bottom row.
    pub v_max: u32,
}

/// One colour's kept component. When `visible` is false every other field
/// is 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Blob {
    /// Whether a component of at least `min_area_px` pixels was found.
    pub visible: bool,
    /// Pixel count (px).
    pub area_px: u32,
    /// Sub-pixel area (px): with [`PerceptionConfig::refine_edges`], each
    /// outline pixel counts by the blob's share of it (its blend fraction),
    /// which follows the object's image area more closely than the count
    /// does on small blobs. `area_px` without refinement, or where the blob
    /// fills its window and no background is left to unmix against.
    pub coverage_px: f64,
    /// Bounding box.
    pub bbox: BBox,
    /// Centroid column: mean of the pixel centres `i + 0.5` (px).
    pub u_px: f64,
    /// Centroid row: mean of the pixel centres `j + 0.5` (px).
    pub v_px: f64,
    /// Distance of the centroid from the image centre (px).
    pub r_px: f64,
    /// Direction of the centroid about the image centre, counter-clockwise
    /// from image-up, in (−π, π] (rad).
    pub theta_rad: f64,
    /// `theta_rad` in degrees, in (−180, 180] (deg).
    pub theta_deg: f64,
}

impl Blob {
    fn from_stats(s: &Stats, centre: (f64, f64), coverage: Option<f64>) -> Self {
        let n = s.area as f64;
        let u = s.sum2u as f64 / (2.0 * n);
        let v = s.sum2v as f64 / (2.0 * n);
        let (dx, dy) = (u - centre.0, v - centre.1);
        let theta = theta_of(dx, dy);
        Self {
            visible: true,
            area_px: s.area as u32,
            coverage_px: coverage.unwrap_or(n),
            bbox: BBox { u_min: s.u_min, v_min: s.v_min, u_max: s.u_max, v_max: s.v_max },
            u_px: u,
            v_px: v,
            r_px: dx.hypot(dy),
            theta_rad: theta,
            theta_deg: theta.to_degrees(),
        }
    }

    /// `(r_px, theta_rad)` of the centroid, or `None` when not visible.
    pub fn polar(&self) -> Option<(f64, f64)> {
        self.visible.then_some((self.r_px, self.theta_rad))
    }
}

/// The goal's kept component plus its distance and width features.
///
/// Its direction is the centroid's `theta` (in [`Blob`]), which is not the
/// direction of the goal-mouth centre: the blob is the inside seen through
/// the mouth, and off the goal's axis its centroid leans towards the farther
/// side wall (on the default field a median 7.4° over the keeper's area,
/// `examples/perception_accuracy.rs`); [`crate::goal_fit`] finds the mouth
/// centre with the camera model. Its distance
/// measure is `min_r_px`: the radius of the goal pixel centre nearest the
/// image centre, i.e. where the goal's blue region starts seen from the
/// robot; in the omni image a nearer goal reaches closer to the centre.
/// Its width is the angle about the image centre that the component's pixel
/// centres cover, measured as 360° minus the largest empty angular gap, so
/// it is right across the ±180° seam and for blobs wider than 180°.
/// All three are 0 when the goal is not visible.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct GoalBlob {
    /// The kept component.
    #[serde(flatten)]
    pub blob: Blob,
    /// Smallest distance of a goal pixel centre from the image centre (px).
    pub min_r_px: f64,
    /// Angular width about the image centre (rad, 0–2π).
    pub width_rad: f64,
    /// `width_rad` in degrees (deg, 0–360).
    pub width_deg: f64,
}

/// Everything perception reports for one frame (serialised for `--json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Features {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Centre used for the polar coordinates, `[cx, cy]` (px).
    pub centre_px: [f64; 2],
    /// The red ball.
    pub ball: Blob,
    /// The blue goal.
    pub goal: GoalBlob,
}

/// `θ = atan2(−dx, −dy)` folded into (−π, π].
fn theta_of(dx: f64, dy: f64) -> f64 {
    let t = (-dx).atan2(-dy) + 0.0; // + 0.0 turns −0 into +0
    if t <= -PI { t + TAU } else { t }
}

// ---------------------------------------------------------------------------
// Segmenter
// ---------------------------------------------------------------------------

/// Class byte of a pixel.
const NONE: u8 = 0;
const BALL: u8 = 1;
const GOAL: u8 = 2;

/// A horizontal run of pixels of one class: columns `[x0, x1)` of row `y`.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
    class: u8,
    /// Union-find root after labelling; [`DROPPED`] once outline refinement
    /// has replaced the run.
    label: u32,
}

/// Label of a run that outline refinement replaced.
const DROPPED: u32 = u32::MAX;

/// Moments of one component.
#[derive(Debug, Clone, Copy)]
struct Stats {
    area: u64,
    /// Σ 2·(i + 0.5) over the pixels, so that it stays an integer.
    sum2u: u64,
    /// Σ 2·(j + 0.5) over the pixels.
    sum2v: u64,
    u_min: u32,
    v_min: u32,
    u_max: u32,
    v_max: u32,
}

impl Stats {
    const EMPTY: Self = Self { area: 0, sum2u: 0, sum2v: 0, u_min: u32::MAX, v_min: u32::MAX, u_max: 0, v_max: 0 };

    fn add(&mut self, r: &Run) {
        let n = u64::from(r.x1 - r.x0);
        self.area += n;
        // Σ_{i=x0}^{x1-1} (2i + 1) = n·(x0 + x1).
        self.sum2u += n * (u64::from(r.x0) + u64::from(r.x1));
        self.sum2v += n * (2 * u64::from(r.y) + 1);
        self.u_min = self.u_min.min(r.x0);
        self.u_max = self.u_max.max(r.x1 - 1);
        self.v_min = self.v_min.min(r.y);
        self.v_max = self.v_max.max(r.y);
    }
}

/// What is kept of the last frame, for the mask.
#[derive(Debug, Clone, Copy)]
struct LastFrame {
    width: u32,
    height: u32,
    /// Root label of the kept ball and goal components.
    kept: [Option<u32>; 2],
}

/// The colour-blob segmenter. Owns its scratch buffers; reuse one across
/// frames (of any size) so that steady-state segmentation allocates nothing.
#[derive(Debug, Clone)]
pub struct Segmenter {
    cfg: PerceptionConfig,
    ball: Rule,
    goal: Rule,
    /// Class of each pixel of the current row.
    row_class: Vec<u8>,
    /// All runs of the frame, in raster order.
    runs: Vec<Run>,
    /// Union-find parent of each run label.
    parent: Vec<u32>,
    /// Moments indexed by root label.
    stats: Vec<Stats>,
    /// Angular intervals `[start, end]` (rad) of the kept goal runs.
    arcs: Vec<(f64, f64)>,
    /// Outline refinement and the runs it emits.
    edges: EdgeRefiner,
    refined: Vec<Run>,
    /// Sub-pixel area of each refined kept component (px).
    coverage: [Option<f64>; 2],
    /// The refined ball's runs (row order), which the goal may not take.
    claimed: Vec<Run>,
    last: Option<LastFrame>,
}

impl Segmenter {
    /// A segmenter for `cfg`, after [`PerceptionConfig::validate`].
    pub fn new(cfg: &PerceptionConfig) -> Result<Self, PerceptionError> {
        cfg.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            ball: Rule::new(&cfg.ball),
            goal: Rule::new(&cfg.goal),
            row_class: Vec::new(),
            runs: Vec::new(),
            parent: Vec::new(),
            stats: Vec::new(),
            arcs: Vec::new(),
            edges: EdgeRefiner::default(),
            refined: Vec::new(),
            coverage: [None; 2],
            claimed: Vec::new(),
            last: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &PerceptionConfig {
        &self.cfg
    }

    /// Segments one frame. `centre` is the image centre for the polar
    /// coordinates (px); `None` means `(W/2, H/2)`.
    ///
    /// ```
    /// use omni_keeper::perception::{ImageView, PerceptionConfig, Segmenter};
    ///
    /// // A 64×48 grey frame with a 4×4 red square whose centre is 10 px
    /// // to the left of the image centre (32, 24).
    /// let (w, h) = (64u32, 48u32);
    /// let mut rgb = vec![120u8; (w * h * 3) as usize];
    /// for v in 22..26 {
    ///     for u in 20..24 {
    ///         let i = ((v * w + u) * 3) as usize;
    ///         rgb[i..i + 3].copy_from_slice(&[210, 30, 25]);
    ///     }
    /// }
    /// let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
    /// let f = seg.segment(ImageView::new(&rgb, w, h, 3).unwrap(), None).unwrap();
    /// assert!(f.ball.visible && !f.goal.blob.visible);
    /// assert_eq!(f.ball.area_px, 16);
    /// assert_eq!((f.ball.u_px, f.ball.v_px), (22.0, 24.0));
    /// assert_eq!((f.ball.r_px, f.ball.theta_deg), (10.0, 90.0)); // image-left is +90°
    /// ```
    pub fn segment(&mut self, img: ImageView<'_>, centre: Option<(f64, f64)>) -> Result<Features, PerceptionError> {
        let centre = centre.unwrap_or((f64::from(img.width) / 2.0, f64::from(img.height) / 2.0));
        if !(centre.0.is_finite() && centre.1.is_finite()) {
            return Err(PerceptionError::Centre { cx: centre.0, cy: centre.1 });
        }
        self.last = None;
        self.label(&img);
        self.coverage = [None; 2];
        self.claimed.clear();
        let mut kept = self.measure();
        if self.cfg.refine_edges {
            kept = self.refine(&img, kept);
        }

        let cov = self.coverage;
        let ball = kept[0].map_or(Blob::default(), |root| Blob::from_stats(&self.stats[root as usize], centre, cov[0]));
        let goal = kept[1].map_or(GoalBlob::default(), |root| {
            let blob = Blob::from_stats(&self.stats[root as usize], centre, cov[1]);
            let (min_r, width) = self.goal_extent(root, centre);
            GoalBlob { blob, min_r_px: min_r, width_rad: width, width_deg: width.to_degrees() }
        });
        self.last = Some(LastFrame { width: img.width, height: img.height, kept });
        Ok(Features { width_px: img.width, height_px: img.height, centre_px: [centre.0, centre.1], ball, goal })
    }

    /// Loads `path` ([`load_image`]), segments it about `centre` (px; `None`
    /// means `(W/2, H/2)`), and, if `mask_out` is given, writes the mask PNG
    /// there. This is what `omnikeeper perceive` runs; the segmenter keeps
    /// the frame for [`Segmenter::colour_mask`] and the like.
    pub fn segment_file(
        &mut self,
        path: &Path,
        centre: Option<(f64, f64)>,
        mask_out: Option<&Path>,
    ) -> Result<Features, PerceptionError> {
        let img = load_image(path)?;
        let features = self.segment((&img).into(), centre)?;
        if let Some(mask) = mask_out {
            self.write_mask(mask)?;
        }
        Ok(features)
    }

    /// [`Segmenter::segment`] on any decoded image; 8-bit RGB and RGBA are
    /// read in place, other pixel formats are converted to 8-bit RGB first.
    pub fn segment_image(
        &mut self,
        img: &DynamicImage,
        centre: Option<(f64, f64)>,
    ) -> Result<Features, PerceptionError> {
        match img {
            DynamicImage::ImageRgb8(i) => self.segment(i.into(), centre),
            DynamicImage::ImageRgba8(i) => self.segment(i.into(), centre),
            other => self.segment((&other.to_rgb8()).into(), centre),
        }
    }

    /// Pass 1: classify, cut rows into runs, join touching runs.
    fn label(&mut self, img: &ImageView<'_>) {
        let Self { ball, goal, row_class, runs, parent, .. } = self;
        let w = img.width as usize;
        let stride = w * img.channels;
        runs.clear();
        parent.clear();
        row_class.clear();
        row_class.resize(w, NONE);

        // Runs of the previous row: runs[prev.0..prev.1].
        let mut prev = (0usize, 0usize);
        for (y, row) in img.data.chunks_exact(stride).enumerate() {
            let any = if img.channels == 3 {
                classify_row::<3>(row, row_class, ball, goal)
            } else {
                classify_row::<4>(row, row_class, ball, goal)
            };
            let cur_start = runs.len();
            if any != NONE {
                let mut j = prev.0;
                let mut x = 0usize;
                while x < w {
                    let k = row_class[x];
                    if k == NONE {
                        x += 1;
                        continue;
                    }
                    let x0 = x;
                    x += 1;
                    while x < w && row_class[x] == k {
                        x += 1;
                    }
                    let (x0, x1) = (x0 as u32, x as u32);
                    let id = runs.len() as u32;
                    runs.push(Run { y: y as u32, x0, x1, class: k, label: id });
                    parent.push(id);
                    // A run of the row above touches [x0, x1) (8-connected)
                    // iff it covers a column in [x0 − 1, x1], i.e.
                    // a.x1 ≥ x0 and a.x0 ≤ x1. Runs are sorted by x.
                    while j < prev.1 && runs[j].x1 < x0 {
                        j += 1;
                    }
                    let mut t = j;
                    while t < prev.1 && runs[t].x0 <= x1 {
                        if runs[t].class == k {
                            union(parent, id, t as u32);
                        }
                        t += 1;
                    }
                }
            }
            prev = (cur_start, runs.len());
        }
    }

    /// Resolves labels, sums the moments per component and picks the largest
    /// component of each class with at least `min_area_px` pixels.
    fn measure(&mut self) -> [Option<u32>; 2] {
        let n = self.runs.len();
        self.stats.clear();
        self.stats.resize(n, Stats::EMPTY);
        for i in 0..n {
            let root = find(&mut self.parent, i as u32);
            let run = &mut self.runs[i];
            run.label = root;
            self.stats[root as usize].add(run);
        }
        let min_area = u64::from(self.cfg.min_area_px);
        let mut best: [Option<(u64, u32)>; 2] = [None, None];
        for (i, run) in self.runs.iter().enumerate() {
            if run.label != i as u32 {
                continue; // not a root
            }
            let area = self.stats[i].area;
            let slot = &mut best[usize::from(run.class - 1)];
            // Strictly larger: ties keep the first component in raster order.
            if area >= min_area && slot.is_none_or(|(a, _)| area > a) {
                *slot = Some((area, i as u32));
            }
        }
        best.map(|b| b.map(|(_, root)| root))
    }

    /// Outline refinement of each kept component ([`edges`]): its runs are
    /// replaced by the refined ones and its moments summed anew. A component
    /// left with fewer than `min_area_px` pixels is no longer kept.
    fn refine(&mut self, img: &ImageView<'_>, kept: [Option<u32>; 2]) -> [Option<u32>; 2] {
        let mut out = kept;
        for (slot, root) in kept.into_iter().enumerate() {
            let Some(root) = root else { continue };
            let class = slot as u8 + 1;
            let s = self.stats[root as usize];
            let win = Window::around(s.u_min, s.v_min, s.u_max, s.v_max, img.width, img.height);
            let Self { ball, goal, runs, edges, refined, claimed, .. } = self;
            let (ball, goal) = (*ball, *goal);
            // The other colour's pixels never join (the row loop gives the
            // ball precedence where both rules hold), nor do pixels the
            // refined ball took: a ball/goal blend joins one blob at most.
            let claimed: &[Run] = claimed;
            let other = move |x: u32, y: u32, px: [u8; 3]| {
                let is_ball = ball.hit_rgb(px);
                if class == BALL { !is_ball && goal.hit_rgb(px) } else { is_ball || in_runs(claimed, x, y) }
            };
            refined.clear();
            let own = runs.iter().filter(|r| r.label == root).map(|r| (r.y, r.x0, r.x1));
            let Some(area) = edges.refine(img, win, own, other, |y, x0, x1| {
                refined.push(Run { y, x0, x1, class, label: root });
            }) else {
                continue;
            };
            self.coverage[slot] = Some(area);
            let mut stats = Stats::EMPTY;
            for run in runs.iter_mut().filter(|r| r.label == root) {
                run.label = DROPPED;
            }
            for run in refined.iter() {
                stats.add(run);
            }
            runs.extend_from_slice(refined);
            if class == BALL {
                self.claimed.clear();
                self.claimed.extend_from_slice(&self.refined);
            }
            self.stats[root as usize] = stats;
            if stats.area < u64::from(self.cfg.min_area_px) {
                out[slot] = None;
            }
        }
        out
    }

    /// Pass 2, over the runs of the kept goal component only: the smallest
    /// radius of a pixel centre (px) and the angular width (rad).
    fn goal_extent(&mut self, root: u32, (cx, cy): (f64, f64)) -> (f64, f64) {
        let mut min_r2 = f64::INFINITY;
        self.arcs.clear();
        let arcs = &mut self.arcs;
        // The pixel centre column nearest cx is floor(cx).
        let near = cx.floor();
        for run in self.runs.iter().filter(|r| r.label == root) {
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
            let (ta, tb) = (theta_of(dxa, dy), theta_of(dxb, dy));
            let mut d = tb - ta;
            if d > PI {
                d -= TAU;
            } else if d < -PI {
                d += TAU;
            }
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

    /// Pixels of the last segmented frame (row-major, one per pixel) that
    /// belong to a component of `colour` with at least `min_area_px` pixels:
    /// every sizeable part of the goal where the robot body cuts it in two,
    /// without the isolated pixels that sensor noise makes.
    pub fn colour_mask(&self, colour: Colour, min_area_px: u32) -> Result<Vec<bool>, PerceptionError> {
        let last = self.last.ok_or(PerceptionError::NoFrame)?;
        let class = match colour {
            Colour::Ball => BALL,
            Colour::Goal => GOAL,
        };
        let w = last.width as usize;
        let mut mask = vec![false; w * last.height as usize];
        for run in self.runs.iter().filter(|r| r.label != DROPPED && r.class == class) {
            if self.stats[run.label as usize].area >= u64::from(min_area_px) {
                let row = run.y as usize * w;
                mask[row + run.x0 as usize..row + run.x1 as usize].fill(true);
            }
        }
        Ok(mask)
    }

    /// The colour-coded mask of the last segmented frame: kept ball
    /// component `[255, 0, 0]`, other ball-coloured pixels `[96, 0, 0]`, kept
    /// goal component `[0, 0, 255]`, other goal-coloured pixels `[0, 0, 96]`,
    /// the rest black.
    pub fn render_mask(&self) -> Result<RgbImage, PerceptionError> {
        let last = self.last.ok_or(PerceptionError::NoFrame)?;
        let mut mask = RgbImage::new(last.width, last.height);
        for run in self.runs.iter().filter(|r| r.label != DROPPED) {
            let kept = last.kept[usize::from(run.class - 1)] == Some(run.label);
            let level = if kept { 255 } else { 96 };
            let px = if run.class == BALL { [level, 0, 0] } else { [0, 0, level] };
            for x in run.x0..run.x1 {
                mask.put_pixel(x, run.y, image::Rgb(px));
            }
        }
        Ok(mask)
    }

    /// Writes [`Segmenter::render_mask`] as a PNG to `path`, atomically: the
    /// PNG is written to a temporary file in the same directory, then
    /// renamed over `path`, so a reader never sees a partial file.
    pub fn write_mask(&self, path: &Path) -> Result<(), PerceptionError> {
        write_png_atomic(&self.render_mask()?, path)
    }
}

/// Classifies one row into `out` (one class byte per pixel) and returns the
/// OR of the classes, so that an all-background row can be skipped.
#[inline(always)]
fn classify_row<const C: usize>(row: &[u8], out: &mut [u8], ball: &Rule, goal: &Rule) -> u8 {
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

/// Whether pixel `(x, y)` lies in one of `runs` (sorted by row).
fn in_runs(runs: &[Run], x: u32, y: u32) -> bool {
    let first = runs.partition_point(|r| r.y < y);
    runs[first..].iter().take_while(|r| r.y == y).any(|r| (r.x0..r.x1).contains(&x))
}

/// Union-find root with path halving.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let gp = parent[parent[i as usize] as usize];
        parent[i as usize] = gp;
        i = gp;
    }
    i
}

/// Joins the sets of `a` and `b`; the smaller label becomes the root.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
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

/// Writes `img` as a PNG via a temporary file in the same directory and a rename.
fn write_png_atomic(img: &RgbImage, path: &Path) -> Result<(), PerceptionError> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);

    let fail = |source| PerceptionError::Write { path: path.to_path_buf(), source };
    let name = path
        .file_name()
        .ok_or_else(|| fail(std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")))?;
    let tmp = path.with_file_name(format!(
        ".{}.{}-{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| -> std::io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut out = std::io::BufWriter::new(file);
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
            .map_err(|e| match e {
                image::ImageError::IoError(e) => e,
                other => std::io::Error::other(other),
            })?;
        out.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    Ok(())
}

/// [`Segmenter::segment_file`] with a fresh segmenter for `cfg`.
///
/// ```
/// use omni_keeper::perception::{perceive_file, PerceptionConfig};
///
/// let dir = std::env::temp_dir().join(format!("omni-keeper-doctest-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// // Green carpet with a blue goal patch straight above the centre (50, 50).
/// let img = image::RgbImage::from_fn(100, 100, |u, v| {
///     if (40..60).contains(&u) && (10..20).contains(&v) {
///         image::Rgb([30, 60, 200])
///     } else {
///         image::Rgb([40, 140, 50])
///     }
/// });
/// let frame = dir.join("frame.png");
/// img.save(&frame).unwrap();
/// let mask = dir.join("mask.png");
/// let f = perceive_file(&frame, &PerceptionConfig::default(), None, Some(&mask)).unwrap();
/// assert!(!f.ball.visible);
/// assert_eq!(f.goal.blob.area_px, 200);
/// assert_eq!(f.goal.blob.theta_deg, 0.0); // straight up
/// // Nearest pixel centres: (49.5 or 50.5, 19.5), so r = hypot(0.5, 30.5).
/// assert!((f.goal.min_r_px - 0.5f64.hypot(30.5)).abs() < 1e-9);
/// assert!(mask.exists());
/// # std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn perceive_file(
    path: &Path,
    cfg: &PerceptionConfig,
    centre: Option<(f64, f64)>,
    mask_out: Option<&Path>,
) -> Result<Features, PerceptionError> {
    Segmenter::new(cfg)?.segment_file(path, centre, mask_out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    // Renderer colours (SPEC §4, assets/scenes/default.toml).
    const BALL_C: [u8; 3] = [210, 30, 25];
    const GOAL_C: [u8; 3] = [30, 60, 200];
    const CARPET: [u8; 3] = [40, 140, 50];
    const NEGATIVES: [[u8; 3]; 7] = [
        CARPET,
        [235, 235, 235], // lines
        [120, 120, 120], // floor
        [150, 150, 150], // sky
        [45, 45, 50],    // robot
        [0, 0, 0],       // mirror holder
        [220, 220, 220], // goal outside
    ];

    fn shade(c: [u8; 3], s: f64) -> [u8; 3] {
        c.map(|x| (f64::from(x) * s).round().clamp(0.0, 255.0) as u8)
    }

    fn mix(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
        std::array::from_fn(|i| (f64::from(a[i]) * t + f64::from(b[i]) * (1.0 - t)).round() as u8)
    }

    fn gauss(rng: &mut StdRng) -> f64 {
        let u1: f64 = rng.random::<f64>().max(1e-300);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }

    /// Gaussian sensor noise of `sigma` 8-bit levels, rounded and clamped.
    fn add_noise(img: &mut RgbImage, sigma: f64, seed: u64) {
        let mut rng = StdRng::seed_from_u64(seed);
        for b in img.iter_mut() {
            *b = (f64::from(*b) + sigma * gauss(&mut rng)).round().clamp(0.0, 255.0) as u8;
        }
    }

    fn canvas(w: u32, h: u32, bg: [u8; 3]) -> RgbImage {
        RgbImage::from_pixel(w, h, image::Rgb(bg))
    }

    /// Paints every pixel whose centre satisfies `inside`; returns the count.
    fn paint(img: &mut RgbImage, inside: impl Fn(f64, f64) -> bool, colour: impl Fn(f64, f64) -> [u8; 3]) -> u32 {
        let mut n = 0;
        for v in 0..img.height() {
            for u in 0..img.width() {
                let (x, y) = (f64::from(u) + 0.5, f64::from(v) + 0.5);
                if inside(x, y) {
                    img.put_pixel(u, v, image::Rgb(colour(x, y)));
                    n += 1;
                }
            }
        }
        n
    }

    fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: [u8; 3]) -> u32 {
        paint(img, |x, y| (x - cx).hypot(y - cy) <= r, |_, _| c)
    }

    fn with_min_area(min_area_px: u32) -> Segmenter {
        Segmenter::new(&PerceptionConfig { min_area_px, ..PerceptionConfig::default() }).unwrap()
    }

    fn perceive(img: &RgbImage) -> Features {
        with_min_area(4).segment(img.into(), None).unwrap()
    }

    /// Number of pixels the mask marks as ball and as goal (any component).
    fn classified(seg: &Segmenter) -> (usize, usize) {
        let mask = seg.render_mask().unwrap();
        let ball = mask.pixels().filter(|p| p.0[0] > 0).count();
        let goal = mask.pixels().filter(|p| p.0[2] > 0).count();
        (ball, goal)
    }

    /// Class of one pixel: (is ball, is goal).
    fn class_of(seg: &mut Segmenter, c: [u8; 3]) -> (bool, bool) {
        let f = seg.segment(ImageView::new(&c, 1, 1, 3).unwrap(), None).unwrap();
        (f.ball.visible, f.goal.blob.visible)
    }

    /// Angle difference a − b folded into (−180, 180] (deg).
    fn ang_diff(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(360.0);
        if d > 180.0 { d - 360.0 } else { d }
    }

    #[test]
    fn shadowed_disc_centroid_and_area() {
        let (cx, cy, r) = (101.3, 77.6, 25.0);
        let mut img = canvas(240, 180, CARPET);
        // Left half in shadow at 35 % brightness, right half lit.
        let n = paint(
            &mut img,
            |x, y| (x - cx).hypot(y - cy) <= r,
            |x, _| if x < cx { shade(BALL_C, 0.35) } else { BALL_C },
        );
        let f = perceive(&img);
        assert!(f.ball.visible);
        assert!(!f.goal.blob.visible);
        // Every drawn pixel counts, shaded or not.
        assert_eq!(f.ball.area_px, n);
        // Bounds: the brief's; the pixel-sampled disc's digitisation error
        // for r = 25 px is a few hundredths of a pixel and under 1 % in area.
        let area = std::f64::consts::PI * r * r;
        assert!((f64::from(f.ball.area_px) - area).abs() < 0.02 * area);
        assert!((f.ball.u_px - cx).abs() < 0.1, "u {}", f.ball.u_px);
        assert!((f.ball.v_px - cy).abs() < 0.1, "v {}", f.ball.v_px);
        // Columns/rows whose centre lies within r: u 76.5 ≥ 76.3 … 125.5 ≤ 126.3,
        // v 53.5 ≥ 52.6 … 102.5 ≤ 102.6.
        assert_eq!(f.ball.bbox, BBox { u_min: 76, v_min: 53, u_max: 125, v_max: 102 });
    }

    /// Paints a disc anti-aliased with 8 × 8 samples per pixel (finer than
    /// the renderer's 2 × 2), each sample `fg(x, y)` inside and `bg(x, y)`
    /// outside, averaged like the renderer does. Returns its exact area (px).
    fn aa_disc(
        img: &mut RgbImage,
        (cx, cy, r): (f64, f64, f64),
        fg: impl Fn(f64, f64) -> [u8; 3],
        bg: impl Fn(f64, f64) -> [u8; 3],
    ) -> f64 {
        const S: u32 = 8;
        for v in 0..img.height() {
            for u in 0..img.width() {
                let mut acc = [0.0f64; 3];
                for k in 0..S * S {
                    let x = f64::from(u) + (f64::from(k % S) + 0.5) / f64::from(S);
                    let y = f64::from(v) + (f64::from(k / S) + 0.5) / f64::from(S);
                    let c = if (x - cx).hypot(y - cy) <= r { fg(x, y) } else { bg(x, y) };
                    acc.iter_mut().zip(c).for_each(|(a, c)| *a += f64::from(c));
                }
                let px = acc.map(|a| (a / f64::from(S * S)).round() as u8);
                img.put_pixel(u, v, image::Rgb(px));
            }
        }
        std::f64::consts::PI * r * r
    }

    /// Discs not made by our renderer: anti-aliased at 8 × 8, shaded from
    /// lit to 35 % across a random light direction, on carpet, on the grey
    /// floor, on the robot's black, and across a white line, without and
    /// with σ = 10 noise. With outline refinement the pixel count is
    /// unbiased and the sub-pixel area is within 10 % of πr² on every disc;
    /// the colour rule alone counts low (the shaded rim fails it).
    #[test]
    fn anti_aliased_discs_have_unbiased_area() {
        let mut rng = StdRng::seed_from_u64(3);
        let mut raw_seg = Segmenter::new(&PerceptionConfig { refine_edges: false, ..Default::default() }).unwrap();
        let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
        let (mut raw_err, mut count_err, mut worst_cov, mut worst_centre) = (vec![], vec![], 0.0f64, [0.0f64; 2]);
        for k in 0..80 {
            let (cx, cy, r) = (rng.random_range(14.0..18.0), rng.random_range(14.0..18.0), rng.random_range(3.0..9.0));
            let light: f64 = rng.random_range(0.0..TAU);
            let fg = |x: f64, y: f64| {
                let t = ((x - cx) * light.cos() + (y - cy) * light.sin()) / r; // −1 … 1
                shade(BALL_C, 0.35 + 0.65 * (0.5 + 0.5 * t))
            };
            let backgrounds: [&dyn Fn(f64, f64) -> [u8; 3]; 4] =
                [&|_, _| CARPET, &|_, _| [111, 111, 111], &|_, _| [45, 45, 50], &|x, _| {
                    if (x - cx + 1.3).abs() < 1.5 { [235, 235, 235] } else { CARPET }
                }];
            let mut img = canvas(32, 32, CARPET);
            let area = aa_disc(&mut img, (cx, cy, r), fg, backgrounds[k % 4]);
            if k % 2 == 1 {
                add_noise(&mut img, 10.0, k as u64);
            }
            let raw = raw_seg.segment((&img).into(), None).unwrap().ball;
            let got = seg.segment((&img).into(), None).unwrap().ball;
            raw_err.push((f64::from(raw.area_px) - area) / area);
            count_err.push((f64::from(got.area_px) - area) / area);
            let cov = (got.coverage_px - area) / area;
            worst_cov = worst_cov.max(cov.abs());
            // The disc's centroid is its centre; shading pulls the rule's
            // blob to the lit side. Measured worst: 0.33 px by the rule
            // alone, 0.24 px refined (σ = 10 included).
            let off = |b: &Blob| (b.u_px - cx).hypot(b.v_px - cy);
            worst_centre = [worst_centre[0].max(off(&raw)), worst_centre[1].max(off(&got))];
            assert!(off(&got) <= 0.35, "disc {k} (r {r:.2} px): centroid {:.2} px off", off(&got));
            assert!(cov.abs() <= 0.10, "disc {k} (r {r:.2} px): sub-pixel area {:.1} vs {area:.1}", got.coverage_px);
        }
        let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
        // Per background: the rule alone measured −5 % on carpet, +5 % on
        // the robot's black, −5 % across the line; refined within ±1.6 %.
        for (b, name) in ["carpet", "floor", "robot", "line"].iter().enumerate() {
            let pick = |e: &[f64]| e.iter().skip(b).step_by(4).copied().collect::<Vec<_>>();
            let (rule, refined) = (mean(&pick(&raw_err)), mean(&pick(&count_err)));
            eprintln!("{name}: mean area error, rule alone {:+.1} %, refined {:+.1} %", 100.0 * rule, 100.0 * refined);
            assert!(refined.abs() < 0.025, "{name}: refined count biased by {:+.3}", refined);
            if *name != "floor" {
                assert!(rule.abs() > 0.03, "{name}: these discs should bias the rule alone, got {rule:+.3}");
            }
        }
        eprintln!(
            "worst sub-pixel area error {:.1} %; worst centroid, rule alone {:.2} px, refined {:.2} px",
            100.0 * worst_cov,
            worst_centre[0],
            worst_centre[1]
        );
    }

    /// A column of half-ball, half-goal blends between a red and a blue
    /// block: each blend pixel joins one blob at most.
    #[test]
    fn a_ball_goal_blend_joins_one_blob_at_most() {
        let mut img = canvas(20, 14, CARPET);
        for v in 2..12 {
            for u in 2..13 {
                let c = match u {
                    2..=6 => BALL_C,
                    7 => [120, 45, 112],
                    _ => GOAL_C,
                };
                img.put_pixel(u, v, image::Rgb(c));
            }
        }
        let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
        let f = seg.segment((&img).into(), None).unwrap();
        let ball = seg.colour_mask(Colour::Ball, 1).unwrap();
        let goal = seg.colour_mask(Colour::Goal, 1).unwrap();
        assert!(ball.iter().zip(&goal).all(|(b, g)| !(b & g)), "a pixel in both blobs");
        let blend_taken = (2..12).filter(|&v| ball[v * 20 + 7] || goal[v * 20 + 7]).count();
        assert_eq!(f.ball.area_px + f.goal.blob.area_px, 2 * 50 + blend_taken as u32);
    }

    #[test]
    fn largest_red_blob_is_kept() {
        let mut img = canvas(200, 150, CARPET);
        let small = disc(&mut img, 150.5, 100.5, 7.0, BALL_C);
        let big = disc(&mut img, 50.5, 50.5, 12.0, BALL_C);
        assert!(small < big);
        let f = perceive(&img);
        assert_eq!(f.ball.area_px, big);
        assert!((f.ball.u_px - 50.5).abs() < 1e-9 && (f.ball.v_px - 50.5).abs() < 1e-9);
    }

    #[test]
    fn diagonal_neighbours_join_8_connectivity() {
        // Two 3×3 squares that touch only at a corner: one component of 18.
        let mut img = canvas(40, 40, CARPET);
        paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| BALL_C);
        paint(&mut img, |x, y| (13.0..16.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| BALL_C);
        let f = with_min_area(10).segment((&img).into(), None).unwrap();
        assert!(f.ball.visible);
        assert_eq!(f.ball.area_px, 18);

        // The same touching anti-diagonally (the other corner).
        let mut img = canvas(40, 40, CARPET);
        paint(&mut img, |x, y| (13.0..16.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| GOAL_C);
        paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| GOAL_C);
        let f = with_min_area(10).segment((&img).into(), None).unwrap();
        assert_eq!(f.goal.blob.area_px, 18);

        // A staircase line of single pixels is one component.
        let mut img = canvas(40, 40, CARPET);
        for k in 0..12 {
            img.put_pixel(30 - k, 5 + k, image::Rgb(BALL_C));
        }
        let f = with_min_area(12).segment((&img).into(), None).unwrap();
        assert_eq!(f.ball.area_px, 12);

        // One background column between the squares separates them.
        let mut img = canvas(40, 40, CARPET);
        paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| BALL_C);
        paint(&mut img, |x, y| (14.0..17.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| BALL_C);
        assert!(!with_min_area(10).segment((&img).into(), None).unwrap().ball.visible);
        assert_eq!(with_min_area(9).segment((&img).into(), None).unwrap().ball.area_px, 9);

        // A red run touching a blue run does not join it.
        let mut img = canvas(40, 40, CARPET);
        paint(&mut img, |x, y| (10.0..20.0).contains(&x) && (10.0..11.0).contains(&y), |_, _| BALL_C);
        paint(&mut img, |x, y| (10.0..20.0).contains(&x) && (11.0..12.0).contains(&y), |_, _| GOAL_C);
        let f = perceive(&img);
        assert_eq!((f.ball.area_px, f.goal.blob.area_px), (10, 10));
    }

    #[test]
    fn blob_below_min_area_is_not_visible() {
        let mut img = canvas(20, 20, CARPET);
        for u in 5..8 {
            img.put_pixel(u, 5, image::Rgb(BALL_C));
        }
        let f = perceive(&img);
        assert!(!f.ball.visible);
        assert_eq!(f.ball, Blob::default());
        img.put_pixel(8, 6, image::Rgb(BALL_C));
        assert_eq!(perceive(&img).ball.area_px, 4);
    }

    #[test]
    fn renderer_colours_at_every_shade() {
        let mut seg = with_min_area(1);
        for k in 0..=14 {
            let s = 0.30 + 0.05 * f64::from(k);
            assert_eq!(class_of(&mut seg, shade(BALL_C, s)), (true, false), "ball at {s}");
            assert_eq!(class_of(&mut seg, shade(GOAL_C, s)), (false, true), "goal at {s}");
            for (i, &a) in NEGATIVES.iter().enumerate() {
                assert_eq!(class_of(&mut seg, shade(a, s)), (false, false), "{a:?} at {s}");
                // Anti-aliased edges between background colours.
                for &b in &NEGATIVES[i + 1..] {
                    for t in [0.25, 0.5, 0.75] {
                        let c = shade(mix(a, b, t), s);
                        assert_eq!(class_of(&mut seg, c), (false, false), "{c:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn noisy_background_has_no_ball_or_goal() {
        // 7 background colours × 4 shades in 80×60 tiles, σ = 10 noise.
        let shades = [0.35, 0.45, 0.7, 1.0];
        let mut img = canvas(560, 240, [0, 0, 0]);
        for (i, &c) in NEGATIVES.iter().enumerate() {
            for (j, &s) in shades.iter().enumerate() {
                let (u0, v0) = (80.0 * i as f64, 60.0 * j as f64);
                paint(
                    &mut img,
                    |x, y| (u0..u0 + 80.0).contains(&x) && (v0..v0 + 60.0).contains(&y),
                    |_, _| shade(c, s),
                );
            }
        }
        add_noise(&mut img, 10.0, 7);
        let mut seg = with_min_area(4);
        let f = seg.segment((&img).into(), None).unwrap();
        assert!(!f.ball.visible, "{:?}", f.ball);
        assert!(!f.goal.blob.visible, "{:?}", f.goal);
        // Single flickering pixels are allowed, but rare: the worst tile
        // (robot, for blue) measures under 1 %, so under 0.3 % overall.
        let (ball, goal) = classified(&seg);
        let n = (560 * 240) as f64;
        assert!((ball as f64) < 0.003 * n && (goal as f64) < 0.003 * n, "{ball} {goal}");
    }

    #[test]
    fn noisy_shaded_ball_and_goal_still_count() {
        // Bounds from the rule margins: ≥ 96 % of 35 %-shade ball pixels and
        // ≥ 98 % of 45 %-shade goal pixels pass under σ = 10 (measured).
        let mut img = canvas(200, 100, CARPET);
        let nb = paint(&mut img, |x, _| x < 100.0, |_, _| shade(BALL_C, 0.35));
        let ng = paint(&mut img, |x, _| x >= 100.0, |_, _| shade(GOAL_C, 0.45));
        add_noise(&mut img, 10.0, 11);
        let mut seg = with_min_area(4);
        let f = seg.segment((&img).into(), None).unwrap();
        let (ball, goal) = classified(&seg);
        assert!(ball as f64 > 0.94 * f64::from(nb), "ball {ball}/{nb}");
        assert!(goal as f64 > 0.96 * f64::from(ng), "goal {goal}/{ng}");
        assert!(f64::from(f.ball.area_px) > 0.9 * f64::from(nb));
        assert!(f64::from(f.goal.blob.area_px) > 0.9 * f64::from(ng));
    }

    #[test]
    fn theta_convention() {
        // 101×101: default centre (50.5, 50.5) is the centre of pixel (50, 50).
        let cases = [
            ((50.5, 20.5), 0.0),
            ((20.5, 50.5), 90.0),
            ((80.5, 50.5), -90.0),
            ((50.5, 80.5), 180.0),
            ((30.5, 30.5), 45.0),
            ((70.5, 70.5), -135.0),
        ];
        for ((u, v), want) in cases {
            let mut img = canvas(101, 101, CARPET);
            disc(&mut img, u, v, 2.0, BALL_C);
            let f = perceive(&img);
            assert_eq!(f.centre_px, [50.5, 50.5]);
            assert!((f.ball.u_px - u).abs() < 1e-9 && (f.ball.v_px - v).abs() < 1e-9);
            // Exact values: the centroid is an exact pixel centre.
            assert!((f.ball.theta_deg - want).abs() < 1e-9, "({u}, {v}): {}", f.ball.theta_deg);
            assert!((f.ball.theta_rad - want.to_radians()).abs() < 1e-12);
            let r = (u - 50.5f64).hypot(v - 50.5);
            assert!((f.ball.r_px - r).abs() < 1e-9);
            assert_eq!(f.ball.polar(), Some((f.ball.r_px, f.ball.theta_rad)));
        }
    }

    /// Blue annular sector `r ∈ [r0, r1]`, `θ ∈ [lo, lo + span]` (deg) about
    /// the centre of a 300×300 image; returns the perceived goal.
    fn sector(r0: f64, r1: f64, lo: f64, span: f64) -> GoalBlob {
        let c = 150.0;
        let mut img = canvas(300, 300, CARPET);
        paint(
            &mut img,
            |x, y| {
                let (dx, dy) = (x - c, y - c);
                let r = dx.hypot(dy);
                let t = theta_of(dx, dy).to_degrees();
                (r0..=r1).contains(&r) && (t - lo).rem_euclid(360.0) <= span
            },
            |_, _| GOAL_C,
        );
        perceive(&img).goal
    }

    #[test]
    fn goal_min_radius_and_angular_width() {
        // Bounds: pixel centres sample the sector, so the nearest one is
        // within half a pixel diagonal (0.71 px) outside r0, and the outermost
        // directions within one pixel pitch at r1 (< 0.5° at 120 px) inside.
        for (lo, span, dir) in [
            (20.0, 60.0, 50.0),
            (150.0, 60.0, 180.0),  // straddles ±180°
            (-100.0, 250.0, 25.0), // wider than 180°
            (-30.0, 30.0, -15.0),
        ] {
            let g = sector(60.0, 120.0, lo, span);
            assert!(g.blob.visible);
            assert!((60.0..60.71).contains(&g.min_r_px), "{lo}+{span}: r {}", g.min_r_px);
            assert!(g.width_deg <= span && g.width_deg > span - 1.0, "{lo}+{span}: width {}", g.width_deg);
            assert!((g.width_rad.to_degrees() - g.width_deg).abs() < 1e-9);
            assert!(ang_diff(g.blob.theta_deg, dir).abs() < 0.5, "{lo}+{span}: dir {}", g.blob.theta_deg);
        }
        // A full ring is 360° wide.
        let g = sector(60.0, 80.0, -180.0, 360.0);
        assert!(g.width_deg > 359.0, "{}", g.width_deg);
    }

    #[test]
    fn custom_centre() {
        let mut img = canvas(300, 200, CARPET);
        disc(&mut img, 100.5, 40.5, 3.0, BALL_C);
        let mut seg = with_min_area(4);
        let f = seg.segment((&img).into(), Some((100.5, 90.5))).unwrap();
        assert_eq!(f.centre_px, [100.5, 90.5]);
        assert!((f.ball.r_px - 50.0).abs() < 1e-9);
        assert!(f.ball.theta_deg.abs() < 1e-9);
        // About the default centre (150, 100) it is up and to the left.
        let f = seg.segment((&img).into(), None).unwrap();
        assert_eq!(f.centre_px, [150.0, 100.0]);
        assert!((f.ball.theta_deg - (49.5f64).atan2(59.5).to_degrees()).abs() < 1e-9);
        assert!(matches!(seg.segment((&img).into(), Some((f64::NAN, 1.0))), Err(PerceptionError::Centre { .. })));
    }

    #[test]
    fn bad_buffers_are_typed_errors() {
        let e = ImageView::new(&[0; 10], 2, 2, 3).unwrap_err();
        assert!(matches!(e, PerceptionError::BufferSize { expected: 12, actual: 10, .. }));
        let msg = e.to_string();
        assert!(msg.contains("10") && msg.contains("12") && msg.contains("2×2"), "{msg}");
        let e = ImageView::new(&[0; 8], 2, 2, 2).unwrap_err();
        assert!(matches!(e, PerceptionError::Channels { channels: 2 }));
        assert!(e.to_string().contains('2'));
        assert!(matches!(ImageView::new(&[], 0, 5, 3), Err(PerceptionError::EmptyImage { width: 0, height: 5 })));
        assert!(ImageView::new(&[0; 16], 2, 2, 4).is_ok());
    }

    #[test]
    fn bad_files_are_errors_not_panics() {
        let dir = tempfile::tempdir().unwrap();
        let mut img = canvas(64, 48, CARPET);
        disc(&mut img, 20.0, 20.0, 8.0, BALL_C);
        let good = dir.path().join("good.png");
        img.save(&good).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let cfg = PerceptionConfig::default();
        assert!(perceive_file(&good, &cfg, None, None).unwrap().ball.visible);

        for cut in [bytes.len() / 2, 40, 8, 3] {
            let bad = dir.path().join(format!("cut{cut}.png"));
            std::fs::write(&bad, &bytes[..cut]).unwrap();
            let e = load_image(&bad).unwrap_err();
            assert!(matches!(e, PerceptionError::Decode { .. }), "{cut}: {e}");
            assert!(e.to_string().contains(&format!("cut{cut}.png")));
            assert!(perceive_file(&bad, &cfg, None, None).is_err());
        }
        let text = dir.path().join("notes.png");
        std::fs::write(&text, "not an image at all").unwrap();
        assert!(matches!(load_image(&text), Err(PerceptionError::Decode { .. })));
        let missing = dir.path().join("missing.png");
        let e = perceive_file(&missing, &cfg, None, None).unwrap_err();
        assert!(matches!(e, PerceptionError::Read { .. }));
        assert!(e.to_string().contains("missing.png"));
    }

    #[test]
    fn mask_png_is_colour_coded_and_atomic() {
        let dir = tempfile::tempdir().unwrap();
        let mut img = canvas(80, 60, CARPET);
        disc(&mut img, 20.5, 20.5, 6.0, BALL_C);
        disc(&mut img, 60.5, 20.5, 3.0, BALL_C);
        disc(&mut img, 40.5, 45.5, 5.0, GOAL_C);
        let mut seg = with_min_area(4);
        let out = dir.path().join("mask.png");
        assert!(matches!(seg.write_mask(&out), Err(PerceptionError::NoFrame)));
        seg.segment((&img).into(), None).unwrap();
        seg.write_mask(&out).unwrap();
        seg.write_mask(&out).unwrap(); // overwrites
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["mask.png"], "temporary file left behind");
        let mask = load_image(&out).unwrap();
        assert_eq!(mask.dimensions(), (80, 60));
        assert_eq!(mask.get_pixel(20, 20).0, [255, 0, 0]);
        assert_eq!(mask.get_pixel(60, 20).0, [96, 0, 0]);
        assert_eq!(mask.get_pixel(40, 45).0, [0, 0, 255]);
        assert_eq!(mask.get_pixel(2, 2).0, [0, 0, 0]);
        let lit = mask.pixels().filter(|p| p.0 != [0, 0, 0]).count();
        let want = img.pixels().filter(|p| p.0 != CARPET).count();
        assert_eq!(lit, want);
        let e = seg.write_mask(&dir.path().join("no/such/dir/m.png")).unwrap_err();
        assert!(matches!(e, PerceptionError::Write { .. }));
    }

    #[test]
    fn rgba_dynamic_and_reuse_agree() {
        let mut img = canvas(120, 90, CARPET);
        disc(&mut img, 30.0, 40.0, 9.0, shade(BALL_C, 0.6));
        paint(&mut img, |x, y| x > 70.0 && y < 20.0, |_, _| GOAL_C);
        add_noise(&mut img, 10.0, 3);
        let fresh = perceive(&img);
        assert!(fresh.ball.visible && fresh.goal.blob.visible);

        let mut seg = with_min_area(4);
        // A different frame first, to dirty the buffers.
        let mut other = canvas(333, 17, GOAL_C);
        disc(&mut other, 5.0, 5.0, 4.0, BALL_C);
        seg.segment((&other).into(), None).unwrap();
        assert_eq!(seg.segment((&img).into(), None).unwrap(), fresh);

        let rgba = DynamicImage::ImageRgb8(img.clone()).into_rgba8();
        assert_eq!(seg.segment((&rgba).into(), None).unwrap(), fresh);
        let dynamic = DynamicImage::ImageRgb8(img.clone());
        assert_eq!(seg.segment_image(&dynamic, None).unwrap(), fresh);
        let wide = DynamicImage::ImageRgb16(DynamicImage::ImageRgb8(img).into_rgb16());
        assert_eq!(seg.segment_image(&wide, None).unwrap(), fresh);
    }

    #[test]
    fn config_is_validated() {
        let mut cfg = PerceptionConfig::default();
        assert!(cfg.validate().is_ok());
        cfg.goal.min_ratio = 1.5;
        let e = Segmenter::new(&cfg).unwrap_err();
        assert!(e.to_string().contains("perception.goal.min_ratio") && e.to_string().contains("1.5"));
        let mut cfg = PerceptionConfig::default();
        cfg.ball.min_margin = 0;
        assert!(matches!(cfg.validate(), Err(PerceptionError::Config { key: "perception.ball.min_margin", .. })));
        let cfg = PerceptionConfig { min_area_px: 0, ..PerceptionConfig::default() };
        assert!(cfg.validate().is_err());
    }

    #[test]
    fn features_serialise_to_json() {
        let mut img = canvas(40, 40, CARPET);
        disc(&mut img, 10.0, 20.0, 3.0, GOAL_C);
        let v = serde_json::to_value(perceive(&img)).unwrap();
        assert_eq!(v["ball"]["visible"], false);
        assert_eq!(v["goal"]["visible"], true);
        assert_eq!(v["goal"]["theta_deg"], 90.0);
        assert!(v["goal"]["min_r_px"].as_f64().unwrap() > 6.0);
        assert_eq!(v["centre_px"], serde_json::json!([20.0, 20.0]));
    }
}
