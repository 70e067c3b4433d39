//! `brume render` (GPU, validation on, default settings) against the CPU reference at
//! 320×180 on every asset scene. In-scatter is judged outside the light cores (pixels
//! whose ray passes within 2° of a light, where the 1/r² spike makes an all-pixel RMSE a
//! measure of a few pixels) and transmittance outside the reference's silhouettes (where
//! no froxel grid coarser than the pixels can follow an edge); both are printed whole too.
//! Twice: one exact frame with temporal reprojection off (the deterministic nodes), and
//! the default, temporal on with one node per cell per frame, after 8 still frames.
use brume_cli::compare::comparison;
use brume_cli::reference::to_rgb;
use brume_reference::{render as reference, ReferenceOptions};
use brume_tests::{render_validated, root};

/// (scene, bound on S relative RMSE outside the light cores, S mean-ratio range, the
/// exact frame's S error in docs/report.md). The acceptance bounds are box 1%, god
/// rays 12%, shadowed point lights 10%, dense layer 15%; the bounds here sit just above
/// what was measured on lavapipe (docs/report.md), so a regression fails even inside the
/// acceptance bound. Temporal, after 8 still frames: within 1.1x of the exact frame's
/// docs/report.md number ("Pay per cell once"), the same mean-ratio range.
const CASES: &[(&str, f64, (f64, f64), f64)] = &[
    ("box_sun.toml", 0.010, (0.995, 1.005), 0.0092), // ratio 1.0002
    // 1.13% since the sun edges and 2048² cascades (docs/sun-edges.md); 1.81% before.
    ("god_rays.toml", 0.015, (0.98, 1.02), 0.0181), // 0.998
    ("shadowed_lights.toml", 0.015, (0.99, 1.01), 0.0116), // 1.0001
    ("dense_layer.toml", 0.06, (0.98, 1.02), 0.0419), // 1.0006
    ("default.toml", 0.035, (0.98, 1.02), 0.0239),  // 1.0015
    ("height_fog.toml", 0.008, (0.99, 1.01), 0.0050), // 0.998
    // "Truth in the hard places": a lamp inside sharp dense smoke, a spot-lit volume, the
    // sun through a third volume (the volumes' chords in closed form).
    // Exact frame 0.0096 since the near lights, the volumes' exact edges, the cells cut at
    // volume faces and the froxels' local source along each pixel's own ray (4.06% before;
    // 0.0406 stays "Pay per cell once"'s baseline). The bound, 1%, is HARD_SMOKE.
    ("lamp_in_smoke.toml", 0.015, (0.98, 1.02), 0.0406), // 1.0003
];
/// The light cores' mean ratio (pixels within 2° of a light), every scene with one: the
/// near lights (docs/light-cores.md) took shadowed_lights from 0.909 to 0.991 and
/// dense_layer from 0.884 to 0.996.
const CORES: (f64, f64) = (0.95, 1.05);
/// "Truth in the hard places" on lamp_in_smoke.toml, exact frame: T's absolute RMSE over
/// every pixel (measured 2.9e-4) and the fraction of pixels off by more than 0.02
/// (measured 0), and S over the spot-lit box's pixels (volume 1, measured 0.98%).
const HARD_T_RMSE: f64 = 0.002;
const HARD_T_OFF: f64 = 0.003;
const HARD_LIT_VOLUME: f64 = 0.03;
/// ... and S outside the cores there, on the exact frame and after 8 still frames
/// (measured 0.96% and 0.92%; 1.12% and 1.16% before the volume source, docs/richer-media.md,
/// and the volume cells' strata under temporal reprojection, docs/temporal.md).
const HARD_SMOKE: f64 = 0.01;
/// The reference's own half-node change (all pixels) that a scene's ruler may have:
/// 1e-3, except where a lamp sits inside dense smoke; there the default reference moves by
/// 0.32% outside the cores when every node count is doubled, against the froxels' 4%
/// (`cargo run --release -p brume-cli --example reference_convergence`).
fn ruler_bound(name: &str) -> f64 {
    if name == "lamp_in_smoke.toml" {
        0.03
    } else {
        1e-3
    }
}
/// "Truth in the hard places": god_rays.toml after 16 still frames (measured 1.13%, the
/// issue's bound 1.2%).
const SHAFTS_AFTER_16: f64 = 0.012;
/// Still frames temporal reprojection accumulates before it is compared.
const TEMPORAL_FRAMES: u32 = 8;
/// Transmittance relative RMSE outside silhouettes, every scene (measured ≤ 1.7e-3).
const T_BOUND: f64 = 0.005;

