//! Compiles every entry point in `shaders_hlsl/` (files named `*.cs.hlsl`, `*.vs.hlsl`,
//! `*.ps.hlsl`, in any sub-folder) to SPIR-V in OUT_DIR and writes `modules.rs`, a table of
//! the results. Include files (`*.hlsli`) live in `shaders_hlsl/include/`. Cargo re-runs
//! this script whenever anything under `shaders_hlsl/` changes.
use std::path::{Path, PathBuf};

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

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let root = manifest.join("../../shaders_hlsl");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed={}", root.display());
    let include = vec![root.join("include")];
    let mut files = Vec::new();
    entry_points(&root, &mut files);
    let mut table = String::from("/// (name, stage, SPIR-V bytes) for every entry point.\npub static MODULES: &[(&str, &str, &[u8])] = &[\n");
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
                table.push_str(&format!(
                    "    ({name:?}, \"{stage:?}\", include_bytes!({:?})),\n",
                    spv.display().to_string()
                ));
            }
            Err(e) => failures.push(e.to_string()),
        }
    }
    if !failures.is_empty() {
        // A panic message is what cargo shows; each failure names its file and line.
        panic!("{} shader(s) failed to compile:\n{}", failures.len(), failures.join("\n"));
    }
    table.push_str("];\n");
    std::fs::write(out_dir.join("modules.rs"), table).expect("OUT_DIR is writable");
}
