//! `train` (one `omnikeeper train` run, for the Ray sweep) with its
//! defaults, `line_chart`
//! (the crate's plot, for the sweep's Fig. 9), and the evaluation's fixed
//! starts and interval (for learners trained in Python).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use omni_keeper::plot::{Series, line_chart as chart};
use omni_keeper::train::TrainConfig;
use omni_keeper::train::folder::{Existing, RunError, train_in_folder};
use pyo3::prelude::*;

use crate::{detached, gpu, internal_error};

/// The training defaults ([`TrainConfig::default`]) as JSON: the one place
/// the Python package reads them from.
#[pyfunction]
pub fn train_defaults() -> String {
    serde_json::to_string(&TrainConfig::default()).expect("the config serialises")
}

/// One training run into folder `out`, as `omnikeeper train`: `config` is a
/// [`TrainConfig`] as JSON (missing keys take the defaults, an unknown key
/// or value is a `ValueError` naming it). Returns `{"curve": [...], "info":
/// {...}}` as JSON: the learning curve points and the run info (`run.json`).
#[pyfunction]
#[pyo3(signature = (out, config, resume, force))]
pub fn train(py: Python<'_>, out: PathBuf, config: &str, resume: bool, force: bool) -> PyResult<String> {
    let config: TrainConfig = serde_json::from_str(config)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("train settings: {e}")))?;
    let existing = Existing::from_flags(resume, force).map_err(|e| crate::py_err(&e))?;
    let ctx = if config.obs.renders() { Some(gpu(py)?) } else { None };
    // The run works in its own thread; this one waits without the GIL and
    // looks for signals every 50 ms with it. Ctrl-C (KeyboardInterrupt) or a
    // signal handler's exception stops the run after its checkpoint, as
    // Ctrl-C stops `omnikeeper train`, and is raised once the run has stopped.
    let stop = AtomicBool::new(false);
    let (result, signal) = std::thread::scope(|s| {
        let run = s.spawn(|| train_in_folder(ctx, &config, &out, existing, &stop, false));
        let mut signal: Option<PyErr> = None;
        while !run.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if signal.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::Relaxed);
                signal = Some(e);
            }
        }
        (run.join(), signal)
    });
    match (result, signal) {
        (Err(panic), _) => Err(internal_error(&*panic)),
        (Ok(Err(RunError::Interrupted { .. })), Some(e)) => Err(e),
        (Ok(Err(e)), _) => Err(crate::py_err(&e)),
        (Ok(Ok(_)), Some(e)) => Err(e),
        (Ok(Ok(outcome)), None) => Ok(serde_json::json!({ "curve": outcome.curve, "info": outcome.info }).to_string()),
    }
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
pub fn eval_starts(n: usize) -> PyResult<Vec<u64>> {
    let most = omni_keeper::train::MAX_EVAL_TRIALS;
    if n > most {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("n {n} outside 0..={most}")));
    }
    Ok(omni_keeper::train::eval_starts(n))
}

/// 95 % Wilson interval `(low, high)` of `k` successes in `n` trials, as `eval` reports it.
#[pyfunction]
pub fn wilson(k: u32, n: u32) -> (f64, f64) {
    omni_keeper::train::wilson(k, n)
}
