//! One training configuration with its defaults ([`TrainConfig`]): what
//! `omnikeeper train` and `compare`, the Python package's `train` and its
//! Ray sweep all take. Every default of a run is written here once; the CLI
//! shows them in `--help` and the Python package reads them from the
//! extension.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::TrainOptions;
use crate::env::ObsMode;
use crate::learn::LearnerKind;
use crate::scene::{CameraOverrides, Scene, SceneError, load_scene};
use crate::servo::Attention;

/// Most environments stepped together (`envs`): each holds a world, a zoom
/// and its share of the GPU buffers, and past a few thousand a batch gains
/// nothing on any adapter (docs/speed.md) while memory grows.
pub const MAX_ENVS: usize = 65_536;

/// Most evaluation starts (`eval_trials`, `eval --trials`): a million trials
/// bound an interval to ±0.001, far finer than any figure needs.
pub const MAX_EVAL_TRIALS: usize = 1_000_000;

/// The settings of one training run. In TOML or JSON every key is optional
/// (missing keys take the default) and an unknown key is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Attention control (the zoom servo).
    pub attention: Attention,
    /// The learner.
    pub learner: LearnerKind,
    /// Where the features come from.
    pub obs: ObsMode,
    /// Training image size (width, height) in px; the sensor keeps its
    /// physical size.
    pub size: (u32, u32),
    /// Supersamples per pixel along each axis.
    pub spp: u32,
    /// Environments stepped together (one render dispatch per frame).
    pub envs: usize,
    /// Training trials.
    pub trials: u64,
    /// Evaluate greedily every this many trials.
    pub eval_every: u64,
    /// Number of fixed evaluation starts.
    pub eval_trials: usize,
    /// Seed of the run.
    pub seed: u64,
    /// Wall time between two checkpoints at most (s): a kill loses no more
    /// than this. Checkpoints also follow evaluation points, where they
    /// cost little ([`crate::train::folder`]). Not a setting of the run:
    /// a run may resume with another.
    pub checkpoint_every_s: f64,
    /// Scene file (TOML); the built-in default scene when `None`.
    pub scene: Option<PathBuf>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            attention: Attention::Off,
            learner: LearnerKind::Paper,
            obs: ObsMode::Image,
            size: (160, 120),
            spp: 1,
            envs: 64,
            trials: 2000,
            eval_every: 250,
            eval_trials: 200,
            seed: 0,
            checkpoint_every_s: 60.0,
            scene: None,
        }
    }
}

/// A training setting out of its range; the message names the setting as
/// the CLI spells it and its bounds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

impl TrainConfig {
    /// The loop's options; every count must be at least 1.
    pub fn options(&self) -> Result<TrainOptions, ConfigError> {
        if self.eval_trials > MAX_EVAL_TRIALS {
            check_eval_trials("--eval-trials", self.eval_trials)?;
        }
        if self.trials == 0 || self.eval_every == 0 || self.eval_trials == 0 {
            return Err(ConfigError(format!(
                "--trials ({}), --eval-every ({}) and --eval-trials ({}) must be at least 1",
                self.trials, self.eval_every, self.eval_trials
            )));
        }
        let every = self.checkpoint_every_s;
        if !(every.is_finite() && every > 0.0) {
            return Err(ConfigError(format!(
                "--checkpoint-every {} must be a finite number of seconds > 0",
                crate::scene::num(every)
            )));
        }
        Ok(TrainOptions {
            trials: self.trials,
            seed: self.seed,
            eval_every: self.eval_every,
            eval_trials: self.eval_trials,
        })
    }

    /// Refuses a batch size outside `1..=MAX_ENVS`.
    pub fn check_envs(&self) -> Result<(), ConfigError> {
        check_envs(self.envs)
    }

    /// The scene at the training resolution and supersampling, validated.
    pub fn load_scene(&self) -> Result<Scene, SceneError> {
        training_scene(self.scene.as_deref(), self.size, self.spp)
    }
}

/// Refuses `n` evaluation starts outside `1..=MAX_EVAL_TRIALS`, naming
/// them `flag`.
pub fn check_eval_trials(flag: &str, n: usize) -> Result<(), ConfigError> {
    if (1..=MAX_EVAL_TRIALS).contains(&n) {
        Ok(())
    } else {
        Err(ConfigError(format!("{flag} {n} outside 1..={MAX_EVAL_TRIALS}")))
    }
}

/// Refuses a batch of `envs` environments outside `1..=MAX_ENVS`.
pub fn check_envs(envs: usize) -> Result<(), ConfigError> {
    if (1..=MAX_ENVS).contains(&envs) {
        Ok(())
    } else {
        Err(ConfigError(format!("--envs {envs} outside 1..={MAX_ENVS}")))
    }
}

/// The scene file at `path` (the default scene when `None`) at image size
/// `size` (px) with `spp` supersamples per axis, validated.
pub fn training_scene(path: Option<&std::path::Path>, size: (u32, u32), spp: u32) -> Result<Scene, SceneError> {
    load_scene(path)?
        .with_camera(&CameraOverrides { size: Some(size), spp: Some(spp), ..CameraOverrides::default() }, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_config_takes_the_defaults_and_an_unknown_key_is_named() {
        let c: TrainConfig = serde_json::from_str(r#"{"attention": "on", "trials": 10}"#).unwrap();
        assert_eq!(c, TrainConfig { attention: Attention::On, trials: 10, ..TrainConfig::default() });
        let e = serde_json::from_str::<TrainConfig>(r#"{"trails": 10}"#).unwrap_err().to_string();
        assert!(e.contains("unknown field `trails`"), "{e}");
        // Attention is spelled `on` or `off`, never a bool.
        assert!(serde_json::from_str::<TrainConfig>(r#"{"attention": true}"#).is_err());
        let e = serde_json::from_str::<TrainConfig>(r#"{"attention": "yes"}"#).unwrap_err().to_string();
        assert!(e.contains("unknown variant `yes`, expected `on` or `off`"), "{e}");
    }

    #[test]
    fn counts_out_of_range_are_refused_by_name() {
        let c = TrainConfig { eval_every: 0, ..TrainConfig::default() };
        assert!(c.options().unwrap_err().0.contains("--eval-every (0)"));
        let c = TrainConfig { eval_trials: MAX_EVAL_TRIALS + 1, ..TrainConfig::default() };
        assert!(c.options().unwrap_err().0.contains("--eval-trials 1000001 outside"));
        let c = TrainConfig { envs: 0, ..TrainConfig::default() };
        assert_eq!(c.check_envs().unwrap_err().0, "--envs 0 outside 1..=65536");
        let c = TrainConfig { checkpoint_every_s: 0.0, ..TrainConfig::default() };
        assert!(c.options().unwrap_err().0.contains("--checkpoint-every 0 must be"));
        assert!(TrainConfig::default().options().is_ok());
    }
}
