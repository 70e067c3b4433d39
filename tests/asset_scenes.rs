//! Every scene in assets/scenes renders with zero validation errors and finite outputs.
use brume_tests::{render_validated, root};

#[test]
fn every_asset_scene_renders_clean_and_finite() {
    let dir = root().join("assets/scenes");
    let mut count = 0;
    let mut entries: Vec<_> =
        std::fs::read_dir(&dir).expect("assets/scenes").filter_map(|e| e.ok()).map(|e| e.path()).collect();
    entries.sort();
    for path in entries.into_iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
        let scene = brume_scene::Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let r = render_validated(&scene, 96, 54, 2);
        for (name, img) in
            [("inscatter", &r.inscatter), ("transmittance", &r.transmittance), ("final", &r.final_color)]
        {
            assert!(
                img.pixels.iter().flatten().all(|v| v.is_finite() && *v >= 0.0),
                "{}: {name} has a non-finite or negative value",
                path.display()
            );
        }
        assert!(
            r.transmittance.pixels.iter().flatten().all(|&t| t <= 1.0 + 1e-6),
            "{}: T > 1",
            path.display()
        );
        assert!(r.passes.iter().any(|p| p.name == "scatter"), "timings list the passes");
        budget_counts_the_whole_fog(&r, &path.display().to_string());
        count += 1;
    }
    assert!(count >= 1, "no scenes found");
}

/// The budget's total is the fog's: every scope the fog timed is in a row of the table.
fn budget_counts_the_whole_fog(r: &brume_cli::render::RenderResult, what: &str) {
    let fog: Vec<_> = r.passes.iter().filter(|p| p.owner == "fog").collect();
    let fog_ms: f64 = fog.iter().map(|p| p.gpu_ms.median).sum();
    let b = r.budget.as_ref().expect("the AC4 table matches any device");
    assert!(
        (b.total.measured_ms - fog_ms).abs() <= 1e-9 * fog_ms.max(1e-3),
        "{what}: budget total {} ms, the fog's passes {fog_ms} ms",
        b.total.measured_ms
    );
    for p in fog {
        assert!(p.budget_ms.is_some(), "{what}: {} has no budget row", p.name);
    }
}

/// The same with the passes the default scene does not run: the ray march, temporal
/// reprojection, the extinction volume (noise), the ESM filter.
#[test]
fn the_budget_counts_the_march_temporal_and_media_passes() {
    let scenes = root().join("assets/scenes");
    let load = |name: &str| brume_scene::Scene::load(&scenes.join(name)).expect("scene");
    let opts = |frames| brume_cli::render::RenderOptions {
        width: Some(96),
        height: Some(54),
        frames,
        ..Default::default()
    };
    let march = brume_cli::render::render(
        &load("default.toml"),
        &brume_cli::render::RenderOptions {
            ray_march: Some(brume_fog::RayMarchSettings { steps: 8, jitter: false }),
            ..opts(2)
        },
    )
    .expect("march");
    assert!(march.passes.iter().any(|p| p.name == "ray_march"));
    budget_counts_the_whole_fog(&march, "default.toml, march");
    let mut noise = load("noise_fog.toml");
    noise.fog.settings.temporal = Some(0.9);
    noise.fog.settings.sun_shadow_filter = brume_fog::SunShadowFilter::Esm;
    let t = brume_cli::render::render(&noise, &opts(3)).expect("temporal");
    for pass in ["temporal", "extinction_volume", "shadow_blur_x"] {
        assert!(t.passes.iter().any(|p| p.name == pass), "{pass} ran: {:?}", t.plan.passes);
    }
    budget_counts_the_whole_fog(&t, "noise_fog.toml, temporal, ESM");
}
