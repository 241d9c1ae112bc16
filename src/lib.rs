//! omni-keeper: a robot goalkeeper that learns from synthetic omnidirectional
//! camera images (a hyperbolic mirror over an upward camera with a servoed zoom).
//!
//! Data flows one way, one module per stage:
//! [`scene`] → [`render`] (on [`gpu`]) → image → [`perception`] → features →
//! [`state`] → [`learn`] agent → action → [`sim`]; [`geometry`] is the analytic
//! oracle the renderer is tested against, and [`servo`] closes the zoom loop.
//! [`goal_fit`] finds the goal mouth from the goal's pixels and the camera
//! model, beside the paper's image features.

pub mod app;
pub mod calib;
pub mod env;
pub mod geometry;
pub mod goal_fit;
pub mod gpu;
pub mod io;
pub mod labels;
pub mod learn;
pub mod oracle;
pub mod perception;
pub mod plot;
pub mod render;
pub mod scene;
pub mod servo;
pub mod sim;
pub mod state;
pub mod train;
