//! `train` (one `omnikeeper train` run, for the Ray sweep), `line_chart`
//! (the crate's plot, for the sweep's Fig. 9), and the evaluation's fixed
//! starts and interval (for learners trained in Python).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use omni_keeper::app::AppError;
use omni_keeper::app::train::{Attention, EnvArgs, ScheduleArgs, TrainArgs, train_command};
use omni_keeper::plot::{Series, line_chart as chart};
use pyo3::prelude::*;

use crate::{detached, gpu};

/// `omnikeeper train` with these options (the CLI's names and defaults are
/// in `omni_keeper/_api.py`); returns `{"curve": [...], "info": {...}}` as
/// JSON: the learning curve points and the run info (`run.json`).
#[pyfunction]
#[pyo3(signature = (out, attention, learner, obs, size, spp, envs, trials, eval_every, eval_trials, seed, scene, resume, force))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    out: PathBuf,
    attention: bool,
    learner: String,
    obs: &str,
    size: (u32, u32),
    spp: u32,
    envs: usize,
    trials: u64,
    eval_every: u64,
    eval_trials: usize,
    seed: u64,
    scene: Option<PathBuf>,
    resume: bool,
    force: bool,
) -> PyResult<String> {
    if !omni_keeper::learn::LEARNERS.contains(&learner.as_str()) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "learner `{learner}`: expected one of {}",
            omni_keeper::learn::LEARNERS.join(", ")
        )));
    }
    let obs = omni_keeper::env::ObsMode::ALL.into_iter().find(|m| m.name() == obs).ok_or_else(|| {
        pyo3::exceptions::PyValueError::new_err(format!(
            "obs `{obs}`: expected image, image-cpu, oracle or oracle-mask"
        ))
    })?;
    let ctx = if obs.renders() { Some(gpu(py)?) } else { None };
    let args = TrainArgs {
        env: EnvArgs { scene, obs, size, spp, envs },
        attention: if attention { Attention::On } else { Attention::Off },
        learner,
        schedule: ScheduleArgs { trials, eval_every, eval_trials },
        seed,
        out,
        resume,
        force,
    };
    detached(py, || {
        let outcome = train_command(ctx, &args, &AtomicBool::new(false), false)?;
        let v = serde_json::json!({ "curve": outcome.curve, "info": outcome.info });
        Ok::<_, AppError>(v.to_string())
    })
}

/// The crate's line chart (PNG at `path`): `series` is a list of
/// `(label, [(x, y)], [(x, low, high)] or None)`.
#[pyfunction]
#[pyo3(signature = (path, title, x_label, y_label, series))]
#[allow(clippy::type_complexity)]
pub fn line_chart(
    py: Python<'_>,
    path: PathBuf,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<(String, Vec<(f64, f64)>, Option<Vec<(f64, f64, f64)>>)>,
) -> PyResult<()> {
    let series: Vec<Series> = series
        .into_iter()
        .map(|(label, points, band)| {
            let s = Series::new(label, points);
            match band {
                Some(b) => s.with_band(b),
                None => s,
            }
        })
        .collect();
    detached(py, || chart(&path, title, x_label, y_label, &series))
}

/// The seeds of the first `n` fixed evaluation starts of `train` and `eval`
/// (`omni_keeper::train::eval_starts`): environment reset with seed
/// `eval_starts(n)[k]` starts exactly as the crate's evaluation start `k`.
#[pyfunction]
pub fn eval_starts(n: usize) -> Vec<u64> {
    omni_keeper::train::eval_starts(n)
}

/// 95 % Wilson interval `(low, high)` of `k` successes in `n` trials, as `eval` reports it.
#[pyfunction]
pub fn wilson(k: u32, n: u32) -> (f64, f64) {
    omni_keeper::train::wilson(k, n)
}
