//! The environment: field simulation plus the camera, in the spirit of
//! Gymnasium (`reset`, `step`), batched.
//!
//! [`VecEnv`] steps `B` environments together. Each frame it renders all `B`
//! omni images in one GPU dispatch and reads back only a few numbers per
//! environment (the colour-blob moments, [`crate::render::BlobMoments`]),
//! turns them into [`ImageFeatures`] and, with attention control on, feeds the
//! ball radius to each environment's [`Zoom`], which sets the focal length
//! of that environment's next frame (one frame of delay).
//!
//! Observation modes ([`ObsMode`]):
//! - `image`: render → GPU colour moments (the fast path);
//! - `image-cpu`: render → read frames back → CPU segmenter with the scene's
//!   `[perception]` settings (the reference; its outline refinement, on by
//!   default, is one thing the GPU pass does not do);
//! - `oracle`: features from the closed-form image regions, no rendering
//!   ([`crate::oracle::Oracle`]); for a camera that eq. 1 does not describe
//!   (docs/design.md §10), from the ray-traced masks, as `oracle-mask`
//!   (the same features, slower);
//! - `oracle-mask`: the same features from ray-traced analytic pixel masks
//!   (the oracle's reference, much slower).

use nalgebra::Vector2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, image_polar};
use crate::gpu::GpuContext;
use crate::oracle::{Oracle, OracleError, mask_features};
use crate::perception::{Features, PerceptionError, Segmenter};
use crate::quantize::{GoalPolar, ImageFeatures, Polar, QuantizeError};
use crate::render::{BlobMoments, FrameSpec, RenderError, RenderedFrame, Renderer};
use crate::scene::Scene;
use crate::servo::{Attention, ServoMode, Zoom};
use crate::sim::{Action, Field, SimError, Step, World};

/// Where the features come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObsMode {
    /// Rendered frames, features by the GPU colour-moment pass.
    Image,
    /// Rendered frames read back and segmented on the CPU (reference, slower).
    ImageCpu,
    /// Closed-form image features of the ball and goal (no rendering).
    Oracle,
    /// Ray-traced analytic pixel masks (the oracle's reference, slow).
    OracleMask,
}

impl ObsMode {
    /// Whether this mode renders frames (and so needs a GPU context).
    pub fn renders(self) -> bool {
        matches!(self, ObsMode::Image | ObsMode::ImageCpu)
    }

    /// Every mode, in the order `--help` lists them.
    pub const ALL: [ObsMode; 4] = [ObsMode::Image, ObsMode::ImageCpu, ObsMode::Oracle, ObsMode::OracleMask];

    /// `image`, `image-cpu`, `oracle` or `oracle-mask`: the serialised and
    /// command-line name.
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Image => "image",
            ObsMode::ImageCpu => "image-cpu",
            ObsMode::Oracle => "oracle",
            ObsMode::OracleMask => "oracle-mask",
        }
    }
}

crate::names::named_setting!(ObsMode, "obs");

/// What can go wrong in the environment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EnvError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Quantize(#[from] QuantizeError),
    #[error(transparent)]
    Oracle(#[from] OracleError),
    /// Image modes need a GPU context.
    #[error("observation mode `{0}` renders frames and needs a GPU adapter")]
    NeedsGpu(ObsMode),
    /// A batch of zero environments.
    #[error("a VecEnv needs at least one environment")]
    Empty,
    /// A saved state is for another number of environments or servos.
    #[error("saved environment state has {} environments and {} servos, expected {} and {}", found.0, found.1, expected.0, expected.1)]
    StateShape { expected: (usize, usize), found: (usize, usize) },
}

/// What the agent sees of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    /// Ball and goal in the image.
    pub features: ImageFeatures,
    /// Focal length the frame was rendered with (mm).
    pub focal_mm: f64,
}

/// Image features from the GPU colour moments: ball at the red centroid,
/// goal direction at the blue centroid, goal distance the smallest blue radius.
/// An object is seen when it covers at least `min_area_px` pixels.
pub fn features_from_moments(m: &BlobMoments, centre: (f64, f64), min_area_px: u32) -> ImageFeatures {
    let polar = |(u, v): (f64, f64)| image_polar(u - centre.0, v - centre.1);
    let min = min_area_px.max(1);
    ImageFeatures {
        ball: (m.red_count >= min).then(|| {
            let (r_px, theta_rad) = polar(m.red_centroid);
            Polar { r_px, theta_rad }
        }),
        goal: (m.blue_count >= min).then(|| {
            let (_, theta_rad) = polar(m.blue_centroid);
            GoalPolar { r_px: m.blue_min_radius, theta_rad }
        }),
    }
}

