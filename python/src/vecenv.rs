//! `VecEnv`: N environments stepped together for the Gymnasium classes
//! (`omni_keeper/env.py`), one simulation frame per step, next-step
//! autoreset; and the Rust-side reference rates of the speed benchmark.

use std::sync::Mutex;
use std::time::Instant;

use numpy::{PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2, PyReadwriteArray4};
use omni_keeper::env::{EnvError, ObsMode, Observation, VecEnv};
use omni_keeper::episode::{EpisodeRunner, Episodes, Next};
use omni_keeper::quantize::{ImageFeatures, Quantizer};
use omni_keeper::render::{FrameSpec, Renderer};
use omni_keeper::scene::{CameraOverrides, Scene, Spelling};
use omni_keeper::sim::{Action, Outcome, Step};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::{CoreError, detached, gpu, lock, scene_of};

/// Length of the `features` observation (see [`write_features`]).
pub const N_FEATURES: usize = 7;

/// The trial outcomes in the order of their codes in `info["outcome"]`.
const OUTCOMES: [Outcome; 5] = [Outcome::Running, Outcome::Blocked, Outcome::Goal, Outcome::Out, Outcome::Timeout];

/// What the agent observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Obs {
    /// The rendered frame, `(H, W, 3)` uint8.
    Image,
    /// [`N_FEATURES`] float32 numbers.
    Features,
    /// The docs/design.md §8 state index.
    State,
}

/// The features vector: ball seen (0/1), ball θ (rad), ball r (px), goal
/// seen, goal θ (rad), goal nearest r (px), focal length (mm); θ and r are 0
/// for an object not seen.
fn write_features(o: &Observation, out: &mut [f32]) {
    let (bv, bt, br) = o.features.ball.map_or((0.0, 0.0, 0.0), |b| (1.0, b.theta_rad, b.r_px));
    let (gv, gt, gr) = o.features.goal.map_or((0.0, 0.0, 0.0), |g| (1.0, g.theta_rad, g.r_px));
    for (d, v) in out.iter_mut().zip([bv, bt, br, gv, gt, gr, o.focal_mm]) {
        *d = v as f32;
    }
}

/// The scene of an environment: `scene` at `size` (px) and `spp`, as `train` makes it.
fn env_scene(base: Scene, size: (u32, u32), spp: u32) -> Result<Scene, CoreError> {
    Ok(base.with_camera(&CameraOverrides { size: Some(size), spp: Some(spp), noise: None, spelling: Spelling::Keyword }, None)?)
}

fn obs_mode(name: &str) -> PyResult<ObsMode> {
    name.parse::<ObsMode>().map_err(|e| {
        PyValueError::new_err(format!("features_from `{}`: expected one of {}", e.found, e.expected.join(", ")))
    })
}

/// The output arrays of one call, borrowed for the Rust work.
struct Out<'a> {
    obs: ObsOut<'a>,
    reward: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    outcome: &'a mut [u8],
    focal: &'a mut [f64],
}

