//! The run-folder format of `train` and `compare`: what a run leaves in its
//! folder (the Q-table, the learning curve as CSV and PNG, `run.json`) and
//! how the curve is written and read back for `--resume`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::app::AppError;
use crate::env::ObsMode;
use crate::train::{CurvePoint, TrainOptions};

/// What a run leaves in its folder besides the table and the curve.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunInfo {
    pub attention: bool,
    pub obs: ObsMode,
    pub size: (u32, u32),
    pub envs: usize,
    pub options: TrainOptions,
    pub trials_done: u64,
    pub steps: u64,
    pub wall_s: f64,
    pub adapter: Option<String>,
    /// The adapter's backend (Vulkan, Gl, …): the renderer's last-bit rounding,
    /// and so the Q-table, differ between backends. `None` in oracle modes
    /// (no rendering) and in run folders written before it was recorded.
    #[serde(default)]
    pub backend: Option<String>,
    pub final_success: Option<f64>,
}

/// File names inside a run folder.
pub const QTABLE_FILE: &str = "qtable.bin";
pub const CURVE_CSV: &str = "learning_curve.csv";
pub const CURVE_PNG: &str = "learning_curve.png";
pub const RUN_JSON: &str = "run.json";

/// Writes a learning curve as CSV (atomically).
pub fn write_curve_csv(path: &Path, curve: &[CurvePoint]) -> Result<(), AppError> {
    let mut s = String::from("trial,success_rate,goal_rate,out_rate,epsilon,steps\n");
    for p in curve {
        s += &format!(
            "{},{:.4},{:.4},{:.4},{:.4},{}\n",
            p.trial, p.success, p.goal_rate, p.out_rate, p.epsilon, p.steps
        );
    }
    Ok(crate::io::write_atomic(path, s.as_bytes())?)
}

/// Reads a curve written by [`write_curve_csv`] (for `--resume`).
pub fn read_curve_csv(path: &Path) -> Result<Vec<CurvePoint>, AppError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| AppError::BadArgument(format!("cannot resume: {}: {e}", path.display())))?;
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let bad = || AppError::BadArgument(format!("cannot resume: bad line `{l}` in {}", path.display()));
            if v.len() != 6 {
                return Err(bad());
            }
            let f = |k: usize| v[k].trim().parse::<f64>().map_err(|_| bad());
            Ok(CurvePoint {
                trial: v[0].trim().parse().map_err(|_| bad())?,
                success: f(1)?,
                goal_rate: f(2)?,
                out_rate: f(3)?,
                epsilon: f(4)?,
                steps: v[5].trim().parse().map_err(|_| bad())?,
            })
        })
        .collect()
}
