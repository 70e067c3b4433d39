//! How far the CPU reference is from converged on a scene: the reference at its default
//! node counts against one at twice every count, S outside the light cores and T outside
//! silhouettes (what `brume compare --scene` judges). The reference is the ruler of
//! docs/report.md; a scene whose reference moves by more than the froxels' error cannot
//! be judged with it.
//!
//! `cargo run --release -p brume-cli --example reference_convergence -- assets/scenes/lamp_in_smoke.toml [W H]`
use brume_cli::compare::comparison;
use brume_cli::reference::to_rgb;
use brume_reference::{render, ReferenceOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: reference_convergence SCENE.toml [W H]")?;
    let w: u32 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(320);
    let h: u32 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(180);
    let scene = brume_scene::Scene::load(std::path::Path::new(&path))?.with_size(w, h);
    let base = ReferenceOptions::default();
    let doubled = ReferenceOptions {
        sun_nodes: 2 * base.sun_nodes,
        visibility_samples: 2 * base.visibility_samples,
        light_nodes: 2 * base.light_nodes,
        light_panels: 2 * base.light_panels,
        medium_nodes: 2 * base.medium_nodes,
    };
    for (name, opts) in [("halved", base.halved()), ("doubled", doubled)] {
        let a = render(&scene, w, h, &base, None);
        let b = render(&scene, w, h, &opts, None);
        let c = comparison(
            &scene.fog,
            (&to_rgb(w, h, &a.inscatter), &to_rgb(w, h, &a.transmittance)),
            (&to_rgb(w, h, &b.inscatter), &to_rgb(w, h, &b.transmittance)),
        )?;
        println!(
            "default against {name}: S outside cores {:.3e} (all pixels {:.3e}), T outside silhouettes {:.3e}",
            c.inscatter_outside_cores.relative_rmse,
            c.inscatter.relative_rmse,
            c.transmittance_outside_silhouettes.relative_rmse
        );
        for (k, (v, _)) in c.inscatter_volumes.iter().enumerate() {
            if let Some(v) = v {
                println!("  S over volume {k}: {:.3e} (mean ratio {:.4})", v.relative_rmse, v.mean_ratio);
            }
        }
    }
    Ok(())
}
