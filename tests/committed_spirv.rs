//! The SPIR-V committed in crates/brume-shaders/spirv/ (what an engine builds with, no
//! shaderc needed) is exactly what shaders_hlsl/ compiles to (this crate builds
//! brume-shaders with `compile-hlsl`). `BRUME_REGEN_SPIRV=1` rewrites it instead.
use brume_tests::root;

#[test]
fn committed_spirv_is_what_the_hlsl_compiles_to() {
    let dir = root().join("crates/brume-shaders/spirv");
    let regen = std::env::var("BRUME_REGEN_SPIRV").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for (name, _, bytes) in brume_shaders::MODULES {
        let path = dir.join(format!("{name}.spv"));
        if regen {
            std::fs::write(&path, bytes).expect("write spirv/");
        } else if std::fs::read(&path).ok().as_deref() != Some(*bytes) {
            stale.push(name.to_string());
        }
    }
    let names: Vec<String> = brume_shaders::MODULES.iter().map(|(n, _, _)| format!("{n}.spv")).collect();
    for entry in std::fs::read_dir(&dir).expect("spirv/ exists").flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        if !names.contains(&file) {
            if regen {
                std::fs::remove_file(entry.path()).expect("remove a stale module");
            } else {
                stale.push(format!("{file} (no such entry point)"));
            }
        }
    }
    assert!(
        stale.is_empty(),
        "crates/brume-shaders/spirv/ is out of date for {stale:?}: run \
         BRUME_REGEN_SPIRV=1 cargo test -p brume-tests --test committed_spirv"
    );
}
