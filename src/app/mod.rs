//! The subcommands of `omnikeeper`, as library functions with their options.
//!
//! `src/main.rs` only parses the command line into these structs and maps an
//! error to a message and an exit code; tests call the same functions.

pub mod args;
pub mod bench;
pub mod calib;
pub mod dataset;
pub mod heatmap;
pub mod perceive;
pub mod render;
pub mod replay;
pub mod report;
pub mod run;
pub mod servo;
pub mod train;

pub use args::{CameraArgs, parse_ball, parse_robot, parse_size};
pub use calib::{CalibArgs, calib};
pub use dataset::{DatasetArgs, DatasetOutcome, dataset};
pub use perceive::{PerceiveArgs, perceive};
pub use render::{RenderArgs, RenderOutcome, frame_spec, info, render};
pub use replay::{ReplayArgs, ReplayError, ReplayOutcome, replay};
pub use report::Report;
pub use servo::{ServoArgs, ServoOutcome, ServoRow, servo};

use std::path::Path;

use crate::scene::{DEFAULT_SCENE_TOML, Scene, SceneError};

/// Errors of the subcommands: the module errors they wrap.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AppError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Train(#[from] crate::train::TrainError),
    #[error(transparent)]
    Learn(#[from] crate::learn::LearnError),
    #[error(transparent)]
    Quantize(#[from] crate::quantize::QuantizeError),
    #[error(transparent)]
    Perception(#[from] crate::perception::PerceptionError),
    #[error(transparent)]
    Attention(#[from] crate::camera::AttentionError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Calib(#[from] crate::calib::CalibError),
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
    #[error(transparent)]
    Replay(#[from] replay::ReplayError),
    #[error(transparent)]
    GoalFit(#[from] crate::goal_fit::GoalFitError),
    #[error(transparent)]
    Run(#[from] run::RunError),
    /// A command-line value is out of range.
    #[error("{0}")]
    BadArgument(String),
}

/// An error and its causes as one line, outermost first (what `omnikeeper`
/// prints after `error:`, and the Python package's exception messages); a
/// cause that an outer message already quotes is not repeated.
pub fn error_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut line = String::new();
    let mut cause = Some(e);
    while let Some(c) = cause {
        let c_text = c.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
        if !line.contains(&c_text) {
            if !line.is_empty() {
                line += ": ";
            }
            line += &c_text;
        }
        cause = c.source();
    }
    line
}

/// The scene with the camera overrides applied (see [`CameraArgs`]; the
/// start focal length in mm), validated.
pub fn scene_with_camera(path: Option<&Path>, camera: &CameraArgs, focal: Option<f64>) -> Result<Scene, SceneError> {
    with_camera(load_scene(path)?, camera, focal)
}

/// [`scene_with_camera`] on a scene already loaded.
pub fn with_camera(mut scene: Scene, camera: &CameraArgs, focal: Option<f64>) -> Result<Scene, SceneError> {
    if let Some((w, h)) = camera.size {
        scene = scene.resized(w, h)?;
    }
    if let Some(n) = camera.spp {
        scene.camera.supersampling = n;
    }
    if let Some(s) = camera.noise {
        scene.camera.noise_sigma = s;
    }
    if let Some(f) = focal {
        // A focal length from the command line gets the per-frame message.
        scene.check_focal(f)?;
        scene.camera.focal_mm = f;
    }
    scene.validate()?;
    Ok(scene)
}

/// Loads the scene file, or the built-in default scene when none is given.
pub fn load_scene(path: Option<&Path>) -> Result<Scene, SceneError> {
    match path {
        Some(p) => Scene::load(p),
        None => Scene::from_toml(DEFAULT_SCENE_TOML, "built-in default scene"),
    }
}
