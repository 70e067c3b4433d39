//! `brume report` end to end on a small scene at small sizes: every configuration of the
//! quick sweep timed and measured against the cached reference, the files written, the
//! Pareto front consistent, the march converging with its steps, the reference cache hit
//! on a second run. `cargo test report` runs it.
use brume_cli::report::{self, ReportOptions, CSV_HEADER};
use std::path::PathBuf;

const SCENE: &str = "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 3.0, -20.0]\nwidth = 96\nheight = 54\n\
    [fog]\nfar = 60.0\n[medium]\nscattering = [0.03, 0.03, 0.03]\nabsorption = [0.01, 0.01, 0.01]\nanisotropy = 0.5\n\
    bounds = { min = [-20.0, 0.0, -40.0], max = [20.0, 12.0, -4.0] }\n\
    [sun]\ndirection_to_sun = [0.3, 0.5, -0.81]\nilluminance = [4.0, 4.0, 4.0]\nshadows = false\n\
    [[light]]\nkind = \"point\"\nposition = [3.0, 3.0, -12.0]\nintensity = [20.0, 10.0, 5.0]\nrange = 15.0\n";

#[test]
fn report_quick_sweep_writes_a_consistent_report_and_caches_the_reference() {
    let dir = std::env::temp_dir().join(format!("brume-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let scene_path = dir.join("small.toml");
    std::fs::write(&scene_path, SCENE).expect("scene");
    let out = dir.join("out");
    let opts = ReportOptions {
        timing_size: [128, 72],
        error_size: [72, 40],
        frames: 2,
        progress: false,
        ..ReportOptions::new(true, &out)
    };
    let t0 = std::time::Instant::now();
    let rows = report::run(std::slice::from_ref(&scene_path), &opts).expect("report");
    let first = t0.elapsed();
    report::write(&out, &rows, &opts).expect("write");
    let scene = brume_scene::Scene::load(&scene_path).expect("scene");
    assert_eq!(rows.len(), report::sweep(&scene, true).len());
    for r in &rows {
        assert!(r.gpu_ms > 0.0 && r.gpu_ms.is_finite(), "{}: {} ms", r.label, r.gpu_ms);
        assert!(
            r.inscatter.relative_rmse.is_finite() && r.transmittance.relative_rmse.is_finite(),
            "{}",
            r.label
        );
    }
    // The front: no row beats a front row in both; every other row is beaten by one.
    let beats = |a: &report::Row, b: &report::Row| {
        a.gpu_ms <= b.gpu_ms
            && a.inscatter.relative_rmse <= b.inscatter.relative_rmse
            && (a.gpu_ms < b.gpu_ms || a.inscatter.relative_rmse < b.inscatter.relative_rmse)
    };
    for r in &rows {
        let beaten = rows.iter().any(|o| beats(o, r));
        assert_eq!(r.pareto, !beaten, "{}", r.label);
    }
    // Along the front, more time buys less error; the fastest and the most accurate rows
    // are on it, and so is a froxel configuration (the product's claim, on real data).
    let mut front: Vec<&report::Row> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    for w in front.windows(2) {
        assert!(
            w[1].inscatter.relative_rmse < w[0].inscatter.relative_rmse,
            "{} then {}",
            w[0].label,
            w[1].label
        );
    }
    let fastest = rows.iter().min_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms)).expect("rows");
    let best = rows
        .iter()
        .min_by(|a, b| a.inscatter.relative_rmse.total_cmp(&b.inscatter.relative_rmse))
        .expect("rows");
    assert!(fastest.pareto && best.pareto, "{} / {}", fastest.label, best.label);
    assert!(front.iter().any(|r| r.config.method == "froxel"), "no froxel row on the front");
    // The march converges with its steps; Riemann is worse than the exact integral.
    let err =
        |label: &str| rows.iter().find(|r| r.label == label).map(|r| r.inscatter.relative_rmse).expect(label);
    assert!(err("march 128") < err("march 8"), "{} vs {}", err("march 128"), err("march 8"));
    assert!(err("froxel 160x90x64 riemann") > err("froxel 160x90x64"));
    // The files.
    let csv = std::fs::read_to_string(out.join("report.csv")).expect("csv");
    assert_eq!(csv.lines().next(), Some(CSV_HEADER));
    assert_eq!(csv.lines().count(), rows.len() + 1);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("json"))
            .expect("parses");
    assert_eq!(json["rows"].as_array().map(|a| a.len()), Some(rows.len()));
    let md = std::fs::read_to_string(out.join("report.md")).expect("md");
    assert!(md.contains("★") && md.contains("under  1%"), "{md}");
    let svg = std::fs::read_to_string(out.join("error_vs_time.svg")).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("Pareto front"), "the plot has its legend");
    let png = std::fs::read(out.join("error_vs_time.png")).expect("png");
    assert!(png.len() > 10_000 && png.starts_with(&[0x89, b'P', b'N', b'G']));
    // The reference is cached by the scene file: one entry, reused.
    let cached: Vec<PathBuf> =
        std::fs::read_dir(&opts.cache).expect("cache").map(|e| e.unwrap().path()).collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    let (s1, _) =
        report::cached_reference(&scene_path, &scene, opts.error_size, &opts.cache).expect("cached");
    let t1 = std::time::Instant::now();
    let (s2, _) =
        report::cached_reference(&scene_path, &scene, opts.error_size, &opts.cache).expect("cached");
    assert!(t1.elapsed() < first / 4, "the second lookup reads the cache");
    assert_eq!(s1.pixels, s2.pixels);
    // A changed scene file is a new entry.
    std::fs::write(&scene_path, SCENE.replace("anisotropy = 0.5", "anisotropy = 0.4")).expect("scene");
    let changed = brume_scene::Scene::load(&scene_path).expect("scene");
    report::cached_reference(&scene_path, &changed, opts.error_size, &opts.cache).expect("new");
    assert_eq!(std::fs::read_dir(&opts.cache).expect("cache").count(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}
