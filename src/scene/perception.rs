//! The `[perception]` section: the segmenter's colour rules and blob limits.

use serde::{Deserialize, Serialize};

use super::{SceneError, invalid};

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
    /// pixels (≥ 90 % at 35 %) still count.
    pub fn goal_blue() -> Self {
        Self { channel: Channel::Blue, min_level: 45, min_margin: 30, min_ratio: 0.40 }
    }

    fn validate(&self, prefix: &'static [&'static str; 2]) -> Result<(), SceneError> {
        if self.min_margin == 0 {
            return Err(invalid(
                prefix[0],
                self.min_margin.to_string(),
                "must be at least 1 so that the dominant channel is strictly largest",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_ratio) {
            return Err(invalid(prefix[1], self.min_ratio.to_string(), "must be in [0, 1]"));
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
    /// covers at least half of it (see `src/perception/edges.rs`). Default on:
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
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.min_area_px == 0 {
            return Err(invalid("perception.min_area_px", 0, "must be at least 1"));
        }
        self.ball.validate(&["perception.ball.min_margin", "perception.ball.min_ratio"])?;
        self.goal.validate(&["perception.goal.min_margin", "perception.goal.min_ratio"])
    }
}
