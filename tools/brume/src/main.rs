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

/// What `render` and `reference` share: the scene, where to write, and the output size.
#[derive(clap::Args)]
struct SceneArgs {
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
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene headless on the Vulkan device and write its outputs.
    Render {
        #[command(flatten)]
        target: SceneArgs,
        /// Frames to render; timings are over the frames after the first.
        #[arg(long, default_value_t = 10)]
        frames: u32,
        /// Validation and synchronization validation on; any error fails the command.
        #[arg(long)]
        validation: bool,
        /// Texels per side of each of the host's four sun cascades.
        #[arg(long, default_value_t = 1024)]
        shadow_resolution: u32,
        /// Texels per side of each shadowed light's shadow-map face.
        #[arg(long, default_value_t = 512)]
        light_shadow_resolution: u32,
        /// Override the scene's fog.sun_shadow_filter ("pcf" or "esm").
        #[arg(long)]
        sun_shadow_filter: Option<String>,
        /// Record every pass and shader path (the frame plan off), for comparison.
        #[arg(long)]
        full_plan: bool,
        /// Time apply as an engine runs it (no S and T outputs) against a plain copy of
        /// the same size (`reference_copy`).
        #[arg(long)]
        apply_benchmark: bool,
    },
    /// Render the CPU float64 reference of a scene (S and T, with an error estimate).
    Reference {
        #[command(flatten)]
        target: SceneArgs,
    },
    /// Compare two output folders (A against the reference B): S and T statistics.
    Compare {
        /// Folder under test (inscatter.exr, transmittance.exr).
        a: PathBuf,
        /// Reference folder.
        b: PathBuf,
        /// Write a false-colour PNG of |S_A − S_B| here.
        #[arg(long)]
        diff_png: Option<PathBuf>,
        /// The scene both were rendered from: adds S outside and inside the light cores
        /// (2° around each light) and T outside the reference's silhouettes.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Stiff and extreme cases on the GPU against closed forms; exits non-zero when a
    /// default-scheme row fails.
    Stability {
        /// Also write stability.md and stability.json here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Include the slow cases (an 8192x8192 output).
        #[arg(long)]
        full: bool,
    },
    /// Convert an EXR (R, G, B) to a tone-mapped PNG for viewing.
    Png {
        /// Input EXR.
        input: PathBuf,
        /// Output PNG.
        output: PathBuf,
        /// Linear scale applied before tone mapping.
        #[arg(long, default_value_t = 1.0)]
        exposure: f32,
    },
}

fn run() -> Result<bool, CliError> {
    match Cli::parse().command {
        Command::Render {
            target: SceneArgs { scene, out, width, height },
            frames,
            validation,
            shadow_resolution,
            light_shadow_resolution,
            sun_shadow_filter,
            full_plan,
            apply_benchmark,
        } => {
            let mut scene = brume_scene::Scene::load(&scene)?;
            if let Some(f) = sun_shadow_filter {
                scene.fog.settings.sun_shadow_filter = match f.as_str() {
                    "pcf" => brume_fog::SunShadowFilter::Pcf,
                    "esm" => brume_fog::SunShadowFilter::Esm,
                    other => {
                        return Err(brume_fog::FogError::invalid(
                            "--sun-shadow-filter",
                            format!("{other:?} is not pcf or esm"),
                        )
                        .into())
                    }
                };
            }
            let opts = RenderOptions {
                width,
                height,
                frames,
                validation,
                progress: true,
                shadow_resolution,
                light_shadow_resolution,
                full_plan,
                apply_benchmark,
            };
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
            println!("plan: {} | variants: {}", r.plan.passes.join(" "), r.plan.variants.join(" "));
            println!(
                "record CPU time {:.1} us (median), pipelines created after warm-up: {}",
                r.record_cpu_us, r.pipelines_created_after_warm_up
            );
            for (what, why) in &r.plan.omitted {
                println!("  left out {what}: {why}");
            }
            println!("wrote {}", out.display());
            if r.validation {
                println!("validation errors: {}", r.validation_errors);
            }
            Ok(r.validation_errors == 0)
        }
        Command::Reference { target: SceneArgs { scene, out, width, height } } => {
            let scene = brume_scene::Scene::load(&scene)?;
            let (w, h) = (width.unwrap_or(scene.width), height.unwrap_or(scene.height));
            brume_fog::check_output_size([w, h])?;
            let scene = scene.with_size(w, h);
            let run = brume_cli::reference::run(&scene, w, h, &Default::default(), true);
            brume_cli::reference::write(&out, &scene, &run)?;
            println!(
                "reference {w}x{h} in {:.2} s (half-node re-run {:.2} s)",
                run.seconds, run.half_seconds
            );
            println!(
                "error estimate: S relative RMS {:.2e}, S relative max {:.2e}, T max abs {:.2e}",
                run.error.inscatter_relative_rms,
                run.error.inscatter_relative_max,
                run.error.transmittance_max_abs
            );
            println!("wrote {}", out.display());
            Ok(true)
        }
        Command::Stability { out, full } => {
            let rows = brume_cli::stability::run(full, true);
            let table = brume_cli::stability::table(&rows);
            println!("{table}");
            if let Some(dir) = out {
                let io = |e: std::io::Error| CliError::Io {
                    path: dir.display().to_string(),
                    problem: e.to_string(),
                };
                std::fs::create_dir_all(&dir).map_err(io)?;
                std::fs::write(dir.join("stability.md"), format!("```\n{table}```\n")).map_err(io)?;
                let json = serde_json::to_string_pretty(&rows).map_err(|e| CliError::Usage(e.to_string()))?;
                std::fs::write(dir.join("stability.json"), json).map_err(io)?;
            }
            let failed = rows.iter().filter(|r| r.gating && !r.pass).count();
            println!("{} rows, {failed} default-scheme failures", rows.len());
            Ok(failed == 0)
        }
        Command::Png { input, output, exposure } => {
            let image = brume_cli::image_io::read_exr(&input)?;
            brume_cli::image_io::write_png(&output, &image, |p| {
                brume_cli::image_io::tonemap(p.map(|v| v * exposure))
            })?;
            Ok(true)
        }
        Command::Compare { a, b, diff_png, scene } => {
            let (s, t) = brume_cli::compare::compare_dirs(&a, &b, diff_png.as_deref())?;
            println!(
                "{:<22} {:>14} {:>12} {:>12} {:>12}",
                "", "relative RMSE", "mean ratio", "p99 |diff|", "max |diff|"
            );
            let row = |name: &str, x: &brume_cli::compare::Stats| {
                println!(
                    "{name:<22} {:>14.4e} {:>12.6} {:>12.4e} {:>12.4e}",
                    x.relative_rmse, x.mean_ratio, x.p99_abs, x.max_abs
                )
            };
            row("inscatter S", &s);
            row("transmittance", &t);
            if let Some(path) = scene {
                let scene = brume_scene::Scene::load(&path)?;
                let read = |d: &PathBuf, f: &str| brume_cli::image_io::read_exr(&d.join(f));
                let c = brume_cli::compare::comparison(
                    &scene.fog,
                    (&read(&a, "inscatter.exr")?, &read(&a, "transmittance.exr")?),
                    (&read(&b, "inscatter.exr")?, &read(&b, "transmittance.exr")?),
                )?;
                row("S outside light cores", &c.inscatter_outside_cores);
                if let Some(cores) = &c.inscatter_cores {
                    row("S in light cores", cores);
                }
                row("T outside silhouettes", &c.transmittance_outside_silhouettes);
                println!(
                    "light cores: {:.2}% of pixels; silhouettes: {:.2}% of pixels",
                    100.0 * c.core_fraction,
                    100.0 * c.silhouette_fraction
                );
            }
            Ok(true)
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
