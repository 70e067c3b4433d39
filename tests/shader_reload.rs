//! Live shader reload (`brume demo --shaders DIR`): on a copy of shaders_hlsl/, an edit
//! that does not compile is reported with its file and changes nothing; an edit that
//! compiles comes back as a `ShaderSet`, and a plugin made with it runs it while one made
//! without keeps the built-in modules (the set is per plugin, not process-wide).
use brume_cli::shader_reload::{Reload, ShaderWatcher};
use brume_tests::root;
use std::path::Path;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for e in std::fs::read_dir(from).expect("read").flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).expect("copy");
        }
    }
}

/// One frame of `scene` through a new host and fog plugin made with `shaders`: S read back.
fn render_s(scene: &brume_scene::Scene, shaders: &brume_fog::ShaderSet) -> Vec<[f32; 3]> {
    let mut gpu = brume_tests::HeadlessFog::with_shaders(scene, [64, 36], 1, shaders);
    gpu.submit(&scene.fog);
    let s = gpu.inscatter();
    gpu.finish();
    s.pixels
}

#[test]
fn shader_reload_keeps_the_last_good_shaders_and_takes_new_ones() {
    let dir = std::env::temp_dir().join(format!("brume-shaders-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&root().join("shaders_hlsl"), &dir);
    let mut watcher = ShaderWatcher::new(&dir);
    assert_eq!(watcher.poll(), None, "nothing changed yet");
    let scene = brume_scene::Scene::load(&root().join("assets/scenes/box_sun.toml"))
        .expect("scene")
        .with_size(64, 36);
    let built_in = brume_fog::ShaderSet::default();
    let before = render_s(&scene, &built_in);

    // A broken edit: reported with the file, and nothing changes.
    let apply = dir.join("fog_apply.cs.hlsl");
    let good = std::fs::read_to_string(&apply).expect("apply");
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&apply, format!("{good}\nthis is not HLSL\n")).expect("write");
    match watcher.poll() {
        Some(Reload::Failed(e)) => assert!(e.contains("fog_apply.cs.hlsl"), "{e}"),
        other => panic!("expected a compile error, got {other:?}"),
    }
    assert_eq!(render_s(&scene, &built_in), before, "the last good shaders keep running");

    // A good edit: apply writes twice the in-scatter into the debug S.
    std::thread::sleep(std::time::Duration::from_millis(20));
    let doubled = good.replace(
        "out_inscatter[id.xy] = float4(f.inscatter, 1.0);",
        "out_inscatter[id.xy] = float4(2.0 * f.inscatter, 1.0);",
    );
    assert_ne!(doubled, good, "the edit applies");
    std::fs::write(&apply, doubled).expect("write");
    let shaders = match watcher.poll() {
        Some(Reload::Compiled(set)) => set,
        other => panic!("expected a reload, got {:?}", other.map(|_| "a failure")),
    };
    assert!(shaders.len() >= 10, "{} entry points", shaders.len());
    let after = render_s(&scene, &shaders);
    let (mut worst, mut lit) = (0.0f32, 0);
    for (a, b) in after.iter().zip(&before) {
        for c in 0..3 {
            if b[c] > 1e-6 {
                lit += 1;
                worst = worst.max((a[c] - 2.0 * b[c]).abs() / b[c]);
            }
        }
    }
    assert!(lit > 1000 && worst < 1e-5, "S did not double: {worst} over {lit}");
    // Per plugin: one made without the set still runs the built-in modules.
    assert_eq!(render_s(&scene, &built_in), before, "the set is the new plugin's, not the process's");
    let _ = std::fs::remove_dir_all(&dir);
}
