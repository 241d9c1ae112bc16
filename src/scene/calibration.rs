//! docs/design.md §10.1: a user's calibration file as the scene's camera
//! (`[camera] calibration`, `looking`, `fov_deg`, `camera_height_mm`),
//! loaded and checked, and as the [`CalibratedCamera`] of [`crate::optics`].

use std::path::Path;
use std::sync::Arc;

use super::{MirrorConfig, Scene, SceneError, invalid};
use crate::optics::{CalibratedCamera, CameraModel, LensModel, Looking, parse_camera, read_camera_file};

impl Scene {
    /// Whether the camera is a calibration file's (docs/design.md §10.1).
    pub fn is_calibrated(&self) -> bool {
        self.camera.calibration.is_some()
    }

    /// Reads `camera.calibration` (relative to `dir`, or the working
    /// directory), holds its model and its absolute path, and checks that
    /// the file's resolution is the scene's.
    pub(super) fn load_calibration(&mut self, dir: Option<&Path>) -> Result<(), SceneError> {
        let Some(given) = self.camera.calibration.clone() else { return Ok(()) };
        let path = match dir {
            Some(d) if Path::new(&given).is_relative() => d.join(&given),
            _ => Path::new(&given).to_path_buf(),
        };
        let path = std::fs::canonicalize(&path).or_else(|_| std::path::absolute(&path)).unwrap_or(path);
        let model = read_camera_file(&path)?;
        self.set_camera_model(model)
    }

    /// Makes `model` the scene's camera, as `camera.calibration` naming its
    /// file does (the file's intrinsics hold at the scene's `focal_mm`);
    /// its resolution must be the scene's. [`Scene::validate`] checks the rest.
    pub fn set_camera_model(&mut self, mut model: CameraModel) -> Result<(), SceneError> {
        let c = &self.camera;
        if (model.width, model.height) != (c.width_px, c.height_px) {
            return Err(invalid(
                "camera.width_px",
                format!("{}x{}", c.width_px, c.height_px),
                format!(
                    "the calibration file {} is for {}x{} px images; set camera.width_px and camera.height_px to its \
                     size (--size renders other sizes)",
                    model.path, model.width, model.height
                ),
            ));
        }
        model.focal_mm = c.focal_mm;
        self.camera.calibration = Some(model.path.clone());
        self.camera.model = Some(Arc::new(model));
        Ok(())
    }

    /// The shipped example of a calibrated camera
    /// (`assets/scenes/camera-opencv-fisheye.toml`), its file embedded.
    pub fn example_calibrated() -> Result<Scene, SceneError> {
        let text = include_str!("../../assets/scenes/camera-opencv-fisheye.toml");
        let mut scene = Scene::parse(text, "assets/scenes/camera-opencv-fisheye.toml")?;
        let file = "assets/cameras/opencv-fisheye.yaml";
        scene.set_camera_model(parse_camera(include_bytes!("../../assets/cameras/opencv-fisheye.yaml"), file)?)?;
        scene.validate()?;
        Ok(scene)
    }

    /// A calibrated camera's principal point (px, docs/design.md §3
    /// continuous coordinates) in an image `width` px wide; `None` for a
    /// mirror camera, whose principal point is the image centre.
    pub fn principal_point(&self, width: u32) -> Option<(f64, f64)> {
        Some(self.camera.model.as_ref()?.centre_at(width))
    }

    /// The image centre for polar features (px): the principal point.
    pub fn image_centre(&self) -> (f64, f64) {
        self.principal_point(self.camera.width_px).unwrap_or_else(|| self.sensor().centre())
    }

    /// The calibrated camera at focal length `focal` (mm, checked).
    pub fn calibrated_camera(&self, focal: f64) -> Result<CalibratedCamera, SceneError> {
        self.check_focal(focal)?;
        let c = &self.camera;
        let model = c.model.clone().ok_or_else(|| {
            invalid(
                "camera.calibration",
                c.calibration.as_deref().unwrap_or("(none)"),
                "no model loaded: load the scene with Scene::load or Scene::from_toml_in",
            )
        })?;
        Ok(CalibratedCamera::new(
            model,
            c.looking.unwrap_or_default(),
            c.camera_height_mm.unwrap_or(f64::NAN),
            c.fov_deg,
            focal,
            (c.width_px, c.height_px),
        ))
    }

