//! `omnikeeper`: the command line. Parses, calls the library, maps errors to a
//! one-line message and a non-zero exit code.

use std::process::ExitCode;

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
    /// Segment an image file (ball and goal blobs); no GPU needed.
    Perceive(app::PerceiveArgs),
    /// Close the zoom servo on rendered frames; writes frames, servo.csv, servo.png.
    Servo(app::ServoArgs),
}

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
        Command::Perceive(args) => {
            // The module errors already name their cause in their message;
            // flattened so that the cause is not printed twice.
            let f = app::perceive(&args)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("perceiving {}", args.image.display()))?;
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
            args.setup().map_err(|e| anyhow::anyhow!("{e}")).context("servo settings")?;
            let ctx = GpuContext::new()?;
            let out = app::servo(&ctx, &args)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("servo run into {}", args.out.display()))?;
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
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain, outermost first.
            let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("omnikeeper: error: {}", msg.join(": "));
            ExitCode::FAILURE
        }
    }
}
