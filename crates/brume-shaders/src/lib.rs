//! The SPIR-V of every HLSL entry point in `shaders_hlsl/`.
//!
//! Data flow: by default the committed modules in `spirv/` (so an engine builds Brume
//! without shaderc or glslang); with the `compile-hlsl` feature (the CLI and the tests turn
//! it on), `shaders_hlsl/**/*.{cs,vs,ps}.hlsl` → build.rs (brume-shaderc) → OUT_DIR/*.spv.
//! Either way → [`MODULES`] → [`spirv`] hands a pass its words by name (the file name
//! without `.hlsl`, e.g. `"fog_scatter.cs"`). A test checks that `spirv/` is what the HLSL
//! compiles to; `BRUME_REGEN_SPIRV=1 cargo test -p brume-tests --test committed_spirv`
//! rewrites it. Live shader reload (`brume demo`) hands freshly compiled modules to the
//! plugin and host it makes next as a [`ShaderSet`]: per plugin, not process-wide, so two
//! plugins in one process can run different shaders.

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

/// Modules that replace built-in ones by name (live shader reload), for whatever is made
/// with the set; the empty set (the default) is the built-in modules.
///
/// ```
/// let mut modules = std::collections::BTreeMap::new();
/// modules.insert("smoke_fill.cs".to_string(), vec![0x0723_0203, 0, 0, 1, 0]);
/// let set = brume_shaders::ShaderSet::new(modules);
/// assert_eq!(set.spirv("smoke_fill.cs").map(|w| w.len()), Some(5));
/// assert_eq!(set.spirv("smoke_spec.cs"), brume_shaders::spirv("smoke_spec.cs"));
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShaderSet {
    modules: std::collections::BTreeMap<String, Vec<u32>>,
}

impl ShaderSet {
    /// These modules in place of the built-in ones of the same names.
    pub fn new(modules: std::collections::BTreeMap<String, Vec<u32>>) -> ShaderSet {
        ShaderSet { modules }
    }

    /// The words of entry point `name`: this set's, else the built-in module.
    pub fn spirv(&self, name: &str) -> Option<Vec<u32>> {
        self.modules.get(name).cloned().or_else(|| spirv(name))
    }

    /// Modules the set replaces.
    pub fn len(&self) -> usize {
        self.modules.len()
    }

    /// Whether it replaces none (the built-in modules).
    pub fn is_empty(&self) -> bool {
        self.modules.is_empty()
    }
}

/// Reinterprets little-endian SPIR-V bytes as words.
fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}