enum ObsOut<'a> {
    Image(&'a mut [u8]),
    Features(&'a mut [f32]),
    State(&'a mut [i64]),
}

/// N environments. Shareable between Python threads: calls on one object
/// take turns (each waits, without the GIL, for the one before to end).
#[pyclass(name = "VecEnv", module = "omni_keeper._core", frozen)]
pub struct PyVecEnv {
    state: Mutex<EnvState>,
    obs: Obs,
    num_envs: usize,
    num_states: usize,
    /// The environments' scene (size and supersampling applied).
    scene: Scene,
}

/// What the calls of one [`PyVecEnv`] change, behind its lock.
struct EnvState {
    env: VecEnv,
    quantizer: Quantizer,
    rngs: Vec<StdRng>,
    /// Each environment's features of the previous frame (the change substates).
    prev: Vec<Option<ImageFeatures>>,
    /// Environments whose trial ended at the last step: reset at the next one.
    ended: Vec<bool>,
    /// For `render()` (made on first use).
    renderer: Option<Renderer>,
}

impl EnvState {
    /// Observes every environment (one dispatch) and writes the observations.
    fn observe_into(&mut self, out: &mut Out<'_>) -> Result<(), EnvError> {
        let obs: &[Observation] = match &mut out.obs {
            // The frames go straight from the GPU read-back into the array.
            ObsOut::Image(buf) => self.env.observe_rgb(buf)?,
            _ => self.env.observe()?,
        };
        for (i, o) in obs.iter().enumerate() {
            match &mut out.obs {
                ObsOut::Image(_) => {}
                ObsOut::Features(buf) => write_features(o, &mut buf[i * N_FEATURES..(i + 1) * N_FEATURES]),
                ObsOut::State(buf) => buf[i] = self.quantizer.quantize(&o.features, self.prev[i].as_ref()) as i64,
            }
            self.prev[i] = Some(o.features);
            out.focal[i] = o.focal_mm;
        }
        Ok(())
    }

    fn reset_env(&mut self, i: usize) -> Result<(), EnvError> {
        self.env.reset(i, &mut self.rngs[i])?;
        self.prev[i] = None;
        self.ended[i] = false;
        Ok(())
    }

    fn step_all(&mut self, actions: &[Action], out: &mut Out<'_>) -> Result<(), EnvError> {
        for (i, &a) in actions.iter().enumerate() {
            let (reward, outcome) = if self.ended[i] {
                // Next-step autoreset: this step starts the next trial and
                // ignores the action.
                self.reset_env(i)?;
                (0.0, Outcome::Running)
            } else {
                let s = self.env.step(i, a)?;
                self.ended[i] = s.outcome.is_terminal();
                (s.reward, s.outcome)
            };
            out.reward[i] = reward;
            out.terminated[i] = matches!(outcome, Outcome::Blocked | Outcome::Goal | Outcome::Out);
            out.truncated[i] = outcome == Outcome::Timeout;
            out.outcome[i] = OUTCOMES.iter().position(|&o| o == outcome).expect("every outcome listed") as u8;
        }
        self.observe_into(out)
    }
}

/// Mutable slices of the output arrays (all C-contiguous, made by `env.py`).
macro_rules! slices {
    ($($a:ident),*) => { $(let mut $a = $a; let $a = $a.as_slice_mut().map_err(|e| PyValueError::new_err(e.to_string()))?;)* };
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (scene, obs, features_from, attention, num_envs, size, spp))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene: Option<&Bound<'_, PyAny>>,
        obs: &str,
        features_from: &str,
        attention: bool,
        num_envs: usize,
        size: (u32, u32),
        spp: u32,
    ) -> PyResult<Self> {
        let obs = match obs {
            "image" => Obs::Image,
            "features" => Obs::Features,
            "state" => Obs::State,
            other => {
                return Err(PyValueError::new_err(format!("obs `{other}`: expected one of image, features, state")));
            }
        };
        let mode = obs_mode(features_from)?;
        if obs == Obs::Image && !mode.renders() {
            return Err(PyValueError::new_err(format!(
                "obs `image` renders frames: features_from must be image or image-cpu, not {features_from}"
            )));
        }
        let base = scene_of(py, scene)?;
        let ctx = if mode.renders() { Some(gpu(py)?) } else { None };
        detached(py, || {
            let scene = env_scene(base, size, spp)?;
            let env = VecEnv::new(ctx, &scene, mode, attention, num_envs)?;
            let quantizer = Quantizer::new(&scene.state, attention).map_err(EnvError::from)?;
            let num_states = quantizer.num_states();
            let state = EnvState {
                env,
                quantizer,
                rngs: (0..num_envs as u64).map(StdRng::seed_from_u64).collect(),
                prev: vec![None; num_envs],
                ended: vec![false; num_envs],
                renderer: None,
            };
            Ok::<_, CoreError>(Self { state: Mutex::new(state), obs, num_envs, num_states, scene })
        })
    }

    /// Starts a trial in every environment, environment `i` from a fresh RNG
    /// seeded `seeds[i]`, and writes the first observations.
    #[allow(clippy::too_many_arguments)]
    fn reset(
        &self,
        py: Python<'_>,
        seeds: Vec<u64>,
        obs_out: &Bound<'_, PyAny>,
        focal_out: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let n = self.num_envs;
        if seeds.len() != n {
            return Err(PyValueError::new_err(format!("{} seeds for {n} environments", seeds.len())));
        }
        let (mut r, mut t, mut u, mut o) = (vec![0.0; n], vec![false; n], vec![false; n], vec![0u8; n]);
        let mut obs_guard = ObsGuard::new(self.obs, obs_out)?;
        let focal = focal_out;
        slices!(focal);
        let mut out = Out {
            obs: obs_guard.slice()?,
            reward: &mut r,
            terminated: &mut t,
            truncated: &mut u,
            outcome: &mut o,
            focal,
        };
        detached(py, || {
            let mut state = lock(&self.state);
            for (i, s) in seeds.iter().enumerate() {
                state.rngs[i] = StdRng::seed_from_u64(*s);
                state.reset_env(i)?;
            }
            state.observe_into(&mut out)
        })
    }

    /// One simulation frame of every environment with `actions` (N indices
    /// below 9), then one observation of all; writes every output array.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        py: Python<'_>,
        actions: PyReadonlyArray1<'_, i64>,
        obs_out: &Bound<'_, PyAny>,
        reward: PyReadwriteArray1<'_, f64>,
        terminated: PyReadwriteArray1<'_, bool>,
        truncated: PyReadwriteArray1<'_, bool>,
        outcome: PyReadwriteArray1<'_, u8>,
        focal: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let actions = actions.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if actions.len() != self.num_envs {
            return Err(PyValueError::new_err(format!("{} actions for {} environments", actions.len(), self.num_envs)));
        }
        let actions: Vec<Action> = actions
            .iter()
            .map(|&a| {
                usize::try_from(a).ok().and_then(Action::from_index).ok_or_else(|| {
                    PyValueError::new_err(format!("action {a} outside 0..={}", omni_keeper::learn::N_ACTIONS - 1))
                })
            })
            .collect::<PyResult<_>>()?;
        let mut obs_guard = ObsGuard::new(self.obs, obs_out)?;
        slices!(reward, terminated, truncated, outcome, focal);
        let mut out = Out { obs: obs_guard.slice()?, reward, terminated, truncated, outcome, focal };
        detached(py, || lock(&self.state).step_all(&actions, &mut out))
    }

    /// The current frame of every environment, `(N, H, W, 3)`, as last observed.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        use numpy::IntoPyArray;
        let ctx = gpu(py)?;
        let scene = &self.scene;
        let (w, h) = (scene.camera.width_px as usize, scene.camera.height_px as usize);
        let (n, data) = detached(py, || {
            let mut state = lock(&self.state);
            let specs: Vec<FrameSpec> = state.env.last_frames().to_vec();
            if specs.is_empty() {
                return Err(CoreError::BadValue("render() before reset(): nothing observed yet".into()));
            }
            if state.renderer.is_none() {
                state.renderer = Some(Renderer::new(ctx, scene)?);
            }
            let frames = state.renderer.as_mut().expect("made above").render(&specs)?;
            Ok((specs.len(), frames.iter().flat_map(|f| f.rgb.as_raw().iter().copied()).collect::<Vec<u8>>()))
        })?;
        let a = numpy::ndarray::Array4::from_shape_vec((n, h, w, 3), data).expect("sizes match");
        Ok(a.into_pyarray(py).into_any())
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Number of quantized states (the `state` observation's range).
    #[getter]
    fn num_states(&self) -> usize {
        self.num_states
    }

    /// `(width, height)` of the frames (px).
    #[getter]
    fn size(&self) -> (u32, u32) {
        let c = &self.scene.camera;
        (c.width_px, c.height_px)
    }

    /// Zoom range `(min, max)` (mm).
    #[getter]
    fn zoom_range_mm(&self) -> (f64, f64) {
        let c = &self.scene.camera;
        (c.zoom_min_mm, c.zoom_max_mm)
    }

    /// Ground truth of environment `i`: robot `(x mm, y mm, heading rad)`,
    /// ball `(x, y)` mm, ball velocity (mm/s), steps into the trial.
    fn world(&self, i: usize) -> PyResult<((f64, f64, f64), (f64, f64), (f64, f64), u32)> {
        if i >= self.num_envs {
            return Err(PyValueError::new_err(format!("environment {i} of {}", self.num_envs)));
        }
        let w = lock(&self.state).env.world(i).clone();
        Ok((
            (w.robot.x, w.robot.y, w.robot.heading),
            (w.ball.x, w.ball.y),
            (w.ball_velocity.x, w.ball_velocity.y),
            w.steps,
        ))
    }

    /// The names of the outcome codes of `info["outcome"]`.
    #[staticmethod]
    fn outcome_names() -> Vec<&'static str> {
        OUTCOMES.iter().map(|o| o.name()).collect()
    }

    /// Length of the `features` observation.
    #[classattr]
    fn n_features() -> usize {
        N_FEATURES
    }
}

