//! `brume reference`: the CPU reference of a scene, with its error estimate.
use crate::image_io::{write_exr, RgbImage};
use crate::{LabError, Result};
use brume_reference::{estimate, render, ErrorEstimate, ReferenceImage, ReferenceOptions};
use brume_scene::Scene;
use std::path::Path;
use std::time::Instant;

/// A reference render with its re-run at half the nodes.
pub struct ReferenceRun {
    /// The full-node image.
    pub image: ReferenceImage,
    /// Change against the half-node re-run.
    pub error: ErrorEstimate,
    /// Wall time of the full render, seconds.
    pub seconds: f64,
    /// Wall time of the half-node re-run, seconds.
    pub half_seconds: f64,
    /// The node counts.
    pub options: ReferenceOptions,
}

/// Renders the reference and its half-node estimate, with a progress line once a render
/// has taken more than a second.
pub fn run(
    scene: &Scene,
    width: u32,
    height: u32,
    options: &ReferenceOptions,
    show_progress: bool,
) -> ReferenceRun {
    let progress_for = |label: &'static str, start: Instant| {
        move |rows: usize| {
            // After the first second, about every 5% of the rows.
            let step = (height as usize / 20).max(1);
            if show_progress
                && start.elapsed().as_secs_f64() > 1.0
                && (rows.is_multiple_of(step) || rows == height as usize)
            {
                eprint!("\r{label}: {rows}/{height} rows");
            }
        }
    };
    let start = Instant::now();
    let p = progress_for("reference", start);
    let image = render(scene, width, height, options, Some(&p));
    let seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let p = progress_for("half-node estimate", start);
    let half = render(scene, width, height, &options.halved(), Some(&p));
    let half_seconds = start.elapsed().as_secs_f64();
    if show_progress && seconds + half_seconds > 1.0 {
        eprintln!();
    }
    ReferenceRun { error: estimate(&image, &half), image, seconds, half_seconds, options: *options }
}

/// A reference image channel (f64) as an f32 RGB image.
pub fn to_rgb(w: u32, h: u32, v: &[[f64; 3]]) -> RgbImage {
    RgbImage { width: w, height: h, pixels: v.iter().map(|p| p.map(|x| x as f32)).collect() }
}

/// Writes inscatter.exr, transmittance.exr and reference.json.
pub fn write(dir: &Path, scene: &Scene, run: &ReferenceRun) -> Result<()> {
    let io = |e: std::io::Error| LabError::Io { path: dir.display().to_string(), problem: e.to_string() };
    std::fs::create_dir_all(dir).map_err(io)?;
    let (w, h) = (run.image.width, run.image.height);
    write_exr(&dir.join("inscatter.exr"), &to_rgb(w, h, &run.image.inscatter))?;
    write_exr(&dir.join("transmittance.exr"), &to_rgb(w, h, &run.image.transmittance))?;
    let lights: Vec<_> = scene
        .fog
        .lights
        .iter()
        .enumerate()
        .filter(|(_, l)| l.atmosphere)
        .map(|(i, _)| serde_json::json!({ "light": i, "sampling": "equiangular", "panels": run.options.light_panels, "nodes_per_panel": run.options.light_nodes }))
        .collect();
    let json = serde_json::json!({
        "size": [w, h],
        "nodes": {
            "sun": { "sampling": "camera extinction (u = 1 - T), panels of optical depth <= 1", "nodes_per_panel": run.options.sun_nodes, "visibility_samples_per_panel": run.options.visibility_samples },
            "lights": lights,
            "ambient": "exact",
        },
        "error_estimate": run.error,
        "error_estimate_method": "re-run at half the nodes; the change between the two",
        "seconds": run.seconds,
        "half_node_seconds": run.half_seconds,
        "threads": rayon_threads(),
    });
    let path = dir.join("reference.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap_or_default()).map_err(io)
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}
