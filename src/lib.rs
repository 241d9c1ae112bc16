//! omni-keeper: a robot goalkeeper that learns from synthetic omnidirectional
//! camera images (a hyperbolic mirror over an upward camera with a servoed zoom).
//!
//! Data flows one way, one module per stage, and the imports point the
//! same way (`tests/imports.rs`): [`geometry`] (the analytic oracle) →
//! [`scene`] (every setting, one section per stage) → [`render`] (on
//! [`gpu`]; [`moments`] is its moments pass in plain Rust) and [`labels`] /
//! [`oracle`] (image features without rendering) → image → [`perception`]
//! → features → [`servo`] / [`camera`] (the zoom loop) → [`quantize`] →
//! [`learn`] → action → [`sim`] → [`env`] → [`episode`] (the one episode
//! loop) → [`train`] → [`app`]. [`goal_fit`] finds the goal
//! mouth from the goal's pixels and the camera model; [`intercept`] is a
//! cheating keeper on the true positions (the learners' upper reference);
//! [`io`], [`plot`] and [`calib`] write files; [`names`] spells the named
//! settings.

pub mod app;
pub mod calib;
pub mod camera;
pub mod env;
pub mod episode;
pub mod geometry;
pub mod goal_fit;
pub mod gpu;
pub mod intercept;
pub mod io;
pub mod labels;
pub mod learn;
pub mod moments;
pub mod names;
pub mod optics;
pub mod oracle;
pub mod perception;
pub mod plot;
pub mod quantize;
pub mod render;
pub mod scene;
pub mod servo;
pub mod sim;
pub mod train;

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
