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
