//! `omnikeeper`: the command line. Parses, runs the library command, prints
//! the `Display` of its [`Report`] (or the error chain as one line) and sets
//! the exit code.

use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use clap::{Parser, Subcommand};
use omni_keeper::app::{self, Report};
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
    Ok(if obs.renders() { Some(GpuContext::new()?) } else { None })
}

/// Ctrl-C (SIGINT), SIGTERM and SIGHUP set this flag; long runs poll it and
/// stop after a checkpoint.
static STOP: AtomicBool = AtomicBool::new(false);

/// Runs the command and returns what it prints.
fn run(cli: Cli) -> anyhow::Result<Report> {
    let progress = std::io::stderr().is_terminal();
    let on_ctrl_c = || {
        let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    };
    Ok(match cli.command {
        Command::Info => Report::Info(app::info(&GpuContext::new()?)),
        Command::Render(args) => {
            let ctx = GpuContext::new()?;
            let outcome = app::render(&ctx, &args).with_context(|| format!("rendering {}", args.output.display()))?;
            Report::Render { output: args.output, outcome }
        }
        Command::Train(args) => {
            let ctx = gpu_for(args.env.obs)?;
            on_ctrl_c();
            let outcome = app::train::train_command(ctx.as_ref(), &args, &STOP, progress)?;
            Report::Train { out: args.out, eval_trials: args.schedule.eval_trials, outcome }
        }
        Command::Compare(mut args) => {
            let ctx = gpu_for(args.env.obs)?;
            on_ctrl_c();
            if args.jobs > 1 {
                let exe = std::env::current_exe().context("locating the omnikeeper binary for --jobs")?;
                app::train::train_jobs(&exe, &args, &STOP)?;
                // The runs are done (or replaced): compare only summarises them.
                args.force = false;
            }
            let summary = app::train::compare_command(ctx.as_ref(), &args, &STOP, progress)?;
            Report::Compare { out: args.out, summary }
        }
        Command::Eval(args) => Report::Eval(app::train::eval_command(gpu_for(args.env.obs)?.as_ref(), &args)?),
        Command::Bench(args) => {
            // Settings first, then the GPU.
            args.check()?;
            Report::Bench(app::bench::bench(&GpuContext::new()?, &args)?)
        }
        Command::Perceive(args) => {
            let perception = app::perceive(&args).with_context(|| format!("perceiving {}", args.image.display()))?;
            Report::Perceive { perception, json: args.json, mask: args.mask, focal: args.focal }
        }
        Command::Servo(args) => {
            // Settings first (an unstable gain fails here), then the GPU.
            args.setup().context("servo settings")?;
            let ctx = GpuContext::new()?;
            let outcome = app::servo(&ctx, &args).with_context(|| format!("servo run into {}", args.out.display()))?;
            Report::Servo { frames: !args.no_frames, outcome }
        }
        Command::Calib(args) => {
            Report::Calib(app::calib(&args).with_context(|| format!("writing {}", args.output.display()))?)
        }
        Command::Dataset(args) => {
            // Settings first (a bad scene or count fails here), then the GPU.
            args.setup().context("dataset settings")?;
            let ctx = GpuContext::new()?;
            on_ctrl_c();
            let outcome = app::dataset(&ctx, &args, &STOP, progress)
                .with_context(|| format!("dataset in {}", args.out.display()))?;
            Report::Dataset { out: args.out, outcome }
        }
        Command::Replay(args) => {
            // The Q-table and its fit to the state space first, then the GPU.
            args.setup().context("replay settings")?;
            let ctx = GpuContext::new()?;
            let outcome = app::replay(&ctx, &args).with_context(|| format!("replay into {}", args.out.display()))?;
            Report::Replay { seed: args.seed, out: args.out, outcome }
        }
    })
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(report) => {
            let mut out = std::io::stdout().lock();
            match writeln!(out, "{report}").and_then(|()| out.flush()) {
                Ok(()) => {}
                // The reader left (`| head`): end quietly, as a killed `cat`
                // would (128 + SIGPIPE).
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return ExitCode::from(141),
                Err(e) => {
                    eprintln!("omnikeeper: error: writing the output to stdout: {e}");
                    return ExitCode::FAILURE;
                }
            }
            if let Some(note) = report.note() {
                eprintln!("{note}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            let line = app::error_line(e.as_ref());
            eprintln!("omnikeeper: error: {line}");
            // Stopped by Ctrl-C or SIGTERM (after its checkpoint): the shell's
            // convention for an interrupt, 128 + SIGINT, so scripts can tell
            // it from a failure.
            if STOP.load(Ordering::Relaxed) { ExitCode::from(130) } else { ExitCode::FAILURE }
        }
    }
}
