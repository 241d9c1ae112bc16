//! `omnikeeper`: the command line. Parses, calls the library, maps errors to a
//! one-line message and a non-zero exit code.

use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use clap::{Parser, Subcommand};
use omni_keeper::app;
use omni_keeper::gpu::GpuContext;

#[derive(Parser)]
#[command(name = "omnikeeper", version, about = "A robot goalkeeper that learns from omnidirectional camera images")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Show the GPU adapter in use.
    Info,
    /// Render one omni frame to PNG (plus labels and ground-truth mask).
    Render(app::RenderArgs),
    /// Train a Q-learning keeper on rendered images (or the oracle).
    Train(app::train::TrainArgs),
    /// Evaluate a policy (greedy Q-table, random, stand still) on the fixed starts.
    Eval(app::train::EvalArgs),
    /// Train both learners (attention off / on) over several seeds and compare (paper Fig. 9).
    Compare(app::train::CompareArgs),
    /// Measure the speed figures of README (renderer, segmenter, environment steps).
    Bench(app::bench::BenchArgs),
    /// Segment an image file (ball and goal blobs); no GPU needed.
    Perceive(app::PerceiveArgs),
    /// Close the zoom servo on rendered frames; writes frames, servo.csv, servo.png.
    Servo(app::ServoArgs),
    /// Export the camera at one focal length as an OpenCV, Kalibr or OCamCalib calibration file; no GPU needed.
    Calib(app::CalibArgs),
    /// Render a labelled dataset: random starts and focal lengths, masks, labels, calibrations, index.csv.
    Dataset(app::DatasetArgs),
    /// Run one trial greedily on a Q-table; writes side-by-side frames, replay.gif, trajectory.csv.
    Replay(app::ReplayArgs),
}

/// A GPU context, or none when the command needs no rendering.
fn gpu_for(obs: omni_keeper::env::ObsMode) -> anyhow::Result<Option<GpuContext>> {
    Ok(match obs {
        omni_keeper::env::ObsMode::Oracle => None,
        _ => Some(GpuContext::new()?),
    })
}

