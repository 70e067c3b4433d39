//! `brume budget` exit codes: 0 within budget, 1 over, 2 on error (a malformed budget
//! file, a missing scene). `cargo test budget` runs it.
use std::process::Command;

fn brume(args: &[&str]) -> (i32, String) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let out = Command::new(env!("CARGO_BIN_EXE_brume")).current_dir(root).args(args).output().expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn budget_exit_codes_within_over_and_error() {
    let dir = std::env::temp_dir().join(format!("brume-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    // Every scope the fog records: a table must count them all (brume_fog::check_budgets).
    let every = "'fog_constants', 'shadow_downsample', 'shadow_blur_x', 'shadow_blur_y', \
                 'extinction_volume', 'depth_tiles', 'depth_tiles_dilate', 'light_bins', 'light_paths', \
                 'density_lighting', 'temporal', 'scatter', 'sun_columns', 'apply', 'ray_march'";
    let table = |ms: f64, scopes: &str| {
        format!("[[device]]\nname = 'test'\nmatch = '*'\ntotal_ms = {ms}\n[[device.pass]]\nname = 'all'\nms = {ms}\nscopes = [{scopes}]\n")
    };
    let generous = dir.join("generous.toml");
    let tight = dir.join("tight.toml");
    let broken = dir.join("broken.toml");
    let typo = dir.join("typo.toml");
    std::fs::write(&generous, table(1e6, every)).unwrap();
    std::fs::write(&tight, table(1e-6, every)).unwrap();
    std::fs::write(&broken, "[[device]]\nname = \n").unwrap();
    std::fs::write(&typo, table(1e6, &every.replace("'scatter'", "'scater'"))).unwrap();
    let scene = "assets/scenes/box_sun.toml";
    let common = ["--frames", "2", "--width", "64", "--height", "36"];
    let run = |budget: &std::path::Path| {
        let mut args = vec!["budget", scene, "--budget", budget.to_str().unwrap()];
        args.extend(common);
        brume(&args)
    };
    let (code, out) = run(&generous);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("ok") && !out.contains("OVER"), "{out}");
    let (code, out) = run(&tight);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("OVER"), "{out}");
    let (code, out) = run(&broken);
    assert_eq!(code, 2, "{out}");
    assert!(out.contains("broken.toml"), "the error names the file: {out}");
    let (code, out) = run(&typo);
    assert_eq!(code, 2, "a scope no pass records is an error: {out}");
    assert!(out.contains("typo.toml") && out.contains("scater"), "{out}");
    let (code, out) = brume(&["budget", "no/such/scene.toml"]);
    assert_eq!(code, 2, "{out}");
}