/// The observations of frames `specs` from their GPU moments.
fn observe_moments(
    obs: &mut [Observation],
    specs: &[FrameSpec],
    moments: &[BlobMoments],
    centre: (f64, f64),
    min_area_px: u32,
) {
    for ((o, s), m) in obs.iter_mut().zip(specs).zip(moments) {
        *o = Observation { features: features_from_moments(m, centre, min_area_px), focal_mm: s.focal_mm };
    }
}

/// Image features from the CPU segmenter's output (same measures).
pub fn features_from_segmenter(f: &Features) -> ImageFeatures {
    ImageFeatures {
        ball: f.ball.visible.then_some(Polar { r_px: f.ball.r_px, theta_rad: f.ball.theta_rad }),
        goal: f.goal.blob.visible.then_some(GoalPolar { r_px: f.goal.min_r_px, theta_rad: f.goal.blob.theta_rad }),
    }
}

/// `B` environments stepping together.
pub struct VecEnv {
    scene: Scene,
    field: Field,
    mode: ObsMode,
    attention: Attention,
    worlds: Vec<World>,
    /// The focal length of each environment's next frame.
    zooms: Vec<Zoom>,
    renderer: Option<Renderer>,
    segmenter: Option<Segmenter>,
    oracle: Option<Oracle>,
    specs: Vec<FrameSpec>,
    /// `image-cpu` mode's frames, rendered into again each step.
    frames: Vec<RenderedFrame>,
    obs: Vec<Observation>,
    frames_rendered: u64,
}

impl VecEnv {
    /// `n` environments on `scene`. Image modes need `ctx`.
    pub fn new(
        ctx: Option<&GpuContext>,
        scene: &Scene,
        mode: ObsMode,
        attention: impl Into<Attention>,
        n: usize,
    ) -> Result<Self, EnvError> {
        let attention = attention.into();
        if n == 0 {
            return Err(EnvError::Empty);
        }
        let field = Field::new(scene)?;
        let renderer =
            if mode.renders() { Some(Renderer::new(ctx.ok_or(EnvError::NeedsGpu(mode))?, scene)?) } else { None };
        // The closed form exists for eq. 1's camera only; the masks equal it.
        let oracle = (mode == ObsMode::Oracle && scene.is_eq1()).then(|| Oracle::new(scene)).transpose()?;
        let segmenter = match mode {
            ObsMode::ImageCpu => Some(Segmenter::new(&scene.perception)?),
            _ => None,
        };
        let zooms = vec![Zoom::new(scene, attention)?; n];
        // Placeholder worlds until each environment is reset.
        let world = field.place(
            Pose::new(0.0, scene.field.length_mm / 2.0, 0.0),
            Vector2::new(0.0, scene.field.length_mm / 4.0),
            Vector2::zeros(),
        )?;
        Ok(Self {
            scene: scene.clone(),
            field,
            mode,
            attention,
            worlds: vec![world; n],
            zooms,
            renderer,
            segmenter,
            oracle,
            specs: Vec::with_capacity(n),
            frames: Vec::new(),
            obs: vec![Observation::default(); n],
            frames_rendered: 0,
        })
    }

    pub fn len(&self) -> usize {
        self.worlds.len()
    }

