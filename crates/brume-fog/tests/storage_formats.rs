//! glslang declares storage-image formats from the HLSL element type (it ignores
//! `[[vk::image_format]]`); the plugin creates its storage images to match. This reads
//! every OpTypeImage of every fog shader and checks the declared storage formats are the
//! ones the plugin allocates: Rgba32f for the float4 volumes and outputs, R32f for the
//! exponential shadow map.
const RGBA32F: u32 = 1;
const R32F: u32 = 3;

/// (dimensionality, format) of every storage image type in a module.
fn storage_images(words: &[u32]) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    let mut i = 5; // after the header
    while i < words.len() {
        let (count, opcode) = ((words[i] >> 16) as usize, words[i] & 0xffff);
        if count == 0 {
            break;
        }
        // OpTypeImage: result, sampled type, Dim, Depth, Arrayed, MS, Sampled, Format
        if opcode == 25 && count >= 9 && words[i + 7] == 2 {
            out.push((words[i + 3], words[i + 8]));
        }
        i += count;
    }
    out
}

#[test]
fn declared_storage_formats_match_the_resources() {
    let mut seen = 0;
    for name in
        ["fog_shadow_downsample.cs", "fog_shadow_blur.cs", "fog_inject.cs", "fog_scatter.cs", "fog_apply.cs"]
    {
        let words = brume_shaders::spirv(name).expect("built");
        for (dim, format) in storage_images(&words) {
            // Dim 1 = 2D, 2 = 3D. 3D volumes and 2D outputs are RGBA32F; the ESM is R32F.
            let ok = match dim {
                2 => format == RGBA32F,
                1 => format == RGBA32F || (format == R32F && name.contains("shadow")),
                _ => false,
            };
            assert!(ok, "{name}: storage image dim {dim} declared with format {format}");
            seen += 1;
        }
    }
    // One type per module: glslang shares a type between variables of the same kind.
    assert_eq!(seen, 5, "storage image types in the five fog shaders");
}
