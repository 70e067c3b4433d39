//! The SPIR-V of every HLSL entry point in `shaders_hlsl/`, compiled by this crate's build
//! script (see `brume-shaderc`).
//!
//! Data flow: `shaders_hlsl/**/*.{cs,vs,ps}.hlsl` → build.rs → OUT_DIR/*.spv → [`MODULES`]
//! → [`spirv`] hands a pass its words by name (the file name without `.hlsl`, e.g.
//! `"fog_scatter.cs"`). Editing any file under `shaders_hlsl/` rebuilds this crate.

#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/modules.rs"));

/// The SPIR-V words of the entry point `name` (file name without `.hlsl`), or `None`.
///
/// ```
/// let words = brume_shaders::spirv("smoke_fill.cs").expect("built in");
/// assert_eq!(words[0], 0x0723_0203); // the SPIR-V magic number
/// ```
pub fn spirv(name: &str) -> Option<Vec<u32>> {
    MODULES.iter().find(|(n, _, _)| *n == name).map(|(_, _, bytes)| words(bytes))
}

/// Reinterprets little-endian SPIR-V bytes as words.
fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}
