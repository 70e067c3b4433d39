//! Writing a render's outputs: inscatter.exr, transmittance.exr, final.exr, final.png,
//! timings.json.
use crate::image_io::{tonemap, write_exr, write_png};
use crate::render::RenderResult;
use crate::{LabError, Result};
use std::path::Path;

/// The timings.json document.
pub fn timings_json(r: &RenderResult, resolution: [u32; 3], size: [u32; 2]) -> serde_json::Value {
    serde_json::json!({
        "device": r.device,
        "volume_resolution": resolution,
        "output_size": size,
        "timed_frames": r.timed_frames,
        "passes": r.passes,
        "total_gpu_ms": r.total_gpu_ms,
        "host_gpu_ms": r.host_gpu_ms,
        "validation": r.validation,
        "validation_errors": r.validation_errors,
        "plan": r.plan,
        "pipelines_created_after_warm_up": r.pipelines_created_after_warm_up,
        "hitches": r.hitches.iter().map(|h| serde_json::json!({
            "shader": h.shader, "variant": h.variant, "ms": h.ms, "frame": h.frame,
        })).collect::<Vec<_>>(),
        "record_cpu_us": r.record_cpu_us,
        "calibration_ms": r.calibration_ms,
        "budget": r.budget,
        "memory": r.memory.map(|(warm, end)| serde_json::json!({
            "warm": warm.to_json(),
            "end": end.to_json(),
            "resident_growth_bytes_per_frame": crate::soak::growth_per_frame(&warm, &end, |m| m.process.resident),
            "peak_growth_bytes_per_frame": crate::soak::growth_per_frame(&warm, &end, |m| m.process.peak),
        })),
    })
}

/// Writes the Chrome trace JSON to `path` and the CSV beside it (`.csv`).
pub fn write_trace(path: &Path, r: &RenderResult) -> Result<()> {
    let io =
        |p: &Path, e: std::io::Error| LabError::Io { path: p.display().to_string(), problem: e.to_string() };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    }
    std::fs::write(path, r.trace.chrome_trace_json(&r.device)).map_err(|e| io(path, e))?;
    let csv = path.with_extension("csv");
    std::fs::write(&csv, r.trace.csv()).map_err(|e| io(&csv, e))
}

/// Writes every output of a render into `dir` (created if missing).
pub fn write_render(dir: &Path, r: &RenderResult, resolution: [u32; 3]) -> Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| LabError::Io { path: dir.display().to_string(), problem: e.to_string() })?;
    // S and T are absent when the plugin was made without debug outputs.
    if r.inscatter.width > 0 {
        write_exr(&dir.join("inscatter.exr"), &r.inscatter)?;
        write_exr(&dir.join("transmittance.exr"), &r.transmittance)?;
    }
    write_exr(&dir.join("final.exr"), &r.final_color)?;
    write_png(&dir.join("final.png"), &r.final_color, tonemap)?;
    let json = timings_json(r, resolution, [r.final_color.width, r.final_color.height]);
    let path = dir.join("timings.json");
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| LabError::Io { path: path.display().to_string(), problem: e.to_string() })?;
    std::fs::write(&path, text)
        .map_err(|e| LabError::Io { path: path.display().to_string(), problem: e.to_string() })
}

/// Adds `key: value` to `dir/timings.json`.
pub fn add_to_timings(dir: &Path, key: &str, value: serde_json::Value) -> Result<()> {
    let path = dir.join("timings.json");
    let err = |problem: String| LabError::Io { path: path.display().to_string(), problem };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    let mut json: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    json[key] = value;
    let text = serde_json::to_string_pretty(&json).map_err(|e| err(e.to_string()))?;
    std::fs::write(&path, text).map_err(|e| err(e.to_string()))
}
