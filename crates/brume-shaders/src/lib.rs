//! The SPIR-V of every HLSL entry point in `shaders_hlsl/`.
//!
//! Data flow: by default the committed modules in `spirv/` (so an engine builds Brume
//! without shaderc or glslang); with the `compile-hlsl` feature (the CLI and the tests turn
//! it on), `shaders_hlsl/**/*.{cs,vs,ps}.hlsl` → build.rs (brume-shaderc) → OUT_DIR/*.spv.
//! Either way → [`MODULES`] → [`spirv`] hands a pass its words by name (the file name
//! without `.hlsl`, e.g. `"fog_scatter.cs"`). A test checks that `spirv/` is what the HLSL
//! compiles to; `BRUME_REGEN_SPIRV=1 cargo test -p brume-tests --test committed_spirv`
//! rewrites it. Live shader reload (`brume demo`) puts freshly compiled modules in a
//! process-wide override table ([`set_overrides`]) that [`spirv`] consults first; pipelines
//! made after that use them.

#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/modules.rs"));

/// The SPIR-V words of the entry point `name` (file name without `.hlsl`), or `None`.
///
/// ```
/// let words = brume_shaders::spirv("smoke_fill.cs").expect("built in");
/// assert_eq!(words[0], 0x0723_0203); // the SPIR-V magic number
/// ```
pub fn spirv(name: &str) -> Option<Vec<u32>> {
    if let Some(words) = OVERRIDES.read().ok().and_then(|o| o.get(name).cloned()) {
        return Some(words);
    }
    MODULES.iter().find(|(n, _, _)| *n == name).map(|(_, _, bytes)| words(bytes))
}

/// Modules that replace the built-in ones, by name (live shader reload).
static OVERRIDES: std::sync::RwLock<std::collections::BTreeMap<String, Vec<u32>>> =
    std::sync::RwLock::new(std::collections::BTreeMap::new());

/// Replaces the whole override table: from now on [`spirv`] returns these words for these
/// names (and the built-in modules for the rest). An empty table restores the built-ins.
pub fn set_overrides(modules: std::collections::BTreeMap<String, Vec<u32>>) {
    if let Ok(mut o) = OVERRIDES.write() {
        *o = modules;
    }
}

/// The override table as it is now (to restore it if a reload fails).
pub fn overrides() -> std::collections::BTreeMap<String, Vec<u32>> {
    OVERRIDES.read().map(|o| o.clone()).unwrap_or_default()
}

/// Reinterprets little-endian SPIR-V bytes as words.
fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}
