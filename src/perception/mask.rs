//! Masks of the last segmented frame: per-colour boolean masks and the colour-coded PNG.

use std::path::Path;

use image::RgbImage;

use super::colour::{BALL, GOAL};
use super::runs::DROPPED;
use super::{Colour, PerceptionError, Segmenter};

impl Segmenter {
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

    /// Writes [`Segmenter::render_mask`] as a PNG to `path`, atomically
    /// ([`crate::io::save_png`]), so a reader never sees a partial file.
    pub fn write_mask(&self, path: &Path) -> Result<(), PerceptionError> {
        Ok(crate::io::save_png(path, &self.render_mask()?)?)
    }
}
