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

pub use crate::error_line;
pub use crate::scene::load_scene;
use crate::scene::{Scene, SceneError};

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
    Run(#[from] crate::train::folder::RunError),
    #[error(transparent)]
    Config(#[from] crate::train::ConfigError),
    /// A command-line value is out of range.
    #[error("{0}")]
    BadArgument(String),
}

/// The scene with the camera overrides applied (see [`CameraArgs`]; the
/// start focal length in mm), validated.
pub fn scene_with_camera(path: Option<&Path>, camera: &CameraArgs, focal: Option<f64>) -> Result<Scene, SceneError> {
    load_scene(path)?.with_camera(&camera.overrides(), focal)
}
