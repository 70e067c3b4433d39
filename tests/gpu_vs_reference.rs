//! `brume render` (GPU, validation on) against the CPU reference on every asset scene,
//! with bounds set from what was measured.
use brume_cli::compare::stats;
use brume_cli::image_io::RgbImage;
use brume_reference::{render as reference, ReferenceOptions};
use brume_tests::{render_validated, root};

fn rgb(w: u32, h: u32, v: &[[f64; 3]]) -> RgbImage {
    RgbImage { width: w, height: h, pixels: v.iter().map(|p| p.map(|x| x as f32)).collect() }
}

/// (scene, S relative RMSE bound, S mean-ratio range, T relative RMSE bound).
///
/// Measured on lavapipe at 96x54, volume as in the scene, 1024² cascades:
/// - default.toml: S relative RMSE 0.191, mean ratio 1.107, T relative RMSE 5.7e-3. The
///   bias is the exponential shadow map's prefilter footprint, which widens the shafts
///   through the 1.2 m slits (0.57 / 0.30 / 0.18 RMSE at 512 / 1024 / 2048 cascades on the
///   sun-only variant at 160x90); the reference's own half-node change is 2.8e-3.
/// - height_fog.toml: S relative RMSE 0.115 (mostly the unresolved peak where the point
///   light is in view; p99 |diff| 0.019), mean ratio 1.0035, T relative RMSE 4.3e-4.
const CASES: &[(&str, f64, (f64, f64), f64)] =
    &[("default.toml", 0.25, (0.97, 1.15), 0.01), ("height_fog.toml", 0.18, (0.97, 1.04), 1.5e-3)];

#[test]
fn gpu_agrees_with_the_reference_within_measured_bounds() {
    let (w, h) = (96, 54);
    for &(name, s_bound, (lo, hi), t_bound) in CASES {
        let scene = brume_scene::Scene::load(&root().join("assets/scenes").join(name))
            .expect("scene")
            .with_size(w, h);
        let gpu = render_validated(&scene, w, h, 1);
        let r = reference(&scene, w, h, &ReferenceOptions::default(), None);
        let s = stats(&gpu.inscatter, &rgb(w, h, &r.inscatter)).expect("same size");
        let t = stats(&gpu.transmittance, &rgb(w, h, &r.transmittance)).expect("same size");
        eprintln!(
            "{name}: S rRMSE {:.4} ratio {:.4} p99 {:.3e}; T rRMSE {:.2e}",
            s.relative_rmse, s.mean_ratio, s.p99_abs, t.relative_rmse
        );
        assert!(s.relative_rmse < s_bound, "{name}: S relative RMSE {}", s.relative_rmse);
        assert!((lo..hi).contains(&s.mean_ratio), "{name}: S mean ratio {}", s.mean_ratio);
        assert!(t.relative_rmse < t_bound, "{name}: T relative RMSE {}", t.relative_rmse);
    }
}
