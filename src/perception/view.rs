//! The borrowed image the segmenter reads.

use image::{RgbImage, RgbaImage};

use super::PerceptionError;

/// A borrowed, tightly packed 8-bit RGB or RGBA image (alpha is ignored).
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    pub(super) data: &'a [u8],
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) channels: usize,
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
