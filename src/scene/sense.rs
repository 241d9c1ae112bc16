//! The checks of a scene that need several sections (docs/design.md §4,
//! §10): a camera that sees the field, the goal seen from under its roof,
//! a ball and a robot that fit on the field.

use nalgebra::Vector3;

use super::{MirrorShape, Scene, SceneError, invalid};
use crate::geometry::Pose;
use crate::optics::{Optics, SceneCamera};

impl Scene {
    /// The checks that need several sections: a camera that sees the field
    /// and a ball and robot that fit on it. Each failure would otherwise
    /// give black or one-colour frames, or starts that cannot be placed.
    pub(super) fn check_physical_sense(&self) -> Result<(), SceneError> {
        let (m, c) = (self.mirror(), self.mirror.height_mm);
        // docs/design.md §2: the pinhole sits at the lower focus, c below the mirror centre.
        if self.is_eq1() && c - m.c() <= 0.0 {
            return Err(invalid(
                "mirror.height_mm",
                c,
                format!(
                    "puts the camera pinhole {:.1} mm under the floor (it sits c = {:.1} mm below the mirror centre); raise the mirror above {:.1} mm",
                    m.c() - c,
                    m.c(),
                    m.c()
                ),
            ));
        }
        // A mirror so flat or so pointed that the whole horizon images into a
        // couple of pixels at the start focal length renders one-colour frames.
        // Where eq. 1 does not hold, the mirror may not see the horizon at
        // all (a cone); the floor's ring below bounds what it must show.
        let cam = self.optics(self.camera.focal_mm)?;
        let horizon = match &cam {
            SceneCamera::Eq1(c) => c.horizon_radius_px(),
            SceneCamera::Traced(c) => c.rim_radius_px(),
            SceneCamera::Calibrated(c) => c.reach_px(),
        };
        if self.is_eq1() && !(horizon.is_finite() && horizon >= 2.0) {
            return Err(invalid(
                "mirror.a2_mm2",
                self.mirror.a2_mm2,
                format!(
                    "with mirror.b2_mm2 = {} the horizon images at {horizon:.3} px from the centre ({} px wide at \
                     f = {} mm): the field would fill under 2 px",
                    self.mirror.b2_mm2, self.camera.width_px, self.camera.focal_mm
                ),
            ));
        }
        // The floor from the body's edge out to the field's length must image
        // onto a ring of a couple of pixels and a twentieth of the horizon's
        // radius at least, else frames show next to no carpet and the ball a
        // dot of a pixel (a mirror raised far up). A ratio of radii, so that
        // it holds at every image size.
        let home = Pose::new(0.0, 0.0, 0.0);
        let radius = |p: Vector3<f64>| cam.project_world(&home, p).map_or(0.0, |(q, _)| q.r_px);
        let (edge, far) = if self.is_eq1() {
            (
                radius(Vector3::new(0.0, self.robot.radius_mm, self.robot.height_mm)),
                radius(Vector3::new(0.0, self.field.length_mm, 0.0)),
            )
        } else {
            // A mirror without eq. 1 may see only a band of the floor (a
            // cone): the ring is that band's, sampled out to the field's length.
            let (r0, r1) = (self.robot.radius_mm, self.field.length_mm);
            let seen = (0..=64).map(|k| radius(Vector3::new(0.0, r0 + (r1 - r0) * k as f64 / 64.0, 0.0)));
            let seen: Vec<f64> = seen.filter(|r| *r > 0.0).collect();
            (seen.iter().copied().fold(f64::INFINITY, f64::min), seen.iter().copied().fold(0.0, f64::max))
        };
        // A calibrated camera may have rays far past its image (no rim):
        // the image's half diagonal bounds what it shows.
        let horizon = match &cam {
            SceneCamera::Calibrated(c) => horizon.min(0.5 * f64::from(c.width).hypot(f64::from(c.height))),
            _ => horizon,
        };
        let least = (horizon / 20.0).max(2.0);
        let ring = far - edge;
        if ring.is_nan() || ring < least {
            let (key, height) = if self.is_calibrated() {
                ("camera.camera_height_mm", self.camera.camera_height_mm)
            } else {
                match self.mirror.shape {
                    MirrorShape::Hyperbolic => ("mirror.height_mm", Some(self.mirror.height_mm)),
                    MirrorShape::Spherical => ("mirror.centre_height_mm", self.mirror.centre_height_mm),
                    MirrorShape::Conic => ("mirror.apex_height_mm", self.mirror.apex_height_mm),
                    MirrorShape::Parabolic => ("mirror.focus_height_mm", self.mirror.focus_height_mm),
                    MirrorShape::Profile => ("mirror.profile_mm", None),
                }
            };
            return Err(invalid(
                key,
                height.unwrap_or_default(),
                format!(
                    "the floor from the robot's edge to {} mm away (field.length_mm) images onto a ring {:.2} px \
                     wide (r = {edge:.2} to {far:.2} px, under {least:.2} px: 1/20 of the horizon's {horizon:.1} px), \
                     so frames would show next to no field; lower the {}",
                    self.field.length_mm,
                    far - edge,
                    if self.is_calibrated() { "camera" } else { "mirror" },
                ),
            ));
        }
        // docs/design.md §4: the camera sees the goal from under its roof
        // (only the mouth shows the inside); the oracle's closed form and the
        // goal features rest on it.
        // The highest viewpoint: the focus, or the rim of a mirror without one.
        let focus = match &cam {
            SceneCamera::Eq1(c) => c.focus_world(&home).z,
            SceneCamera::Traced(c) => c.shift.z + c.surface.height_at(c.surface.rim()),
            // Checked with its own key (camera.camera_height_mm).
            SceneCamera::Calibrated(_) => f64::NEG_INFINITY,
        };
        if focus >= self.goal.height_mm {
            return Err(invalid(
                "mirror.height_mm",
                self.mirror.height_mm,
                format!(
                    "puts the mirror focus at {focus:.1} mm, not below the goal's roof (goal.height_mm = {}): \
                     lower the mirror below {:.1} mm or raise the goal",
                    self.goal.height_mm,
                    self.goal.height_mm - m.c()
                ),
            ));
        }
        let f = &self.field;
        let fits = |d: f64| d < f.width_mm.min(f.length_mm);
        if !fits(2.0 * self.ball.radius_mm) {
            return Err(invalid(
                "ball.radius_mm",
                self.ball.radius_mm,
                format!("the ball does not fit on the field ({} × {} mm)", f.width_mm, f.length_mm),
            ));
        }
        if !fits(2.0 * self.robot.radius_mm) {
            return Err(invalid(
                "robot.radius_mm",
                self.robot.radius_mm,
                format!("the robot does not fit on the field ({} × {} mm)", f.width_mm, f.length_mm),
            ));
        }
        Ok(())
    }
}
