//! What perception reports: blobs and the goal's extent, in image polar coordinates.

use serde::Serialize;

use super::runs::Stats;
use crate::geometry::image_polar;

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
    pub(super) fn from_stats(s: &Stats, centre: (f64, f64), coverage: Option<f64>) -> Self {
        let n = s.area as f64;
        let u = s.sum2u as f64 / (2.0 * n);
        let v = s.sum2v as f64 / (2.0 * n);
        let (r, theta) = image_polar(u - centre.0, v - centre.1);
        Self {
            visible: true,
            area_px: s.area as u32,
            coverage_px: coverage.unwrap_or(n),
            bbox: BBox { u_min: s.u_min, v_min: s.v_min, u_max: s.u_max, v_max: s.v_max },
            u_px: u,
            v_px: v,
            r_px: r,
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
