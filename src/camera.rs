//! The camera with attention control (docs/design.md §6): it renders a frame at the
//! current focal length, segments it, and lets its [`Zoom`] set the focal
//! length of the next frame.

use crate::geometry::Pose;
use crate::perception::{Features, ImageView, PerceptionError, Segmenter};
use crate::render::{FrameSpec, RenderError, RenderedFrame, Renderer};
use crate::scene::Scene;
use crate::scene::SceneError;
use crate::servo::{Attention, ServoMode, Zoom, ZoomServo};

/// What can go wrong in the attention camera's loop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AttentionError {
    /// The servo's settings are unusable.
    #[error(transparent)]
    Servo(#[from] SceneError),
    /// The segmenter's settings are unusable or the frame is malformed.
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    /// Rendering the frame failed.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// One frame seen by the [`AttentionCamera`]: the rendered image, what the
/// segmenter found in it and the servo's answer.
#[derive(Debug, Clone)]
pub struct ObservedFrame {
    /// The rendered frame.
    pub frame: RenderedFrame,
    /// What the segmenter found in it.
    pub features: Features,
    /// Focal length the frame was rendered with (mm).
    pub focal_mm: f64,
    /// Focal length set for the next frame (mm); equal to `focal_mm` with
    /// attention off.
    pub next_focal_mm: f64,
    /// The servo's mode after this frame; `None` with attention off.
    pub mode: Option<ServoMode>,
}

/// The camera with attention control: a [`Zoom`] (the focal length and,
/// with attention on, the [`ZoomServo`]) and the [`Segmenter`].
///
/// Each frame is rendered at the current focal length, segmented, and the
/// ball's measured image radius (the blob centroid's distance from the image
/// centre, px) goes to the zoom, which sets the focal length of the **next**
/// frame (one frame of delay, as on the robot). A ball not seen makes the
/// servo zoom out ([`ServoMode::Searching`]). With attention off the focal
/// length stays at the scene's `camera.focal_mm` and no servo exists (its
/// settings are then not checked).
///
/// [`AttentionCamera::observe`] renders with a [`Renderer`]; a caller that
/// renders or segments by itself renders at [`AttentionCamera::focal`] and
/// passes the result to [`AttentionCamera::observe_image`] or the measured
/// radius to [`AttentionCamera::feed`].
#[derive(Debug, Clone)]
pub struct AttentionCamera {
    zoom: Zoom,
    segmenter: Segmenter,
}

impl AttentionCamera {
    /// A camera for `scene`, starting at the scene's `camera.focal_mm`;
    /// `attention` switches the zoom servo on. Checks the servo settings
    /// (with attention on) and the perception settings.
    pub fn new(scene: &Scene, attention: impl Into<Attention>) -> Result<Self, AttentionError> {
        Ok(Self { zoom: Zoom::new(scene, attention.into())?, segmenter: Segmenter::new(&scene.perception)? })
    }

    /// Whether the zoom servo is on.
    pub fn attention(&self) -> bool {
        self.zoom.attention().is_on()
    }

    /// Focal length (mm) the next frame is to be rendered with.
    pub fn focal(&self) -> f64 {
        self.zoom.focal()
    }

    /// The servo's mode; `None` with attention off.
    pub fn mode(&self) -> Option<ServoMode> {
        self.zoom.mode()
    }

    /// The servo; `None` with attention off.
    pub fn servo(&self) -> Option<&ZoomServo> {
        self.zoom.servo()
    }

    /// Restarts the servo at focal length `focal` (mm, clamped to the zoom
    /// range), e.g. at the start of a trial. With attention off it does nothing.
    pub fn reset(&mut self, focal: f64) {
        self.zoom.reset(focal);
    }

    /// Takes the ball radius (px) measured on a frame rendered at
    /// [`AttentionCamera::focal`] (`None`: not seen) and returns the focal
    /// length (mm) of the next frame.
    pub fn feed(&mut self, ball_radius_px: Option<f64>) -> f64 {
        self.zoom.feed(ball_radius_px)
    }

    /// Segments a frame rendered at [`AttentionCamera::focal`], feeds the
    /// ball's radius to the servo, and returns the features and the focal
    /// length (mm) of the next frame. `centre` is the image centre (px),
    /// `None` for the middle of the image.
    pub fn observe_image(
        &mut self,
        img: ImageView<'_>,
        centre: Option<(f64, f64)>,
    ) -> Result<(Features, f64), AttentionError> {
        let features = self.segmenter.segment(img, centre)?;
        let next = self.feed(features.ball.visible.then_some(features.ball.r_px));
        Ok((features, next))
    }

    /// Renders the world (robot `pose`, ball centre `ball` on the floor, mm)
    /// at the current focal length with sensor-noise seed `noise_seed`,
    /// segments it, and advances the servo.
    pub fn observe(
        &mut self,
        renderer: &mut Renderer,
        pose: &Pose,
        ball: [f64; 2],
        noise_seed: u32,
    ) -> Result<ObservedFrame, AttentionError> {
        let focal_mm = self.focal();
        let frame = renderer.render_one(&FrameSpec { pose: *pose, ball, focal_mm, noise_seed })?;
        let (features, next_focal_mm) = self.observe_image((&frame.rgb).into(), None)?;
        Ok(ObservedFrame { frame, features, focal_mm, next_focal_mm, mode: self.mode() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attention_camera_feeds_the_servo_with_one_frame_of_delay() {
        let scene = Scene::default();
        let mut cam = AttentionCamera::new(&scene, true).unwrap();
        assert_eq!(cam.focal(), 10.0);
        // A red disc of radius 6 px centred 50 px above the image centre:
        // r = 50 < 120, so the next frame zooms in by K (120 − 50) = 4.2 mm,
        // rate-limited to 1.5 mm.
        let mut img = image::RgbImage::from_pixel(640, 480, image::Rgb([40, 140, 50]));
        for (x, y, p) in img.enumerate_pixels_mut() {
            if (x as f64 + 0.5 - 320.0).hypot(y as f64 + 0.5 - 190.0) < 6.0 {
                *p = image::Rgb([210, 30, 25]);
            }
        }
        let (f, next) = cam.observe_image((&img).into(), None).unwrap();
        assert!((f.ball.r_px - 50.0).abs() < 1e-9);
        assert!((next - 11.5).abs() < 1e-12 && cam.focal() == next);
        assert_eq!(cam.mode(), Some(ServoMode::Tracking));
        // No ball: zoom out at the rate limit.
        let empty = image::RgbImage::from_pixel(640, 480, image::Rgb([40, 140, 50]));
        let (_, next) = cam.observe_image((&empty).into(), None).unwrap();
        assert!((next - 10.0).abs() < 1e-12);
        assert_eq!(cam.mode(), Some(ServoMode::Searching));

        // Attention off: f fixed, and an unstable gain is not even looked at.
        let mut bad = Scene::default();
        bad.servo.gain_mm_per_px = 1.0;
        assert!(matches!(AttentionCamera::new(&bad, true), Err(AttentionError::Servo(_))));
        let mut off = AttentionCamera::new(&bad, false).unwrap();
        let (_, next) = off.observe_image((&img).into(), None).unwrap();
        assert_eq!((next, off.focal(), off.mode()), (10.0, 10.0, None));
        off.reset(30.0);
        assert_eq!(off.focal(), 10.0);
    }
}