#[test]
fn gpu_agrees_with_the_reference_on_every_asset_scene() {
    let (w, h) = (320, 180);
    let mut failures = Vec::new();
    for &(name, s_bound, (lo, hi), exact) in CASES {
        let temporal = brume_scene::Scene::load(&root().join("assets/scenes").join(name))
            .expect("scene")
            .with_size(w, h);
        assert!(temporal.fog.settings.temporal.is_some(), "{name}: temporal is on by default");
        let mut scene = temporal.clone();
        scene.fog.settings.temporal = None;
        let gpu = render_validated(&scene, w, h, 1);
        let accumulated = render_validated(&temporal, w, h, TEMPORAL_FRAMES);
        let opts = ReferenceOptions::default();
        let r = reference(&scene, w, h, &opts, None);
        // The ruler first: its own half-node change stays below 1e-3 relative RMS.
        let est = brume_reference::estimate(&r, &reference(&scene, w, h, &opts.halved(), None));
        if est.inscatter_relative_rms >= ruler_bound(name) {
            failures.push(format!("{name}: reference half-node change {est:?}"));
        }
        let truth = (to_rgb(w, h, &r.inscatter), to_rgb(w, h, &r.transmittance));
        let against_truth = |out: &brume_cli::render::RenderResult| {
            comparison(&scene.fog, (&out.inscatter, &out.transmittance), (&truth.0, &truth.1))
                .expect("same size")
        };
        let c = against_truth(&gpu);
        let s = &c.inscatter_outside_cores;
        let t = &c.transmittance_outside_silhouettes;
        eprintln!(
            "{name}: S rRMSE {:.4} (all pixels {:.4}), ratio {:.4}; cores {:.2}% ratio {}; \
             T rRMSE {:.2e} (all {:.2e}, silhouettes {:.2}%)",
            s.relative_rmse,
            c.inscatter.relative_rmse,
            s.mean_ratio,
            100.0 * c.core_fraction,
            c.inscatter_cores.map(|x| format!("{:.3}", x.mean_ratio)).unwrap_or("-".into()),
            t.relative_rmse,
            c.transmittance.relative_rmse,
            100.0 * c.silhouette_fraction
        );
        if s.relative_rmse >= s_bound {
            failures.push(format!("{name}: S relative RMSE {} >= {s_bound}", s.relative_rmse));
        }
        if !(lo..hi).contains(&s.mean_ratio) {
            failures.push(format!("{name}: S mean ratio {} outside {lo}..{hi}", s.mean_ratio));
        }
        if t.relative_rmse >= T_BOUND {
            failures.push(format!("{name}: T relative RMSE {} >= {T_BOUND}", t.relative_rmse));
        }
        if let Some(cores) = &c.inscatter_cores {
            if !(CORES.0..CORES.1).contains(&cores.mean_ratio) {
                failures
                    .push(format!("{name}: light cores' mean ratio {} outside {CORES:?}", cores.mean_ratio));
            }
        }
        if name == "lamp_in_smoke.toml" {
            let lit = c.inscatter_volumes.get(1).and_then(|(v, _)| *v).map(|v| v.relative_rmse);
            eprintln!(
                "{name}: T RMSE {:.2e}, {:.3}% of pixels off by more than 0.02; S over the lit volume {lit:?}",
                c.transmittance.rmse,
                100.0 * c.transmittance.off_fraction
            );
            if c.transmittance.rmse >= HARD_T_RMSE || c.transmittance.off_fraction > HARD_T_OFF {
                failures.push(format!("{name}: T {:?}", c.transmittance));
            }
            if !lit.is_some_and(|e| e < HARD_LIT_VOLUME) {
                failures.push(format!("{name}: S over the lit volume {lit:?}"));
            }
            if s.relative_rmse >= HARD_SMOKE {
                failures.push(format!("{name}: S relative RMSE {} >= {HARD_SMOKE}", s.relative_rmse));
            }
        }
        // At most a few percent of pixels may be set aside as cores or silhouettes.
        if c.core_fraction > 0.02 || c.silhouette_fraction > 0.1 {
            failures
                .push(format!("{name}: {} cores, {} silhouettes", c.core_fraction, c.silhouette_fraction));
        }
        let ct = against_truth(&accumulated);
        let (st, tt) = (&ct.inscatter_outside_cores, &ct.transmittance_outside_silhouettes);
        eprintln!(
            "{name}, temporal after {TEMPORAL_FRAMES} still frames: S rRMSE {:.4} ({:.2}x the exact \
             frame's {exact}), ratio {:.4}; T rRMSE {:.2e}",
            st.relative_rmse,
            st.relative_rmse / exact,
            st.mean_ratio,
            tt.relative_rmse
        );
        // Measured 0.73x (shadowed_lights) to 1.02x (box_sun) after 8 frames.
        if st.relative_rmse >= 1.1 * exact {
            failures.push(format!("{name}: temporal S relative RMSE {} >= 1.1 x {exact}", st.relative_rmse));
        }
        if !(lo..hi).contains(&st.mean_ratio) {
            failures.push(format!("{name}: temporal S mean ratio {} outside {lo}..{hi}", st.mean_ratio));
        }
        if tt.relative_rmse >= T_BOUND {
            failures.push(format!("{name}: temporal T relative RMSE {} >= {T_BOUND}", tt.relative_rmse));
        }
        if name == "lamp_in_smoke.toml" && st.relative_rmse >= HARD_SMOKE {
            failures.push(format!("{name}: temporal S relative RMSE {} >= {HARD_SMOKE}", st.relative_rmse));
        }
        if name == "god_rays.toml" {
            let e16 =
                against_truth(&render_validated(&temporal, w, h, 16)).inscatter_outside_cores.relative_rmse;
            eprintln!("{name}, temporal after 16 still frames: S rRMSE {e16:.4}");
            if e16 >= SHAFTS_AFTER_16 {
                failures.push(format!("{name}: S relative RMSE after 16 frames {e16} >= {SHAFTS_AFTER_16}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