    /// The checks of a calibrated camera's keys; a scene without one may
    /// not set them.
    pub(super) fn validate_calibration(&self) -> Result<(), SceneError> {
        let c = &self.camera;
        if !self.is_calibrated() {
            for (key, set) in [
                ("camera.looking", c.looking.is_some()),
                ("camera.fov_deg", c.fov_deg.is_some()),
                ("camera.camera_height_mm", c.camera_height_mm.is_some()),
            ] {
                if set {
                    return Err(invalid(key, "(set)", "a key of a calibrated camera (camera.calibration)"));
                }
            }
            return Ok(());
        }
        if self.mirror != MirrorConfig::default() {
            return Err(invalid(
                "mirror",
                "(set)",
                "a calibrated camera (camera.calibration) has no mirror: remove the [mirror] section",
            ));
        }
        if !c.lens.is_perspective() || c.telecentric_magnification_per_mm.is_some() {
            return Err(invalid("camera.lens", "telecentric", "a calibrated camera's lens is its file's model"));
        }
        let cam = self.calibrated_camera(c.focal_mm)?;
        let h = match c.camera_height_mm {
            Some(h) if h.is_finite() && h > self.robot.height_mm => h,
            Some(h) => {
                return Err(invalid(
                    "camera.camera_height_mm",
                    h,
                    format!(
                        "must be a finite height above the robot's body (robot.height_mm = {})",
                        self.robot.height_mm
                    ),
                ));
            }
            None => {
                return Err(invalid("camera.camera_height_mm", "(missing)", "a calibrated camera needs its height"));
            }
        };
        if h >= self.goal.height_mm {
            return Err(invalid(
                "camera.camera_height_mm",
                h,
                format!("the camera must see the goal from under its roof (goal.height_mm = {})", self.goal.height_mm),
            ));
        }
        if let Some(fov) = c.fov_deg.filter(|f| !(f.is_finite() && *f > 0.0 && *f <= 360.0)) {
            return Err(invalid("camera.fov_deg", fov, "must be in (0, 360] degrees"));
        }
        // --size keeps the calibration's shape: one scale for both axes.
        let m = &cam.model;
        let want_h = m.height as f64 * cam.k;
        if (want_h - c.height_px as f64).abs() > 1.0 {
            return Err(invalid(
                "camera.height_px",
                c.height_px,
                format!(
                    "the calibration is {}x{} px: at width {} px the height must be {:.0} px (one scale for both axes)",
                    m.width, m.height, c.width_px, want_h
                ),
            ));
        }
        self.check_unprojection(&cam)?;
        if c.looking == Some(Looking::Up) || c.fov_deg.is_some() {
            self.check_sees_floor(&cam)?;
        }
        Ok(())
    }

    /// Refuses a model whose unprojection folds within the image: along 72
    /// lines from the principal point to the image's edge, at the file's
    /// resolution and the scene's `focal_mm`, the angle from the optical
    /// axis must grow while rays exist and each pixel's ray must project
    /// back onto it (0.05 px); a ray after a pixel without one is a fold too.
    fn check_unprojection(&self, cam: &CalibratedCamera) -> Result<(), SceneError> {
        let m = &cam.model;
        let (pu, pv) = m.lens.principal_point();
        let (w, h) = (m.width as f64, m.height as f64);
        let fold = |u: f64, v: f64, why: &str| {
            invalid(
                "camera.calibration",
                &m.path,
                format!(
                    "the {} model's unprojection {why} at pixel ({u:.1}, {v:.1}) of the {}x{} image, inside it: check \
                     `{}` in the file",
                    m.name, m.width, m.height, m.shape_key
                ),
            )
        };
        for i in 0..72 {
            let a = i as f64 * std::f64::consts::TAU / 72.0;
            let (du, dv) = (a.cos(), a.sin());
            let mut last = -1.0;
            let mut gone = false;
            let mut t = 0.5;
            loop {
                let (u, v) = (pu + t * du, pv + t * dv);
                if u < -0.5 || v < -0.5 || u > w - 0.5 || v > h - 0.5 {
                    break;
                }
                match m.lens.unproject(u, v) {
                    // Past the field of view the line ends.
                    Some(q) if q.z < cam.cos_half_fov => break,
                    Some(q) => {
                        if gone {
                            return Err(fold(u, v, "has a ray again after pixels without one"));
                        }
                        let angle = q.z.clamp(-1.0, 1.0).acos();
                        if angle <= last {
                            return Err(fold(u, v, "turns back (the angle from the optical axis stops growing)"));
                        }
                        last = angle;
                        match m.lens.project(q) {
                            Some((bu, bv)) if (bu - u).hypot(bv - v) <= 0.05 => {}
                            _ => return Err(fold(u, v, "does not project back onto its pixel")),
                        }
                    }
                    // A Kannala–Brandt lens has rays out to where θ_d turns back.
                    None if matches!(m.lens, LensModel::KannalaBrandt { theta_max, .. } if theta_max < std::f64::consts::PI) =>
                    {
                        return Err(fold(u, v, "turns back (θ_d stops growing with θ)"));
                    }
                    None => gone = true,
                }
                t += 0.5;
            }
        }
        Ok(())
    }

    /// Refuses a camera that sees no floor (looking up within 180°).
    fn check_sees_floor(&self, cam: &CalibratedCamera) -> Result<(), SceneError> {
        let (w, h) = (cam.width, cam.height);
        let n = 48;
        let down = (0..=n).flat_map(|j| (0..=n).map(move |i| (i, j))).any(|(i, j)| {
            let (u, v) = (w as f64 * i as f64 / n as f64, h as f64 * j as f64 / n as f64);
            cam.camera_ray(u, v).is_some_and(|q| cam.camera_to_robot(q).z < -1e-3)
        });
        if down {
            return Ok(());
        }
        let key = if self.camera.fov_deg.is_some() { "camera.fov_deg" } else { "camera.looking" };
        Err(invalid(
            key,
            self.camera.fov_deg.map_or("up".into(), |f| f.to_string()),
            "the camera sees no floor (no pixel looks below the horizon): a camera looking up needs a field of view \
             past 180°",
        ))
    }
}
