//! Debian 12's shaderc needs glslang and SPIRV-Tools linked beside it: its shared
//! library leaves their symbols undefined, and `shaderc_combined.a` (chosen by the
//! `prefer-static-linking` feature) is built without them. See docs/toolchain.md.
fn main() {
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
    println!("cargo:rustc-link-search=native=/usr/lib/x86_64-linux-gnu");
    println!("cargo:rerun-if-changed=build.rs");
}
