//! `omni_keeper._core`: the Rust library behind the `omni_keeper` Python
//! package. Thin wrappers only: every computation is the library's.
//!
//! Conventions of every function here:
//! - the GIL is released while Rust works ([`detached`]);
//! - a library error becomes `ValueError` (`FileNotFoundError` when its cause
//!   is a missing file) with the CLI's one-line message
//!   ([`omni_keeper::error_line`]); a panic becomes `RuntimeError`, so
//!   none reaches Python;
//! - array shapes and dtypes are checked by the pure-Python layer
//!   (`omni_keeper/_api.py`), which hands over C-contiguous arrays.

use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::OnceLock;

use omni_keeper::error_line;
use omni_keeper::gpu::GpuContext;
use omni_keeper::scene::Scene;
use omni_keeper::scene::load_scene;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;

mod render;
mod train;
mod vecenv;

/// The library errors the bindings pass on; each prints as the CLI prints it.
#[derive(Debug, thiserror::Error)]
pub(crate) enum CoreError {
    #[error(transparent)]
    Scene(#[from] omni_keeper::scene::SceneError),
    #[error(transparent)]
    Render(#[from] omni_keeper::render::RenderError),
    #[error(transparent)]
    Perception(#[from] omni_keeper::perception::PerceptionError),
    #[error(transparent)]
    GoalFit(#[from] omni_keeper::goal_fit::GoalFitError),
    #[error(transparent)]
    Env(#[from] omni_keeper::env::EnvError),
    #[error(transparent)]
    Train(#[from] omni_keeper::train::TrainError),
    /// A value the library cannot take.
    #[error("{0}")]
    BadValue(String),
}

/// A library error as the Python exception the CLI's message goes with.
fn py_err(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let line = error_line(e);
    let mut cause = Some(e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>()
            && io.kind() == std::io::ErrorKind::NotFound
        {
            return PyFileNotFoundError::new_err(line);
        }
        cause = c.source();
    }
    PyValueError::new_err(line)
}

/// Runs `f` without the GIL; its error becomes a Python exception and a
/// panic a `RuntimeError` (never a Python-visible panic).
fn detached<T, E, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: FnOnce() -> Result<T, E> + Send,
    T: Send,
    E: std::error::Error + Send + 'static,
{
    match py.detach(|| std::panic::catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(py_err(&e)),
        Err(panic) => Err(internal_error(&*panic)),
    }
}

/// The state behind an object's lock. A call that panicked (reported as a
/// `RuntimeError`) leaves it as it was at the panic; the next call goes on.
fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A caught panic as the `RuntimeError` Python sees.
fn internal_error(panic: &(dyn std::any::Any + Send)) -> PyErr {
    let msg = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("(no message)");
    PyRuntimeError::new_err(format!("omni-keeper internal error (a bug, please report it): {msg}"))
}

/// The process's one GPU context, made on first use.
fn gpu(py: Python<'_>) -> PyResult<&'static GpuContext> {
    static CTX: OnceLock<Result<GpuContext, String>> = OnceLock::new();
    let ctx = py.detach(|| CTX.get_or_init(|| GpuContext::new().map_err(|e| error_line(&e))));
    ctx.as_ref().map_err(|e| PyRuntimeError::new_err(e.clone()))
}

/// A scene (every setting of docs/design.md §1–§9, one TOML file).
#[pyclass(name = "Scene", module = "omni_keeper._core", frozen, from_py_object)]
#[derive(Clone)]
struct PyScene {
    inner: Scene,
}

#[pymethods]
impl PyScene {
    /// The scene file at `path` (TOML), or the built-in default scene.
    #[new]
    #[pyo3(signature = (path=None))]
    fn new(py: Python<'_>, path: Option<PathBuf>) -> PyResult<Self> {
        let inner = detached(py, || load_scene(path.as_deref()))?;
        Ok(Self { inner })
    }

    /// A scene from TOML text; `name` is what error messages call it.
    #[staticmethod]
    #[pyo3(signature = (text, name="scene text"))]
    fn from_toml(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        let inner = detached(py, || Scene::from_toml(text, name))?;
        Ok(Self { inner })
    }

    /// The same scene at another image size (px); the sensor keeps its
    /// physical size and the pixel-valued settings scale with the width.
    fn resized(&self, py: Python<'_>, width: u32, height: u32) -> PyResult<Self> {
        let inner = detached(py, || self.inner.resized(width, height))?;
        Ok(Self { inner })
    }

    /// Image width (px).
    #[getter]
    fn width(&self) -> u32 {
        self.inner.camera.width_px
    }

    /// Image height (px).
    #[getter]
    fn height(&self) -> u32 {
        self.inner.camera.height_px
    }

    /// Start focal length (mm).
    #[getter]
    fn focal_mm(&self) -> f64 {
        self.inner.camera.focal_mm
    }

    /// Zoom range `(min, max)` (mm).
    #[getter]
    fn zoom_range_mm(&self) -> (f64, f64) {
        (self.inner.camera.zoom_min_mm, self.inner.camera.zoom_max_mm)
    }

    /// Supersamples per pixel along each axis.
    #[getter]
    fn supersampling(&self) -> u32 {
        self.inner.camera.supersampling
    }

    /// Simulation time step (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.sim.dt_s
    }

    /// Number of quantized states (docs/design.md §8) with or without attention control.
    fn num_states(&self, attention: bool) -> usize {
        self.inner.state.num_states(attention)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner.camera;
        format!(
            "Scene({}x{} px, {}x{} spp, f = {} mm)",
            c.width_px, c.height_px, c.supersampling, c.supersampling, c.focal_mm
        )
    }
}

/// `None` (the built-in default scene), a path to a scene TOML, or a `Scene`.
fn scene_of(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Scene> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return detached(py, || load_scene(None));
    };
    if let Ok(s) = o.cast::<PyScene>() {
        return Ok(s.get().inner.clone());
    }
    match o.extract::<PathBuf>() {
        Ok(p) => detached(py, || load_scene(Some(&p))),
        Err(_) => Err(PyTypeError::new_err(format!(
            "scene must be None, a path to a scene TOML or an omni_keeper.Scene, not {}",
            o.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string())
        ))),
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_class::<render::PyRenderer>()?;
    m.add_class::<vecenv::PyVecEnv>()?;
    m.add_function(wrap_pyfunction!(render::perceive, m)?)?;
    m.add_function(wrap_pyfunction!(render::adapter, m)?)?;
    m.add_function(wrap_pyfunction!(render::load_image, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_function(wrap_pyfunction!(train::train_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(train::line_chart, m)?)?;
    m.add_function(wrap_pyfunction!(train::eval_starts, m)?)?;
    m.add_function(wrap_pyfunction!(train::wilson, m)?)?;
    m.add_function(wrap_pyfunction!(vecenv::rust_env_rate, m)?)?;
    m.add_function(wrap_pyfunction!(vecenv::action_name, m)?)?;
    m.add_function(wrap_pyfunction!(vecenv::rust_readback_rate, m)?)?;
    m.add("N_ACTIONS", omni_keeper::learn::N_ACTIONS)?;
    Ok(())
}
