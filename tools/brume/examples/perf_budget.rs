//! A host's own automated perf-budget test, in a few lines: render a scene for some
//! frames, check every pass against a budget table (here a generous absolute one; a real
//! project keeps one per target device), fail loudly when over.
//!
//! `cargo run --release -p brume-cli --example perf_budget`
use brume_cli::render::RenderOptions;
use brume_profiler::Budgets;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = brume_scene::Scene::load("assets/scenes/box_sun.toml".as_ref())?;
    // A table counts every scope the fog records (here: the lighting on its own, the
    // rest together), so its total is the whole fog's; check_budgets refuses one that
    // leaves a pass out or names a scope no pass records.
    let rest: Vec<String> = brume_fog::Pass::all_scopes()
        .filter(|s| *s != "density_lighting")
        .map(|s| format!("{s:?}"))
        .collect();
    let budgets = Budgets::parse(
        &format!(
            r#"
        [[device]]
        name = "any device, generous"   # absolute: no calibration_ms
        match = "*"
        total_ms = 2000.0
        [[device.pass]]
        name = "lighting"
        ms = 1000.0
        scopes = ["density_lighting"]
        [[device.pass]]
        name = "the rest"
        ms = 1000.0
        scopes = [{}]
        "#,
            rest.join(", ")
        ),
        "perf_budget example",
    )?;
    brume_fog::check_budgets(&budgets, "perf_budget example")?;
    let opts =
        RenderOptions { width: Some(320), height: Some(180), frames: 6, budgets, ..Default::default() };
    let (_, report) = brume_cli::budget::check(&scene, &opts)?;
    print!("{report}");
    assert!(report.within(), "over budget");
    Ok(())
}
