//! `brume`: render, and (as they land) reference, compare.
use brume_cli::render::{render, RenderOptions};
use brume_cli::{output, CliError};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "brume", version, about = "Brume volumetric fog: render, reference, compare")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene headless on the Vulkan device and write its outputs.
    Render {
        /// The scene file (TOML, format 1).
        scene: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Output width (default: the scene's camera.width).
        #[arg(long)]
        width: Option<u32>,
        /// Output height (default: the scene's camera.height).
        #[arg(long)]
        height: Option<u32>,
        /// Frames to render; timings are over the frames after the first.
        #[arg(long, default_value_t = 10)]
        frames: u32,
        /// Validation and synchronization validation on; any error fails the command.
        #[arg(long)]
        validation: bool,
    },
}

fn run() -> Result<bool, CliError> {
    match Cli::parse().command {
        Command::Render { scene, out, width, height, frames, validation } => {
            let scene = brume_scene::Scene::load(&scene)?;
            let opts = RenderOptions { width, height, frames, validation, progress: true };
            let r = render(&scene, &opts)?;
            output::write_render(&out, &r, scene.fog.settings.resolution)?;
            let [x, y, z] = scene.fog.settings.resolution;
            println!("device: {}", r.device);
            println!(
                "volume {x}x{y}x{z}, output {}x{}, {} timed frame(s)",
                r.final_color.width, r.final_color.height, r.timed_frames
            );
            println!("{:<20} {:<9} {:>10} {:>10} {:>10}", "pass", "queue", "median ms", "min ms", "max ms");
            for p in &r.passes {
                println!(
                    "{:<20} {:<9} {:>10.3} {:>10.3} {:>10.3}",
                    p.name, p.queue, p.gpu_ms.median, p.gpu_ms.min, p.gpu_ms.max
                );
            }
            if let Some(t) = r.total_gpu_ms {
                println!("{:<20} {:<9} {:>10.3} {:>10.3} {:>10.3}", "fog total", "", t.median, t.min, t.max);
            }
            if let Some(t) = r.host_gpu_ms {
                println!("{:<20} {:<9} {:>10.3} {:>10.3} {:>10.3}", "host total", "", t.median, t.min, t.max);
            }
            println!("wrote {}", out.display());
            if r.validation {
                println!("validation errors: {}", r.validation_errors);
            }
            Ok(r.validation_errors == 0)
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("error: the validation layer reported errors");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
