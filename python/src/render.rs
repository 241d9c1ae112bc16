//! `Renderer` (single frames and batches, exactly `omnikeeper render`'s
//! pixels) and `perceive` (exactly `omnikeeper perceive --json`).

use std::sync::Mutex;

use numpy::ndarray::{Array3, Array4};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use omni_keeper::goal_fit::perceive_image;
use omni_keeper::labels::frame_labels;
use omni_keeper::perception::ImageView;
use omni_keeper::render::{FrameSpec, RenderedFrame, Renderer};
use omni_keeper::scene::{CameraOverrides, Scene, Spelling};
use pyo3::prelude::*;

use crate::{CoreError, detached, gpu, lock, scene_of};

/// The renderer on one scene at one image size and supersampling.
/// Shareable between Python threads: calls on one object take turns (each
/// waits, without the GIL, for the one before to end).
#[pyclass(name = "Renderer", module = "omni_keeper._core", frozen)]
pub struct PyRenderer {
    /// The scene with the size and supersampling applied.
    scene: Scene,
    renderer: Mutex<Renderer>,
}

/// Frames as `(B, H, W, 3)` RGB and `(B, H, W)` ids, copied out of the library's frames.
fn stack(frames: &[RenderedFrame], ids: bool) -> (Array4<u8>, Option<Array3<u8>>) {
    let (w, h) = frames[0].rgb.dimensions();
    let (w, h) = (w as usize, h as usize);
    let mut rgb = Vec::with_capacity(frames.len() * w * h * 3);
    for f in frames {
        rgb.extend_from_slice(f.rgb.as_raw());
    }
    let rgb = Array4::from_shape_vec((frames.len(), h, w, 3), rgb).expect("sizes match");
    let ids = ids.then(|| {
        let mut v = Vec::with_capacity(frames.len() * w * h);
        for f in frames {
            v.extend_from_slice(f.ids.as_raw());
        }
        Array3::from_shape_vec((frames.len(), h, w), v).expect("sizes match")
    });
    (rgb, ids)
}

impl PyRenderer {
    /// The scene of one call: the renderer's with its noise σ overridden,
    /// and the start focal length `focal` (mm, checked) when given.
    fn call_scene(&self, focal: Option<f64>, noise: Option<f64>) -> Result<Scene, CoreError> {
        let camera = CameraOverrides { size: None, spp: None, noise, spelling: Spelling::Keyword };
        Ok(self.scene.clone().with_camera(&camera, focal)?)
    }

