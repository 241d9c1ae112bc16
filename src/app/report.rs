//! What each subcommand prints: its outcome with the few option values the
//! message names, as one [`Report`] whose `Display` is the command's stdout.
//! `src/main.rs` prints it and sets the exit code; nothing here prints.

use std::fmt;
use std::path::PathBuf;

use crate::app::bench::BenchReport;
use crate::app::perceive::{Perception, describe};
use crate::app::train::CompareSummary;
use crate::app::{DatasetOutcome, RenderOutcome, ReplayOutcome, ServoOutcome};
use crate::calib::CalibReport;
use crate::gpu::AdapterSummary;
use crate::train::EvalResult;
use crate::train::folder::TrainOutcome;

/// The outcome of one subcommand, ready to print.
pub enum Report {
    /// `info`: the adapter in use.
    Info(AdapterSummary),
    /// `render`: the frame written to `output`.
    Render { output: PathBuf, outcome: RenderOutcome },
    /// `train`: the run folder `out`, evaluated on `eval_trials` starts.
    Train { out: PathBuf, eval_trials: usize, outcome: TrainOutcome },
    /// `compare`: the summary written into `out`.
    Compare { out: PathBuf, summary: CompareSummary },
    /// `eval`: the outcome counts.
    Eval(EvalResult),
    /// `bench`: the figures.
    Bench(BenchReport),
    /// `perceive`: the features as text or, with `json`, as pretty JSON;
    /// `mask` is the mask file written, noted on stderr.
    /// `perceive`; `focal` (mm) when the goal-mouth fit was asked for.
    Perceive { perception: Perception, json: bool, mask: Option<PathBuf>, focal: Option<f64> },
    /// `servo`: the run; `frames` whether frame PNGs were written.
    Servo { frames: bool, outcome: ServoOutcome },
    /// `calib`: the file written.
    Calib(CalibReport),
    /// `dataset`: the dataset in `out`.
    Dataset { out: PathBuf, outcome: DatasetOutcome },
    /// `replay`: trial `seed`, written into `out`.
    Replay { seed: u64, out: PathBuf, outcome: ReplayOutcome },
}

