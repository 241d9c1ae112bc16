//! Perception: the colour-blob segmenter of SPEC §5 (red ball, blue goal).

use serde::{Deserialize, Serialize};

/// Colour rules and blob limits of the segmenter.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Smallest blob kept (px).
    pub min_area_px: u32,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self { min_area_px: 4 }
    }
}