    /// Renders `specs` of `scene` in one dispatch, with the labels (JSON)
    /// when asked.
    fn draw(
        &self,
        scene: &Scene,
        specs: &[FrameSpec],
        labels: bool,
    ) -> Result<(Vec<RenderedFrame>, Vec<String>), CoreError> {
        let frames = {
            let mut renderer = lock(&self.renderer);
            if scene.camera.noise_sigma != renderer.scene().camera.noise_sigma {
                renderer.set_scene(scene)?;
            }
            renderer.render(specs)?
        };
        let mut json = Vec::new();
        if labels {
            for s in specs {
                let l = frame_labels(scene, &s.pose, s.ball, s.focal_mm)?;
                json.push(serde_json::to_string(&l).expect("labels serialise"));
            }
        }
        Ok((frames, json))
    }
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (scene=None, size=(640, 480), spp=2))]
    fn new(py: Python<'_>, scene: Option<&Bound<'_, PyAny>>, size: (u32, u32), spp: u32) -> PyResult<Self> {
        let base = scene_of(py, scene)?;
        let ctx = gpu(py)?;
        detached(py, || {
            let camera = CameraOverrides { size: Some(size), spp: Some(spp), noise: None, spelling: Spelling::Keyword };
            let scene = base.with_camera(&camera, None)?;
            let renderer = Renderer::new(ctx, &scene)?;
            Ok::<_, CoreError>(Self { scene, renderer: Mutex::new(renderer) })
        })
    }

    /// One frame: `robot` `(x mm, y mm, heading deg)`, `ball` `(x, y)` mm.
    /// Returns `(rgb (H, W, 3), ids (H, W) or None, labels JSON or None)`.
    #[pyo3(signature = (robot, ball, focal_mm, noise, seed, ids, labels))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        robot: (f64, f64, f64),
        ball: (f64, f64),
        focal_mm: Option<f64>,
        noise: Option<f64>,
        seed: u32,
        ids: bool,
        labels: bool,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>, Option<String>)> {
        let (frames, mut json) = detached(py, || {
            let scene = self.call_scene(focal_mm, noise)?;
            // Degrees to radians as the CLI's `--robot` parser does.
            let spec = FrameSpec::checked(&scene, (robot.0, robot.1, robot.2.to_radians()), [ball.0, ball.1], seed)?;
            self.draw(&scene, &[spec], labels)
        })?;
        let (rgb, id) = stack(&frames, ids);
        let rgb = rgb.index_axis_move(numpy::ndarray::Axis(0), 0);
        let id = id.map(|a| a.index_axis_move(numpy::ndarray::Axis(0), 0).into_pyarray(py).into_any());
        Ok((rgb.into_pyarray(py).into_any(), id, json.pop()))
    }

    /// A batch in one dispatch: `robots` `(B, 3)` (x mm, y mm, heading deg),
    /// `balls` `(B, 2)` mm, `focal_mm` and `seeds` `(B,)`. Returns
    /// `(rgb (B, H, W, 3), ids (B, H, W) or None, labels JSON list or None)`.
    #[pyo3(signature = (robots, balls, focal_mm, seeds, noise, ids, labels))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn render_batch<'py>(
        &self,
        py: Python<'py>,
        robots: PyReadonlyArray2<'py, f64>,
        balls: PyReadonlyArray2<'py, f64>,
        focal_mm: PyReadonlyArray1<'py, f64>,
        seeds: PyReadonlyArray1<'py, u32>,
        noise: Option<f64>,
        ids: bool,
        labels: bool,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>, Option<Vec<String>>)> {
        let (robots, balls, focal, seeds) =
            (robots.as_array(), balls.as_array(), focal_mm.as_array(), seeds.as_array());
        let (robots, balls, focal, seeds) = (robots.view(), balls.view(), focal.view(), seeds.view());
        let (frames, json) = detached(py, || {
            let scene = self.call_scene(None, noise)?;
            let mut specs = Vec::with_capacity(robots.nrows());
            for k in 0..robots.nrows() {
                let r = (robots[[k, 0]], robots[[k, 1]], robots[[k, 2]].to_radians());
                let mut s = FrameSpec::checked(&scene, r, [balls[[k, 0]], balls[[k, 1]]], seeds[k])?;
                scene.check_focal(focal[k])?;
                s.focal_mm = focal[k];
                specs.push(s);
            }
            self.draw(&scene, &specs, labels)
        })?;
        let (rgb, id) = stack(&frames, ids);
        Ok((rgb.into_pyarray(py).into_any(), id.map(|a| a.into_pyarray(py).into_any()), labels.then_some(json)))
    }

    /// `(width, height)` of the frames (px).
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.scene.camera.width_px, self.scene.camera.height_px)
    }

    /// The renderer's scene (size and supersampling applied).
    #[getter]
    fn scene(&self) -> crate::PyScene {
        crate::PyScene { inner: self.scene.clone() }
    }
}

/// `omnikeeper perceive --json` on an `(H, W, 3 or 4)` uint8 array
/// (C-contiguous): the JSON text.
#[pyfunction]
#[pyo3(signature = (image, scene, centre, focal_mm))]
pub fn perceive(
    py: Python<'_>,
    image: PyReadonlyArray3<'_, u8>,
    scene: Option<&Bound<'_, PyAny>>,
    centre: Option<(f64, f64)>,
    focal_mm: Option<f64>,
) -> PyResult<String> {
    let scene = scene_of(py, scene)?;
    let shape = image.shape().to_vec();
    let data = image.as_slice().map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    detached(py, || {
        let (h, w, c) = (shape[0], shape[1], shape[2]);
        let too_big = |n: usize| {
            u32::try_from(n)
                .map_err(|_| CoreError::BadValue(format!("image is {w}×{h} px; at most 4294967295 px a side")))
        };
        let view = ImageView::new(data, too_big(w)?, too_big(h)?, c).map_err(CoreError::from)?;
        let p = perceive_image(&scene, view, centre, focal_mm, None)?;
        Ok::<_, CoreError>(serde_json::to_string(&p).expect("features serialise"))
    })
}

/// The adapter in use: `{name, backend, device_type, driver}`.
#[pyfunction]
pub fn adapter(py: Python<'_>) -> PyResult<(String, String, String, String)> {
    let s = gpu(py)?.summary();
    Ok((s.name, s.backend, s.device_type, s.driver))
}

/// An image file (PNG, JPEG, GIF, BMP, TIFF, WebP) as `(H, W, 3)` uint8, decoded as `perceive` does.
#[pyfunction]
pub fn load_image<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = detached(py, || omni_keeper::perception::load_image(&path))?;
    let (w, h) = img.dimensions();
    let a = Array3::from_shape_vec((h as usize, w as usize, 3), img.into_raw()).expect("sizes match");
    Ok(a.into_pyarray(py).into_any())
}
