//! Perception: the colour-blob segmenter of docs/design.md §5 (red ball, blue goal).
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
//! # Conventions (docs/design.md §3)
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

mod colour;
mod edges;
mod extent;
mod features;
mod load;
mod mask;
mod runs;
mod segment;
mod view;

pub use crate::scene::{Channel, ColourRule, PerceptionConfig};
pub use features::{BBox, Blob, Colour, Features, GoalBlob};
pub use load::{load_image, perceive_file};
pub use segment::Segmenter;
pub use view::ImageView;

use std::path::PathBuf;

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
    #[error(transparent)]
    Config(#[from] crate::scene::SceneError),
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
    /// The mask PNG could not be encoded or written.
    #[error("mask PNG: {0}")]
    Write(#[from] crate::io::IoError),
}

#[cfg(test)]
mod tests;
