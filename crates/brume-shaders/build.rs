//! Writes `modules.rs`, the table of every entry point's SPIR-V, into OUT_DIR.
//!
//! - Default: the committed modules in `spirv/` (`NAME.STAGE.spv`), so building Brume needs
//!   no shaderc or glslang. `BRUME_REGEN_SPIRV=1 cargo test -p brume-tests --test
//!   committed_spirv` rewrites them from the HLSL.
//! - Feature `compile-hlsl`: every entry point in `shaders_hlsl/` (files named `*.cs.hlsl`,
//!   `*.vs.hlsl`, `*.ps.hlsl`, in any sub-folder; includes in `shaders_hlsl/include/`)
//!   compiled to SPIR-V in OUT_DIR; Cargo re-runs this whenever anything there changes.
use std::path::{Path, PathBuf};

fn stage_of(name: &str) -> Option<&'static str> {
    [(".cs", "Compute"), (".vs", "Vertex"), (".ps", "Pixel")]
        .iter()
        .find(|(suffix, _)| name.ends_with(suffix))
        .map(|(_, stage)| *stage)
}

fn row(name: &str, stage: &str, spv: &Path) -> String {
    format!("    ({name:?}, {stage:?}, include_bytes!({:?})),\n", spv.display().to_string())
}

#[cfg(feature = "compile-hlsl")]
fn entry_points(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(read) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = read.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            entry_points(&path, out);
        } else if path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(brume_shaderc::Stage::from_file_name)
            .is_some()
        {
            out.push(path);
        }
    }
}

#[cfg(feature = "compile-hlsl")]
fn modules(manifest: &Path, out_dir: &Path) -> String {
    let root = manifest.join("../../shaders_hlsl");
    println!("cargo:rerun-if-changed={}", root.display());
    let include = vec![root.join("include")];
    let mut files = Vec::new();
    entry_points(&root, &mut files);
    let mut table = String::new();
    let mut failures = Vec::new();
    for file in &files {
        let file_name = file.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let stage = brume_shaderc::Stage::from_file_name(file_name).expect("filtered above");
        let name = file_name.trim_end_matches(".hlsl").to_string();
        match brume_shaderc::compile_hlsl(file, stage, &include) {
            Ok(compiled) => {
                for dep in &compiled.dependencies {
                    println!("cargo:rerun-if-changed={}", dep.display());
                }
                let bytes: Vec<u8> = compiled.words.iter().flat_map(|w| w.to_le_bytes()).collect();
                let spv = out_dir.join(format!("{name}.spv"));
                std::fs::write(&spv, bytes).expect("OUT_DIR is writable");
                table.push_str(&row(&name, stage_of(&name).unwrap_or("Compute"), &spv));
            }
            Err(e) => failures.push(e.to_string()),
        }
    }
    if !failures.is_empty() {
        // A panic message is what cargo shows; each failure names its file and line.
        panic!("{} shader(s) failed to compile:\n{}", failures.len(), failures.join("\n"));
    }
    table
}

#[cfg(not(feature = "compile-hlsl"))]
fn modules(manifest: &Path, _out_dir: &Path) -> String {
    let dir = manifest.join("spirv");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("crates/brume-shaders/spirv/ holds the committed SPIR-V")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "spv"))
        .collect();
    files.sort();
    let mut table = String::new();
    for spv in &files {
        let name = spv.file_stem().and_then(|n| n.to_str()).unwrap_or_default();
        if let Some(stage) = stage_of(name) {
            table.push_str(&row(name, stage, spv));
        }
    }
    table
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut table = String::from("/// (name, stage, SPIR-V bytes) for every entry point.\npub static MODULES: &[(&str, &str, &[u8])] = &[\n");
    table.push_str(&modules(&manifest, &out_dir));
    table.push_str("];\n");
    std::fs::write(out_dir.join("modules.rs"), table).expect("OUT_DIR is writable");
}
