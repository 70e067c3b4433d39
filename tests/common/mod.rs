//! Helpers shared by the integration tests: scenes from text, validated renders.
use brume_cli::render::{render, RenderOptions, RenderResult};
use brume_scene::Scene;
use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scene from TOML text (relative paths resolve against assets/scenes/).
pub fn scene(text: &str) -> Scene {
    Scene::parse(text, &root().join("assets/scenes/test.toml")).expect("test scene parses")
}

/// Renders with validation and synchronization validation on; fails on any error.
pub fn render_validated(scene: &Scene, width: u32, height: u32, frames: u32) -> RenderResult {
    let r = render(
        scene,
        &RenderOptions {
            width: Some(width),
            height: Some(height),
            frames,
            validation: true,
            ..Default::default()
        },
    )
    .expect("render succeeds");
    assert!(r.validation, "validation was not enabled");
    assert_eq!(r.validation_errors, 0, "validation errors during the render");
    r
}

/// Relative RMSE of `a` against `b` (all channels), and the maximum relative error where
/// |b| > `floor`.
pub fn errors(a: &[[f32; 3]], b: &[[f64; 3]], floor: f64) -> (f64, f64) {
    let mut sq = 0.0;
    let mut mean = 0.0;
    let mut max_rel: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            let d = x[c] as f64 - y[c];
            sq += d * d;
            mean += y[c].abs();
            if y[c].abs() > floor {
                max_rel = max_rel.max(d.abs() / y[c].abs());
            }
        }
    }
    let n = (a.len() * 3) as f64;
    ((sq / n).sqrt() / (mean / n), max_rel)
}
