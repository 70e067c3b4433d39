//! The `brume` binary end to end: render, reference and compare write what they promise.
use std::path::PathBuf;
use std::process::Command;

fn brume() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brume"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("brume-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scene() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/default.toml")
}

#[test]
fn render_writes_every_output_and_timings() {
    let out = tmp("render");
    let status = brume()
        .args(["render"])
        .arg(scene())
        .arg("--out")
        .arg(&out)
        .args(["--width", "64", "--height", "36", "--frames", "3", "--validation"])
        .output()
        .expect("run brume");
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    for f in ["inscatter.exr", "transmittance.exr", "final.exr", "final.png", "timings.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(t["device"].as_str().is_some_and(|d| !d.is_empty()));
    assert_eq!(t["validation_errors"], 0);
    assert_eq!(t["timed_frames"], 2, "timings cover the frames after the first");
    let passes = t["passes"].as_array().expect("passes");
    // The default sun filter (PCF) reads the raw cascades: no ESM passes.
    assert!(passes.iter().all(|p| p["name"] != "shadow_downsample"), "ESM pass ran under PCF");
    for name in ["sun_cascades", "density_lighting", "scatter", "apply"] {
        let p = passes.iter().find(|p| p["name"] == name).unwrap_or_else(|| panic!("{name} missing"));
        assert!(p["gpu_ms"]["median"].as_f64().is_some_and(|m| m > 0.0), "{name}: {p}");
        assert!(p["queue"].is_string());
    }
    assert!(t["total_gpu_ms"]["median"].as_f64().is_some_and(|m| m > 0.0));
    let s = brume_cli::image_io::read_exr(&out.join("inscatter.exr")).unwrap();
    assert_eq!((s.width, s.height), (64, 36));
}

#[test]
fn reference_and_compare() {
    let (r, g) = (tmp("ref"), tmp("gpu"));
    let ok = |c: &mut Command| {
        let o = c.output().expect("run");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    ok(brume().arg("reference").arg(scene()).arg("--out").arg(&r).args(["--width", "48", "--height", "27"]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(r.join("reference.json")).unwrap()).unwrap();
    assert!(json["error_estimate"]["inscatter_relative_rms"].is_number() && json["seconds"].is_number());
    ok(brume()
        .arg("render")
        .arg(scene())
        .arg("--out")
        .arg(&g)
        .args(["--width", "48", "--height", "27", "--frames", "1"]));
    let diff = g.join("diff.png");
    let text = ok(brume().arg("compare").arg(&g).arg(&r).arg("--diff-png").arg(&diff));
    assert!(text.contains("relative RMSE") && text.contains("inscatter S"), "{text}");
    assert!(diff.is_file());
}

#[test]
fn bad_input_is_a_clear_error_and_a_failure_exit() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "format = 1\n[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, 0.0]\n")
        .unwrap();
    let o = brume().arg("render").arg(&bad).arg("--out").arg(dir.join("o")).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml") && err.contains("camera.look_at"), "{err}");
    let o =
        brume().arg("render").arg(dir.join("missing.toml")).arg("--out").arg(dir.join("o")).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
}