/// The borrowed observation array of the kind `obs` needs.
enum ObsGuard<'py> {
    Image(PyReadwriteArray4<'py, u8>),
    Features(PyReadwriteArray2<'py, f32>),
    State(PyReadwriteArray1<'py, i64>),
}

impl<'py> ObsGuard<'py> {
    fn new(obs: Obs, a: &Bound<'py, PyAny>) -> PyResult<Self> {
        Ok(match obs {
            Obs::Image => Self::Image(a.extract()?),
            Obs::Features => Self::Features(a.extract()?),
            Obs::State => Self::State(a.extract()?),
        })
    }

    fn slice(&mut self) -> PyResult<ObsOut<'_>> {
        let e = |e: numpy::AsSliceError| PyValueError::new_err(e.to_string());
        Ok(match self {
            Self::Image(a) => ObsOut::Image(a.as_slice_mut().map_err(e)?),
            Self::Features(a) => ObsOut::Features(a.as_slice_mut().map_err(e)?),
            Self::State(a) => ObsOut::State(a.as_slice_mut().map_err(e)?),
        })
    }
}

/// Random actions, a new trial after each one ends: the work of a Python
/// loop over `VecEnv.step`, with the library's one episode loop.
struct RandomPlay {
    rng: StdRng,
}

impl Episodes for RandomPlay {
    type Error = EnvError;

    fn act(&mut self, _: &VecEnv, _: usize, _: &omni_keeper::learn::Percept) -> usize {
        self.rng.random_range(0..omni_keeper::learn::N_ACTIONS)
    }

    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, EnvError> {
        if step.outcome.is_terminal() {
            env.reset(i, &mut self.rng)?;
        }
        Ok(Next::Continue)
    }
}

/// Median over `repeats` (after one warm-up) of units per second.
fn median_rate(repeats: usize, mut work: impl FnMut() -> Result<u64, CoreError>) -> Result<f64, CoreError> {
    work()?;
    let mut v: Vec<f64> = Vec::new();
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let n = work()?;
        v.push(n as f64 / t.elapsed().as_secs_f64());
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Ok(v[v.len() / 2])
}

/// Rust-side environment steps/s (median of `repeats`): `frames` rounds of
/// the library's episode loop over `num_envs` environments, random actions.
#[pyfunction]
#[pyo3(signature = (scene, features_from, attention, num_envs, size, spp, frames, repeats))]
#[allow(clippy::too_many_arguments)]
pub fn rust_env_rate(
    py: Python<'_>,
    scene: Option<&Bound<'_, PyAny>>,
    features_from: &str,
    attention: bool,
    num_envs: usize,
    size: (u32, u32),
    spp: u32,
    frames: usize,
    repeats: usize,
) -> PyResult<f64> {
    let mode = obs_mode(features_from)?;
    let base = scene_of(py, scene)?;
    let ctx = if mode.renders() { Some(gpu(py)?) } else { None };
    detached(py, || {
        let scene = env_scene(base, size, spp)?;
        let mut env = VecEnv::new(ctx, &scene, mode, attention, num_envs)?;
        let mut hooks = RandomPlay { rng: StdRng::seed_from_u64(7) };
        for i in 0..num_envs {
            env.reset(i, &mut hooks.rng)?;
        }
        let mut runner = EpisodeRunner::new(&env).map_err(EnvError::from)?;
        median_rate(repeats, || {
            for _ in 0..frames {
                runner.round(&mut env, &mut hooks)?;
            }
            Ok((frames * num_envs) as u64)
        })
    })
}

/// Rust-side frames/s of rendering a batch of `num_envs` frames and reading
/// every frame back (median of `repeats`, `frames` batches each).
#[pyfunction]
#[pyo3(signature = (scene, num_envs, size, spp, frames, repeats))]
pub fn rust_readback_rate(
    py: Python<'_>,
    scene: Option<&Bound<'_, PyAny>>,
    num_envs: usize,
    size: (u32, u32),
    spp: u32,
    frames: usize,
    repeats: usize,
) -> PyResult<f64> {
    let base = scene_of(py, scene)?;
    let ctx = gpu(py)?;
    detached(py, || {
        let scene = env_scene(base, size, spp)?;
        let field = omni_keeper::sim::Field::new(&scene).map_err(EnvError::from)?;
        let mut rng = StdRng::seed_from_u64(7);
        let specs = (0..num_envs)
            .map(|k| {
                let w = field.reset(&mut rng)?;
                Ok(FrameSpec {
                    pose: w.robot,
                    ball: [w.ball.x, w.ball.y],
                    focal_mm: scene.camera.focal_mm,
                    noise_seed: k as u32,
                })
            })
            .collect::<Result<Vec<_>, omni_keeper::sim::SimError>>()
            .map_err(EnvError::from)?;
        let mut r = Renderer::new(ctx, &scene)?;
        median_rate(repeats, || {
            for _ in 0..frames {
                r.render(&specs)?;
            }
            Ok((frames * num_envs) as u64)
        })
    })
}

/// The crate's short name of action `i` (`L fwd, R back` …).
#[pyfunction]
pub fn action_name(i: usize) -> String {
    Action::name_of(i)
}