/// Ctrl-C sets this flag; long runs poll it and stop after a checkpoint.
static STOP: AtomicBool = AtomicBool::new(false);

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Info => {
            let ctx = GpuContext::new()?;
            println!("adapter: {}", app::info(&ctx));
        }
        Command::Render(args) => {
            let ctx = GpuContext::new()?;
            let out = app::render(&ctx, &args).with_context(|| format!("rendering {}", args.output.display()))?;
            let b = &out.labels.ball;
            println!(
                "wrote {} ({}x{}, f = {} mm) on {}; ball at r = {:.1} px, θ = {:.1}°{}",
                args.output.display(),
                out.labels.width_px,
                out.labels.height_px,
                out.labels.focal_mm,
                out.adapter.name,
                b.r_px,
                b.theta_deg,
                if b.visible { "" } else { " (not visible)" }
            );
        }
        Command::Train(args) => {
            let ctx = gpu_for(args.env.obs)?;
            let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
            let out = app::train::train_command(ctx.as_ref(), &args, &STOP, std::io::stderr().is_terminal())?;
            let last = out.curve.last().expect("a run has at least one evaluation");
            println!(
                "trained {} trials ({} steps, {:.1} s, {:.0} steps/s); greedy success {:.3} on {} starts; wrote {}",
                out.info.trials_done,
                out.info.steps,
                out.info.wall_s,
                out.info.steps as f64 / out.info.wall_s.max(1e-9),
                last.success,
                args.schedule.eval_trials,
                args.out.display()
            );
        }
        Command::Compare(args) => {
            let ctx = gpu_for(args.env.obs)?;
            let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
            let s = app::train::compare_command(ctx.as_ref(), &args, &STOP, std::io::stderr().is_terminal())?;
            println!("{} seeds × {} trials, obs {}, {}x{}", s.seeds, s.trials, s.obs, s.size.0, s.size.1);
            println!("| learner | final success (mean) | trials to {:.3} | steps | wall (s) |", s.threshold);
            println!("|---|---|---|---|---|");
            for l in [&s.without, &s.with] {
                println!(
                    "| attention {} | {:.3} | {} | {} | {:.0} |",
                    if l.attention { "on" } else { "off" },
                    l.final_mean,
                    l.trials_to_threshold.map_or("not reached".to_string(), |t| t.to_string()),
                    l.steps,
                    l.wall_s
                );
            }
            println!("wrote {}", args.out.display());
        }
        Command::Eval(args) => {
            let ctx = gpu_for(args.env.obs)?;
            let r = app::train::eval_command(ctx.as_ref(), &args)?;
            let (lo, hi) = r.success_ci95();
            println!(
                "{} trials: success {:.3} (95% CI {:.3}-{:.3}), goal conceded {:.3}, out {:.3}, timeout {}",
                r.trials,
                r.success_rate(),
                lo,
                hi,
                r.goal_rate(),
                r.out_rate(),
                r.timeouts
            );
        }
        Command::Bench(args) => {
            let ctx = GpuContext::new()?;
            app::bench::bench(&ctx, &args)?;
        }
        Command::Perceive(args) => {
            let f = app::perceive(&args).with_context(|| format!("perceiving {}", args.image.display()))?;
            if args.json {
                println!("{}", serde_json::to_string_pretty(&f).context("serialising the features")?);
            } else {
                print!("{}", app::perceive::describe(&f));
            }
            if let Some(m) = &args.mask {
                eprintln!("wrote mask {}", m.display());
            }
        }
        Command::Servo(args) => {
            // Settings first (an unstable gain fails here), then the GPU.
            args.setup().context("servo settings")?;
            let ctx = GpuContext::new()?;
            let out = app::servo(&ctx, &args).with_context(|| format!("servo run into {}", args.out.display()))?;
            let last = out.rows.last().expect("at least one frame");
            println!(
                "ran {} frames{}; wrote {} and {} on {}; last frame: f = {:.2} mm, r = {} (target {:.1} px)",
                out.rows.len(),
                if args.no_frames { "" } else { " (frame_NNNN.png)" },
                out.csv.display(),
                out.plot.display(),
                out.adapter.name,
                last.focal_mm,
                last.r_px.map_or("not seen".to_string(), |r| format!("{r:.1} px")),
                last.r_target_px
            );
        }
        Command::Calib(args) => {
            let r = app::calib(&args).with_context(|| format!("writing {}", args.output.display()))?;
            println!("{}", app::calib::summary(&r));
        }
        Command::Dataset(args) => {
            // Settings first (a bad scene or count fails here), then the GPU.
            args.setup().context("dataset settings")?;
            let ctx = GpuContext::new()?;
            let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
            let out = app::dataset(&ctx, &args, &STOP, std::io::stderr().is_terminal())
                .with_context(|| format!("dataset in {}", args.out.display()))?;
            println!(
                "{} frames in {} ({} rendered, {} already complete) on {}; wrote {}",
                out.frames,
                args.out.display(),
                out.rendered.len(),
                out.skipped,
                out.adapter.name,
                out.index.display()
            );
        }
        Command::Replay(args) => {
            // The Q-table and its fit to the state space first, then the GPU.
            args.setup().context("replay settings")?;
            let ctx = GpuContext::new()?;
            let out = app::replay(&ctx, &args).with_context(|| format!("replay into {}", args.out.display()))?;
            println!(
                "seed {}: {} after {} frames ({:.2} s); wrote {} files in {} ({} frame PNGs, {} with {} frames, {}) on {}",
                args.seed,
                out.outcome.name(),
                out.rows.len(),
                out.duration_s,
                out.files,
                args.out.display(),
                out.rows.len(),
                app::replay::GIF_FILE,
                out.gif_frames,
                app::replay::CSV_FILE,
                out.adapter.name
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain, outermost first; a cause that an
            // outer message already quotes is not repeated.
            let mut line = String::new();
            for cause in e.chain() {
                let c = cause.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
                if !line.contains(&c) {
                    if !line.is_empty() {
                        line += ": ";
                    }
                    line += &c;
                }
            }
            eprintln!("omnikeeper: error: {line}");
            ExitCode::FAILURE
        }
    }
}
