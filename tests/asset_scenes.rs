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
        count += 1;
    }
    assert!(count >= 1, "no scenes found");
}