impl Report {
    /// Lines for stderr beside the stdout text: the mask `perceive` wrote,
    /// and why a goal-mouth fit it was asked for is missing.
    pub fn note(&self) -> Option<String> {
        match self {
            Report::Perceive { perception, mask, focal, .. } => {
                let mut lines = Vec::new();
                if let Some(m) = mask {
                    lines.push(format!("wrote mask {}", m.display()));
                }
                if let (Some(f), None) = (focal, &perception.goal_fit) {
                    lines.push(format!(
                        "no goal-mouth fit at f = {f} mm: {}",
                        if perception.features.goal.blob.visible {
                            "the goal's pixels do not fit the scene's camera at that focal length; was the image \
                             taken at it?"
                        } else {
                            "no goal is visible"
                        }
                    ));
                }
                (!lines.is_empty()).then(|| lines.join("\n"))
            }
            _ => None,
        }
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Report::Info(adapter) => write!(f, "adapter: {adapter}"),
            Report::Render { output, outcome } => {
                let (l, b) = (&outcome.labels, &outcome.labels.ball);
                write!(
                    f,
                    "wrote {} ({}x{}, f = {} mm) on {}; ball at r = {:.1} px, θ = {:.1}°{}",
                    output.display(),
                    l.width_px,
                    l.height_px,
                    l.focal_mm,
                    outcome.adapter.name,
                    b.r_px,
                    b.theta_deg,
                    if b.visible { "" } else { " (not visible)" }
                )
            }
            Report::Train { out, eval_trials, outcome } => {
                let info = &outcome.info;
                let success = outcome.curve.last().map_or(0.0, |p| p.success);
                write!(
                    f,
                    "trained {} trials ({} steps, {:.1} s, {:.0} steps/s); greedy success {:.3} on {} starts; wrote {}",
                    info.trials_done,
                    info.steps,
                    info.wall_s,
                    info.steps as f64 / info.wall_s.max(1e-9),
                    success,
                    eval_trials,
                    out.display()
                )
            }
            Report::Compare { out, summary: s } => {
                writeln!(f, "{} seeds × {} trials, obs {}, {}x{}", s.seeds, s.trials, s.obs, s.size.0, s.size.1)?;
                writeln!(
                    f,
                    "| learner | final success (mean) | gain over untrained (95% CI) | AUC | trials to {:.3} | steps | wall (s) |",
                    s.threshold
                )?;
                writeln!(f, "|---|---|---|---|---|---|---|")?;
                for l in &s.learners {
                    writeln!(
                        f,
                        "| {} | {:.3} | {:+.3} ({:+.3} to {:+.3}) | {:.3} | {} | {} | {:.0} |",
                        l.label(),
                        l.final_mean,
                        l.gain.0,
                        l.gain.1,
                        l.gain.2,
                        l.auc_mean,
                        l.trials_to_threshold.map_or("not reached".to_string(), |t| t.to_string()),
                        l.steps,
                        l.wall_s
                    )?;
                }
                let d = s.auc_difference;
                if d.0.is_finite() {
                    writeln!(
                        f,
                        "paired AUC difference, paper on − off: {:+.3} (95% CI {:+.3} to {:+.3})",
                        d.0, d.1, d.2
                    )?;
                }
                write!(f, "wrote {}", out.display())
            }
            Report::Eval(r) => {
                let (lo, hi) = r.success_ci95();
                write!(
                    f,
                    "{} trials: success {:.3} (95% CI {:.3}-{:.3}), goal conceded {:.3}, out {:.3}, timeout {}",
                    r.trials,
                    r.success_rate(),
                    lo,
                    hi,
                    r.goal_rate(),
                    r.out_rate(),
                    r.timeouts
                )
            }
            Report::Bench(b) => write!(f, "{b}"),
            Report::Perceive { perception, json, .. } => {
                if *json {
                    let text = serde_json::to_string_pretty(perception).map_err(|_| fmt::Error)?;
                    write!(f, "{text}")
                } else {
                    write!(f, "{}", describe(perception).trim_end_matches('\n'))
                }
            }
            Report::Servo { frames, outcome } => {
                let Some(last) = outcome.rows.last() else { return write!(f, "ran no frames") };
                write!(
                    f,
                    "ran {} frames{}; wrote {} and {} on {}; last frame: f = {:.2} mm, r = {} (target {:.1} px)",
                    outcome.rows.len(),
                    if *frames { " (frame_NNNN.png)" } else { "" },
                    outcome.csv.display(),
                    outcome.plot.display(),
                    outcome.adapter.name,
                    last.focal_mm,
                    last.r_px.map_or("not seen".to_string(), |r| format!("{r:.1} px")),
                    last.r_target_px
                )
            }
            Report::Calib(r) => write!(f, "{}", crate::app::calib::summary(r)),
            Report::Dataset { out, outcome } => write!(
                f,
                "{} frames in {} ({} rendered, {} already complete{}) on {}; wrote {}",
                outcome.frames,
                out.display(),
                outcome.rendered.len(),
                outcome.skipped,
                match outcome.damaged.len() {
                    0 => String::new(),
                    n => format!(", {n} found damaged and rendered again"),
                },
                outcome.adapter.name,
                outcome.index.display()
            ),
            Report::Replay { seed, out, outcome } => write!(
                f,
                "seed {}: {} after {} frames ({:.2} s); wrote {} files in {} ({} frame PNGs, {} with {} frames, {}) on {}",
                seed,
                outcome.outcome.name(),
                outcome.rows.len(),
                outcome.duration_s,
                outcome.files,
                out.display(),
                outcome.rows.len(),
                crate::app::replay::GIF_FILE,
                outcome.gif_frames,
                crate::app::replay::CSV_FILE,
                outcome.adapter.name
            ),
        }
    }
}
