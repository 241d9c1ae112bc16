//! Image files: loading any supported format and segmenting a file.

use std::path::Path;

use image::{DynamicImage, RgbImage};

use super::{Features, PerceptionConfig, PerceptionError, Segmenter};

/// Loads an image file of any supported format (PNG, JPEG, GIF, BMP, TIFF,
/// WebP; detected from the content, not the extension) as 8-bit RGB (an
/// alpha channel is dropped, 16-bit channels are scaled to 8 bits).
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

impl Segmenter {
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
