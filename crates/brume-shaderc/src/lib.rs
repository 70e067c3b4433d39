//! HLSL → SPIR-V compilation, used by `brume-shaders`' build script (and by anything that
//! recompiles shaders at run time).
//!
//! Data flow: an `.hlsl` file on disk → [`compile_hlsl`] (shaderc with glslang's HLSL front
//! end, SPIR-V 1.3 for Vulkan 1.3, includes resolved against the file's folder and the
//! include folders) → SPIR-V words, each descriptor variable named after its HLSL
//! declaration (names.rs) so pipelines bind by name. Errors name the file and line.

#![warn(missing_docs)]

mod names;

use std::path::{Path, PathBuf};

/// The pipeline stage a shader file is compiled for; taken from its name
/// (`*.cs.hlsl`, `*.vs.hlsl`, `*.ps.hlsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Compute shader.
    Compute,
    /// Vertex shader.
    Vertex,
    /// Pixel (fragment) shader.
    Pixel,
}

impl Stage {
    /// The stage a file name implies, or `None` for a file that is not an entry point.
    pub fn from_file_name(name: &str) -> Option<Stage> {
        if name.ends_with(".cs.hlsl") {
            Some(Stage::Compute)
        } else if name.ends_with(".vs.hlsl") {
            Some(Stage::Vertex)
        } else if name.ends_with(".ps.hlsl") {
            Some(Stage::Pixel)
        } else {
            None
        }
    }
}

/// A failed compilation: the message from glslang, which starts with `file:line:`.
#[derive(Debug, thiserror::Error)]
pub enum ShaderError {
    /// The file could not be read.
    #[error("cannot read shader {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// glslang rejected the source.
    #[error("shader {path} failed to compile:\n{message}")]
    Compile {
        /// The file.
        path: PathBuf,
        /// glslang's messages, each `file:line: error: ...`.
        message: String,
    },
    /// shaderc could not be set up.
    #[error("shaderc is unavailable: {0}")]
    Unavailable(String),
}

/// What [`compile_hlsl`] produced.
pub struct Compiled {
    /// SPIR-V words.
    pub words: Vec<u32>,
    /// Every file the module was built from (the source and its includes), for
    /// rebuild tracking.
    pub dependencies: Vec<PathBuf>,
    /// Warnings glslang printed, if any.
    pub warnings: String,
}

/// Compiles one HLSL entry point (`main`) to SPIR-V 1.3 for Vulkan 1.3.
///
/// `include_dirs` are searched after the including file's own folder.
pub fn compile_hlsl(path: &Path, stage: Stage, include_dirs: &[PathBuf]) -> Result<Compiled, ShaderError> {
    let source =
        std::fs::read_to_string(path).map_err(|source| ShaderError::Io { path: path.to_owned(), source })?;
    let compiler = shaderc::Compiler::new().map_err(|e| ShaderError::Unavailable(e.to_string()))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| ShaderError::Unavailable(e.to_string()))?;
    options.set_source_language(shaderc::SourceLanguage::HLSL);
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_3 as u32);
    // StructuredBuffer comes out as BufferBlock, which SPIR-V 1.4+ forbids.
    options.set_target_spirv(shaderc::SpirvVersion::V1_3);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    // No debug info: it embeds the absolute paths of the source and its includes, so the
    // SPIR-V would differ between checkouts and the committed modules could never match.
    // (Compile errors still name file and line: those come from glslang's diagnostics.)
    let deps = std::sync::Arc::new(std::sync::Mutex::new(vec![path.to_owned()]));
    let deps_cb = deps.clone();
    let dirs = include_dirs.to_vec();
    options.set_include_callback(move |requested, _kind, requester, _depth| {
        let requester_dir = Path::new(requester).parent().map(Path::to_path_buf).unwrap_or_default();
        let candidates = std::iter::once(requester_dir).chain(dirs.iter().cloned());
        for dir in candidates {
            let candidate = dir.join(requested);
            if let Ok(content) = std::fs::read_to_string(&candidate) {
                if let Ok(mut d) = deps_cb.lock() {
                    d.push(candidate.clone());
                }
                return Ok(shaderc::ResolvedInclude {
                    resolved_name: candidate.display().to_string(),
                    content,
                });
            }
        }
        Err(format!("include \"{requested}\" not found (from {requester})"))
    });
    let kind = match stage {
        Stage::Compute => shaderc::ShaderKind::Compute,
        Stage::Vertex => shaderc::ShaderKind::Vertex,
        Stage::Pixel => shaderc::ShaderKind::Fragment,
    };
    let name = path.display().to_string();
    let artifact = compiler
        .compile_into_spirv(&source, kind, &name, "main", Some(&options))
        .map_err(|e| ShaderError::Compile { path: path.to_owned(), message: e.to_string() })?;
    // The descriptor variables' names, from the source as the compiler saw it.
    let preprocessed = compiler
        .preprocess(&source, &name, "main", Some(&options))
        .map_err(|e| ShaderError::Compile { path: path.to_owned(), message: e.to_string() })?;
    let declared = names::declared_bindings(&preprocessed.as_text());
    let dependencies = deps.lock().map(|d| d.clone()).unwrap_or_default();
    Ok(Compiled {
        words: names::name_descriptor_variables(artifact.as_binary(), &declared),
        dependencies,
        warnings: artifact.get_warning_messages(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compile_error_names_file_and_line() {
        let dir = std::env::temp_dir().join(format!("brume-shaderc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("broken.cs.hlsl");
        std::fs::write(&file, "[numthreads(1,1,1)]\nvoid main() {\n  float x = undefined_thing;\n}\n")
            .unwrap();
        let err = compile_hlsl(&file, Stage::Compute, &[]).err().expect("must fail");
        let text = err.to_string();
        assert!(text.contains("broken.cs.hlsl"), "{text}");
        assert!(text.contains(":3:"), "line number missing: {text}");
    }

    #[test]
    fn stage_from_name() {
        assert_eq!(Stage::from_file_name("a.cs.hlsl"), Some(Stage::Compute));
        assert_eq!(Stage::from_file_name("a.ps.hlsl"), Some(Stage::Pixel));
        assert_eq!(Stage::from_file_name("a.hlsli"), None);
    }
}