    pub fn is_empty(&self) -> bool {
        self.worlds.is_empty()
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn field(&self) -> &Field {
        &self.field
    }

    pub fn mode(&self) -> ObsMode {
        self.mode
    }

    pub fn attention(&self) -> bool {
        self.attention.is_on()
    }

    /// Ground truth of environment `i`.
    pub fn world(&self, i: usize) -> &World {
        &self.worlds[i]
    }

    /// Focal length (mm) environment `i` renders its next frame with.
    pub fn focal(&self, i: usize) -> f64 {
        self.zooms[i].focal()
    }

    /// Back to the start focal length (attention on; off it never moves).
    fn reset_zoom(&mut self, i: usize) {
        self.zooms[i].reset(self.scene.camera.focal_mm);
    }

    /// Starts a new trial in environment `i` from the docs/design.md §7 distribution;
    /// the zoom returns to the scene's start focal length.
    pub fn reset<R: Rng + ?Sized>(&mut self, i: usize, rng: &mut R) -> Result<(), EnvError> {
        self.worlds[i] = self.field.reset(rng)?;
        self.reset_zoom(i);
        Ok(())
    }

    /// Starts environment `i` from a given world.
    pub fn set_world(&mut self, i: usize, world: World) {
        self.worlds[i] = world;
        self.reset_zoom(i);
    }

    /// The frames the last [`VecEnv::observe`] rendered (or, in oracle
    /// mode, computed the features of), one per environment.
    pub fn last_frames(&self) -> &[FrameSpec] {
        &self.specs
    }

    /// Renders (or projects) the current frame of every environment and
    /// returns the observations; with attention on, each servo then sets the
    /// focal length of its environment's next frame.
    pub fn observe(&mut self) -> Result<&[Observation], EnvError> {
        self.next_specs();
        let centre = self.scene.image_centre();
        match self.mode {
            ObsMode::Oracle | ObsMode::OracleMask => {
                for (o, s) in self.obs.iter_mut().zip(&self.specs) {
                    let ball = Vector2::new(s.ball[0], s.ball[1]);
                    let features = match &self.oracle {
                        Some(oracle) => oracle.features(&s.pose, ball, s.focal_mm)?,
                        None => mask_features(&self.scene, &s.pose, ball, s.focal_mm)?,
                    };
                    *o = Observation { features, focal_mm: s.focal_mm };
                }
            }
            ObsMode::Image => {
                let r = self.renderer.as_mut().expect("image mode has a renderer");
                let moments = r.render_moments(&self.specs)?;
                observe_moments(&mut self.obs, &self.specs, moments, centre, self.scene.perception.min_area_px);
            }
            ObsMode::ImageCpu => {
                let r = self.renderer.as_mut().expect("image mode has a renderer");
                r.render_into(&self.specs, &mut self.frames)?;
                self.segment()?;
            }
        }
        self.feed_zooms();
        Ok(&self.obs)
    }

    /// [`VecEnv::observe`] that also writes every rendered frame's colours
    /// into `rgb` (`len()·H·W·3` bytes, environment after environment,
    /// row-major), from one dispatch: for callers that want the pixels (the
    /// Python package's image observations). Image modes only. In `image`
    /// mode the shader counts the colour moments of each frame while it
    /// writes it ([`Renderer::render_rgb_with_moments`]), so the observations
    /// equal [`VecEnv::observe`]'s and no pixel is classified on the host.
    pub fn observe_rgb(&mut self, rgb: &mut [u8]) -> Result<&[Observation], EnvError> {
        if !self.mode.renders() {
            return Err(EnvError::NeedsGpu(self.mode));
        }
        self.next_specs();
        let r = self.renderer.as_mut().expect("image modes have a renderer");
        if self.mode == ObsMode::ImageCpu {
            // Refused before anything is rendered or observed.
            let expected = r.rgb_len(self.specs.len());
            if rgb.len() != expected {
                return Err(RenderError::OutputSize { expected, found: rgb.len() }.into());
            }
            r.render_into(&self.specs, &mut self.frames)?;
            self.segment()?;
            let px = expected / self.frames.len();
            for (out, f) in rgb.chunks_exact_mut(px).zip(&self.frames) {
                out.copy_from_slice(f.rgb.as_raw());
            }
        } else {
            let moments = r.render_rgb_with_moments(&self.specs, rgb)?;
            let centre = self.scene.image_centre();
            observe_moments(&mut self.obs, &self.specs, moments, centre, self.scene.perception.min_area_px);
        }
        self.feed_zooms();
        Ok(&self.obs)
    }

    /// The frame of every environment at its current world and focal length.
    fn next_specs(&mut self) {
        let n = self.len();
        self.specs.clear();
        for i in 0..n {
            let w = &self.worlds[i];
            self.specs.push(FrameSpec {
                pose: w.robot,
                ball: [w.ball.x, w.ball.y],
                focal_mm: self.focal(i),
                noise_seed: (self.frames_rendered.wrapping_mul(0x9e37_79b9).wrapping_add(i as u64)) as u32,
            });
        }
        self.frames_rendered += 1;
    }

    /// Features of the rendered frames (`self.frames`) by the CPU segmenter
    /// (`image-cpu`).
    fn segment(&mut self) -> Result<(), EnvError> {
        let seg = self.segmenter.as_mut().expect("image-cpu mode has a segmenter");
        let centre = self.scene.principal_point(self.scene.camera.width_px);
        for ((o, s), f) in self.obs.iter_mut().zip(&self.specs).zip(&self.frames) {
            let feats = seg.segment((&f.rgb).into(), centre)?;
            *o = Observation { features: features_from_segmenter(&feats), focal_mm: s.focal_mm };
        }
        Ok(())
    }

    /// Each zoom sets its environment's next focal length (with attention on
    /// from the ball's radius; off it stays).
    fn feed_zooms(&mut self) {
        for (zoom, o) in self.zooms.iter_mut().zip(&self.obs) {
            zoom.feed(o.features.ball.map(|b| b.r_px));
        }
    }

    /// Everything that decides the environments' next frames: the worlds,
    /// each servo's focal length and mode, and the frame counter (noise
    /// seeds), for a checkpoint.
    pub fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            worlds: self.worlds.clone(),
            servos: self.zooms.iter().filter_map(Zoom::state).collect(),
            frames_rendered: self.frames_rendered,
        }
    }

    /// Continues from `state` (written by [`VecEnv::snapshot`] of a
    /// `VecEnv` of the same length and attention setting).
    pub fn restore(&mut self, state: &EnvSnapshot) -> Result<(), EnvError> {
        let servos = if self.attention.is_on() { self.len() } else { 0 };
        if state.worlds.len() != self.len() || state.servos.len() != servos {
            return Err(EnvError::StateShape {
                expected: (self.len(), servos),
                found: (state.worlds.len(), state.servos.len()),
            });
        }
        self.worlds.clone_from(&state.worlds);
        for (z, &(focal, mode)) in self.zooms.iter_mut().zip(&state.servos) {
            z.restore(focal, mode);
        }
        self.frames_rendered = state.frames_rendered;
        Ok(())
    }

    /// The observations of the last [`VecEnv::observe`].
    pub fn observations(&self) -> &[Observation] {
        &self.obs
    }

    /// Advances environment `i` by one time step with `action`.
    pub fn step(&mut self, i: usize, action: Action) -> Result<Step, EnvError> {
        Ok(self.field.step(&mut self.worlds[i], action)?)
    }
}

