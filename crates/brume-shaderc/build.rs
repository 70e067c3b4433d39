//! Debian 12's shaderc needs glslang and SPIRV-Tools linked beside it: its shared
//! library leaves their symbols undefined, and `shaderc_combined.a` (chosen by the
//! `prefer-static-linking` feature) is built without them. See docs/toolchain.md.
//!
//! Where the static libraries are: `BRUME_GLSLANG_LIB_DIR` if set, else the library
//! folder pkg-config gives for glslang (and SPIRV-Tools), else Debian's multiarch folder.
fn lib_dirs() -> Vec<String> {
    println!("cargo:rerun-if-env-changed=BRUME_GLSLANG_LIB_DIR");
    if let Ok(dir) = std::env::var("BRUME_GLSLANG_LIB_DIR") {
        return vec![dir];
    }
    let mut dirs = Vec::new();
    for lib in ["glslang", "SPIRV-Tools"] {
        if let Ok(found) = pkg_config::Config::new().cargo_metadata(false).probe(lib) {
            for d in found.link_paths {
                let d = d.display().to_string();
                if !dirs.contains(&d) {
                    dirs.push(d);
                }
            }
        }
    }
    if dirs.is_empty() {
        let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_else(|_| "x86_64".into());
        dirs.push(format!("/usr/lib/{arch}-linux-gnu"));
    }
    dirs
}

fn main() {
    for dir in lib_dirs() {
        println!("cargo:rustc-link-search=native={dir}");
    }
    for lib in [
        "glslang",
        "SPIRV",
        "MachineIndependent",
        "GenericCodeGen",
        "OSDependent",
        "OGLCompiler",
        "HLSL",
        "glslang-default-resource-limits",
        "SPIRV-Tools-opt",
        "SPIRV-Tools",
    ] {
        println!("cargo:rustc-link-lib=static={lib}");
    }
    println!("cargo:rustc-link-lib=dylib=stdc++");
    println!("cargo:rerun-if-changed=build.rs");
}
