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

/// The sun shadow filter, as `--sun-shadow-filter` takes it.
#[derive(Clone, Copy, clap::ValueEnum)]
enum FilterArg {
    /// Percentage-closer filtering of the raw cascades.
    Pcf,
    /// Exponential shadow maps (downsampled, blurred).
    Esm,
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
        #[arg(long, default_value_t = 2048)]
        shadow_resolution: u32,
        /// Texels per side of each shadowed light's shadow-map face.
        #[arg(long, default_value_t = 512)]
        light_shadow_resolution: u32,
        /// Override the scene's fog.sun_shadow_filter.
        #[arg(long, value_enum)]
        sun_shadow_filter: Option<FilterArg>,
        /// Record every pass and shader path (the frame plan off), for comparison.
        #[arg(long)]
        full_plan: bool,
        /// The lights' near field off: the froxels take every light whole (as the async
        /// path does), for comparison.
        #[arg(long)]
        no_near_lights: bool,
        /// The sun edges off: the apply blends the froxel columns as they are (as the async
        /// path does), for comparison.
        #[arg(long)]
        no_sun_edges: bool,
        /// The light paths' table off: density + lighting takes the fog volumes' chords on
        /// every light path, for comparison.
        #[arg(long)]
        no_light_paths: bool,
        /// Time apply as an engine runs it (no S and T outputs) against a plain copy of
        /// the same size (`reference_copy`).
        #[arg(long)]
        apply_benchmark: bool,
        /// Write every timed frame's GPU scopes as a Chrome trace (Perfetto,
        /// chrome://tracing) here, and as CSV beside it (same name, .csv).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Budget tables (TOML) for timings.json's budget_ms (default: AC4's, scaled).
        #[arg(long)]
        budget: Option<PathBuf>,
        /// Render with the per-pixel ray march of this many steps instead of the froxels.
        #[arg(long)]
        march: Option<u32>,
        /// With --march: one random offset per pixel instead of step midpoints.
        #[arg(long)]
        jitter: bool,
        /// The fog's compute phase on the async compute queue (the graphics queue when the
        /// device has no other), with timeline semaphores; the early out is left out.
        #[arg(long = "async")]
        async_compute: bool,
        /// The calibration table `brume report` wrote (tools/calibrate.sh), for timings.json's
        /// error_estimate [default: the repository's assets/error_calibration.json].
        #[arg(long)]
        calibration: Option<PathBuf>,
        /// Move the camera along a named path (`pan_turn`: 0.3 m sideways and 1° a frame;
        /// `forward`: 0.3 m a frame along the view) that ends on the scene's view at the
        /// last frame, so `brume reference` of the scene is the truth for it.
        #[arg(long)]
        motion: Option<String>,
        /// Temporal reprojection with this history weight in (0, 1), whatever the scene
        /// says; 0 turns it off (one exact frame, the deterministic nodes). Scenes have it
        /// on at 0.9 unless they set `fog.temporal = false`.
        #[arg(long)]
        temporal: Option<f32>,
        /// Under temporal reprojection, compute half the froxel columns a frame (`true`,
        /// the default) or all of them (`false`), whatever the scene says.
        #[arg(long)]
        checkerboard: Option<bool>,
        /// Compile this shaders_hlsl/ folder at start and render with its modules instead
        /// of the built-in ones, so a shader edit is timed without rebuilding brume.
        #[arg(long)]
        shaders: Option<PathBuf>,
    },
    /// Render a scene and check each pass's median GPU time against the device's budget
    /// table: exits 0 within budget, 1 when any pass or the total is over, 2 on error.
    Budget {
        /// The scene file.
        scene: PathBuf,
        /// Budget tables (TOML); default the built-in AC4 table, scaled by calibration.
        #[arg(long)]
        budget: Option<PathBuf>,
        /// Frames to render (the first is not timed).
        #[arg(long, default_value_t = 8)]
        frames: u32,
        /// Output width (default: the scene's).
        #[arg(long)]
        width: Option<u32>,
        /// Output height (default: the scene's).
        #[arg(long)]
        height: Option<u32>,
        /// Check the per-pixel ray march of this many steps (its `ray_march` row) instead
        /// of the froxel passes.
        #[arg(long)]
        march: Option<u32>,
        /// Temporal reprojection with this history weight; 0 turns it off (as `brume
        /// render --temporal`).
        #[arg(long)]
        temporal: Option<f32>,
    },
    /// Error against run time: sweep the froxel settings and the per-pixel ray march over
    /// the scenes, time each, measure it against the cached CPU reference; writes
    /// report.csv, report.json, report.md and error_vs_time.{svg,png}.
    Report {
        /// Scene files.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// The short sweep at 640x360 (timing) and 288x162 (error): a few minutes a scene.
        #[arg(long)]
        quick: bool,
        /// Output width and height the GPU times are taken at (default 1920x1080; quick 640x360).
        #[arg(long, num_args = 2, value_names = ["W", "H"])]
        timing_size: Option<Vec<u32>>,
    },
    /// A window with the fog and a free-fly camera (WASD, Q/E, right mouse button to look,
    /// wheel for speed; Esc quits).
    Demo {
        /// The scene (default assets/scenes/colonnade.toml).
        scene: Option<PathBuf>,
        /// Save the last frame as PNG here (with --frames).
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Save the last frame as the window shows it, overlay included, as PNG here (with --frames).
        #[arg(long)]
        window_screenshot: Option<PathBuf>,
        /// Frames to render, then exit.
        #[arg(long)]
        frames: Option<u32>,
        /// Window width and height.
        #[arg(long, num_args = 2, value_names = ["W", "H"], default_values_t = [960, 540])]
        size: Vec<u32>,
        /// Validation and synchronization validation on; any error fails the command.
        #[arg(long)]
        validation: bool,
        /// The shaders_hlsl/ folder to watch for live reload (default: ./shaders_hlsl when
        /// it exists). Editing a shader recompiles them all; an error shows in the overlay
        /// and the last good pipelines keep running.
        #[arg(long)]
        shaders: Option<PathBuf>,
        /// Fly the camera along a named path (pan_turn, forward: `render --motion`'s) that
        /// ends on the scene's own view at the last of --frames, instead of by the keys.
        #[arg(long)]
        fly: Option<String>,
    },
    /// Render the CPU float64 reference of a scene (S and T, with an error estimate).
    Reference {
        #[command(flatten)]
        target: SceneArgs,
        /// The frame of the scene's motion whose camera and lights to take (0: the file's
        /// own; what `brume render --frames K+1` ends on).
        #[arg(long, default_value_t = 0)]
        frame: u32,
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
        /// With --scene: the frame of its motion both were rendered at (the light cores
        /// follow moving lights).
        #[arg(long, default_value_t = 0)]
        frame: u32,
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
    /// Render every asset scene (and the march, temporal, async) for many frames without
    /// validation and check that a frame costs no memory (docs/memory.md); exit 1 on growth.
    Soak {
        /// Frames per case (> 50: the first 50 are the warm-up).
        #[arg(long, default_value_t = 300)]
        frames: u32,
        /// Keep each scene's own froxel resolution (default: 40x24x32, which leaks the same).
        #[arg(long)]
        full_volume: bool,
        /// Only the cases whose name contains this.
        #[arg(long)]
        only: Option<String>,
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

/// `--temporal W`: the scene's history weight replaced by W, or temporal reprojection
/// turned off by 0; `None` leaves the scene's own setting.
fn override_temporal(scene: &mut brume_scene::Scene, weight: Option<f32>) {
    if let Some(w) = weight {
        scene.fog.settings.temporal = (w != 0.0).then_some(w);
    }
}

fn run(command: Command) -> Result<ExitCode, CliError> {
    let ok = |good: bool| if good { ExitCode::SUCCESS } else { ExitCode::FAILURE };
    match command {
        Command::Render {
            target: SceneArgs { scene, out, width, height },
            frames,
            validation,
            shadow_resolution,
            light_shadow_resolution,
            sun_shadow_filter,
            full_plan,
            no_near_lights,
            no_sun_edges,
            no_light_paths,
            apply_benchmark,
            trace,
            budget,
            march,
            jitter,
            async_compute,
            calibration,
            motion,
            temporal,
            checkerboard,
            shaders,
        } => {
            let mut scene = brume_scene::Scene::load(&scene)?;
            if let Some(m) = motion {
                scene = brume_cli::motion::along(&scene, &m, frames).ok_or_else(|| {
                    CliError::Usage(format!("--motion {m:?}: the paths are {:?}", brume_cli::motion::PATHS))
                })?;
            }
            override_temporal(&mut scene, temporal);
            if let Some(c) = checkerboard {
                scene.fog.settings.checkerboard = c;
            }
            if let Some(f) = sun_shadow_filter {
                scene.fog.settings.sun_shadow_filter = match f {
                    FilterArg::Pcf => brume_fog::SunShadowFilter::Pcf,
                    FilterArg::Esm => brume_fog::SunShadowFilter::Esm,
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
                no_near_lights,
                no_sun_edges,
                no_light_paths,
                apply_benchmark,
                budgets: brume_cli::budget::budgets(budget.as_deref())?,
                ray_march: march.map(|steps| brume_fog::RayMarchSettings { steps, jitter }),
                async_compute,
                poison_history_at: None,
                shaders: match shaders {
                    None => brume_fog::ShaderSet::default(),
                    Some(dir) => match brume_demo::shader_reload::ShaderWatcher::new(&dir).compile_all() {
                        brume_demo::shader_reload::Reload::Compiled(set) => set,
                        brume_demo::shader_reload::Reload::Failed(e) => {
                            return Err(CliError::Usage(format!("--shaders {}: {e}", dir.display())))
                        }
                    },
                },
            };
            let r = render(&scene, &opts)?;
            output::write_render(&out, &r, scene.fog.settings.resolution)?;
            let want =
                brume_cli::report::config_of(&scene.fog.settings, shadow_resolution, opts.ray_march, frames);
            let path = calibration
                .clone()
                .unwrap_or_else(|| brume_cli::soak::assets_dir().join("error_calibration.json"));
            let table = brume_cli::report::Calibration::load(&path);
            match table {
                // A table named on the command line must be there; the default may not be.
                Err(e) if calibration.is_some() => return Err(e),
                Err(e) => println!("error estimate: none ({e})"),
                Ok(table) => match brume_cli::report::error_estimate(&table, &want) {
                    Some(estimate) => {
                        println!(
                            "error estimate (from {}, {}): S relative RMSE up to {:.2}% on the calibration scenes",
                            path.display(),
                            table.provenance_line(),
                            100.0 * estimate["s_relative_rmse"].as_f64().unwrap_or(f64::NAN)
                        );
                        output::add_to_timings(&out, "error_estimate", estimate)?;
                    }
                    None => {
                        println!("error estimate: none ({} has no row for these settings)", path.display())
                    }
                },
            }
            if let Some(path) = &trace {
                output::write_trace(path, &r)?;
            }
            let [x, y, z] = scene.fog.settings.resolution;
            println!("device: {}", r.device);
            println!(
                "volume {x}x{y}x{z}, output {}x{}, {} timed frame(s)",
                r.final_color.width, r.final_color.height, r.timed_frames
            );
            println!(
                "{:<20} {:<9} {:>10} {:>10} {:>10} {:>10}",
                "pass", "queue", "median ms", "min ms", "max ms", "budget ms"
            );
            for p in &r.passes {
                let budget = p.budget_ms.map(|b| format!("{b:.3}")).unwrap_or_default();
                println!(
                    "{:<20} {:<9} {:>10.3} {:>10.3} {:>10.3} {:>10}",
                    p.name, p.queue, p.gpu_ms.median, p.gpu_ms.min, p.gpu_ms.max, budget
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
            if let Some(b) = &r.budget {
                print!("{b}");
            }
            println!("wrote {}", out.display());
            if let Some(path) = &trace {
                println!("wrote {} (and .csv)", path.display());
            }
            if r.validation {
                println!("validation errors: {}", r.validation_errors);
            }
            Ok(ok(r.validation_errors == 0))
        }
        Command::Budget { scene, budget, frames, width, height, march, temporal } => {
            let mut scene = brume_scene::Scene::load(&scene)?;
            override_temporal(&mut scene, temporal);
            let opts = RenderOptions {
                width,
                height,
                frames: frames.max(2),
                progress: true,
                budgets: brume_cli::budget::budgets(budget.as_deref())?,
                ray_march: march.map(|steps| brume_fog::RayMarchSettings { steps, jitter: false }),
                ..Default::default()
            };
            let (r, report) = brume_cli::budget::check(&scene, &opts)?;
            println!("device: {}, {} timed frame(s)", r.device, r.timed_frames);
            if let Some(c) = r.calibration_ms {
                println!("calibration dispatch: {c:.3} ms (median)");
            }
            print!("{report}");
            Ok(if report.within() { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
        Command::Report { scenes, out, quick, timing_size } => {
            let mut opts = brume_cli::report::ReportOptions::new(quick, &out);
            if let Some(s) = timing_size {
                opts.timing_size = [s[0], s[1]];
            }
            let start = std::time::Instant::now();
            let rows = brume_cli::report::run(&scenes, &opts)?;
            brume_cli::report::write(&out, &rows, &opts)?;
            print!("{}", brume_cli::report::summary(&rows, &opts));
            println!(
                "{} configurations in {:.0} s; wrote {}",
                rows.len(),
                start.elapsed().as_secs_f64(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Demo { scene, screenshot, window_screenshot, frames, size, validation, shaders, fly } => {
            let path = scene.unwrap_or_else(|| PathBuf::from("assets/scenes/colonnade.toml"));
            let mut scene = brume_scene::Scene::load(&path)?;
            let flight = match (&fly, frames) {
                (None, _) => None,
                (Some(_), None) => return Err(CliError::Usage("--fly needs --frames".into())),
                (Some(m), Some(n)) => Some(brume_cli::motion::along(&scene, m, n).ok_or_else(|| {
                    CliError::Usage(format!("--fly {m:?}: the paths are {:?}", brume_cli::motion::PATHS))
                })?),
            };
            if let Some(f) = &flight {
                scene = f.clone();
            }
            let r = brume_cli::demo::run(brume_cli::demo::DemoOptions {
                scene,
                flight,
                size: [size[0].max(1), size[1].max(1)],
                screenshot: screenshot.clone(),
                window_screenshot: window_screenshot.clone(),
                frames,
                validation,
                shader_dir: shaders.or_else(|| Some(PathBuf::from("shaders_hlsl")).filter(|p| p.is_dir())),
            })?;
            println!("{} frames presented, {} validation errors", r.frames, r.validation_errors);
            println!("overlay: {} vertices in the last frame (F1 toggles it)", r.overlay_vertices);
            println!("camera: {:.2} m from where it started", r.flown_m);
            for p in screenshot.iter().chain(&window_screenshot) {
                println!("wrote {}", p.display());
            }
            Ok(ok(r.validation_errors == 0))
        }
        Command::Reference { target: SceneArgs { scene, out, width, height }, frame } => {
            let scene = brume_scene::Scene::load(&scene)?.at_frame(frame);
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
            Ok(ExitCode::SUCCESS)
        }
        Command::Soak { frames, full_volume, only } => {
            let assets = brume_cli::soak::assets_dir();
            let mut failed = Vec::new();
            for case in brume_cli::soak::standard_cases(&assets, frames, !full_volume)? {
                if only.as_ref().is_some_and(|o| !case.name.contains(o.as_str())) {
                    continue;
                }
                let r = brume_cli::soak::run(&case)?;
                println!("{}", r.line());
                if let Err(e) = brume_cli::soak::check(&r) {
                    failed.push(e);
                }
            }
            if !failed.is_empty() {
                eprintln!("memory grows:\n  {}", failed.join("\n  "));
            }
            Ok(ok(failed.is_empty()))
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
            Ok(ok(failed == 0))
        }
        Command::Png { input, output, exposure } => {
            let image = brume_cli::image_io::read_exr(&input)?;
            brume_cli::image_io::write_png(&output, &image, |p| {
                brume_cli::image_io::tonemap(p.map(|v| v * exposure))
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare { a, b, diff_png, scene, frame } => {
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
                let scene = brume_scene::Scene::load(&path)?.at_frame(frame);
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
                for (k, (v, fraction)) in c.inscatter_volumes.iter().enumerate() {
                    if let Some(v) = v {
                        row(&format!("S over volume {k}"), v);
                        println!("  (volume {k}: {:.2}% of pixels, outside the cores)", 100.0 * fraction);
                    }
                }
                println!(
                    "T: RMSE {:.2e}, {:.3}% of pixels off by more than {} (outside silhouettes: {:.2e}, {:.3}%)",
                    t.rmse,
                    100.0 * t.off_fraction,
                    brume_cli::compare::OFF_BY,
                    c.transmittance_outside_silhouettes.rmse,
                    100.0 * c.transmittance_outside_silhouettes.off_fraction
                );
                println!(
                    "light cores: {:.2}% of pixels; silhouettes: {:.2}% of pixels",
                    100.0 * c.core_fraction,
                    100.0 * c.silhouette_fraction
                );
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    let command = Cli::parse().command;
    // `brume budget` keeps 1 for "over budget"; its errors exit 2.
    let error_code = if matches!(command, Command::Budget { .. }) { 2 } else { 1 };
    match run(command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(error_code)
        }
    }
}