/// A [`VecEnv`]'s state between frames ([`VecEnv::snapshot`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    worlds: Vec<World>,
    /// Focal length (mm) and mode of each servo (attention on only).
    servos: Vec<(f64, ServoMode)>,
    frames_rendered: u64,
}

/// One environment with the Gymnasium-style API, for scripts and tests.
pub struct Env {
    inner: VecEnv,
}

/// What `Env::step` returns besides the observation.
#[derive(Debug, Clone)]
pub struct StepResult {
    pub observation: Observation,
    pub reward: f64,
    pub done: bool,
    /// Ground truth after the step.
    pub info: World,
}

impl Env {
    pub fn new(
        ctx: Option<&GpuContext>,
        scene: &Scene,
        mode: ObsMode,
        attention: impl Into<Attention>,
    ) -> Result<Self, EnvError> {
        Ok(Self { inner: VecEnv::new(ctx, scene, mode, attention, 1)? })
    }

    /// Starts a trial from seed `seed` and returns its first observation.
    pub fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        self.inner.reset(0, &mut rng)?;
        Ok(self.inner.observe()?[0])
    }

    /// Applies `action`, then renders the next frame.
    pub fn step(&mut self, action: Action) -> Result<StepResult, EnvError> {
        let s = self.inner.step(0, action)?;
        let observation = self.inner.observe()?[0];
        Ok(StepResult {
            observation,
            reward: s.reward,
            done: s.outcome.is_terminal(),
            info: self.inner.world(0).clone(),
        })
    }

    pub fn vec_env(&mut self) -> &mut VecEnv {
        &mut self.inner
    }
}
