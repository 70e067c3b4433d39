//! Small, checked edits of SPIR-V modules.
use crate::{Error, Result};

const OP_CAPABILITY: u32 = 17;
const OP_TYPE_IMAGE: u32 = 25;
const CAPABILITY_STORAGE_IMAGE_WRITE_WITHOUT_FORMAT: u32 = 56;

/// Declares every storage image of `words` with format Unknown (and adds the
/// StorageImageWriteWithoutFormat capability), so the shader can write any colour format
/// the device supports for storage. glslang gives every `RWTexture2D<float4>` the Rgba32f
/// format and ignores `[[vk::image_format]]`; a view of another format would then not
/// match. Needs the `shaderStorageImageWriteWithoutFormat` feature, and the shader must
/// not read those images (reads would need the read-without-format feature too).
pub fn storage_images_without_format(words: &[u32]) -> Result<Vec<u32>> {
    if words.len() < 5 || words[0] != 0x0723_0203 {
        return Err(Error::Invalid("not a SPIR-V module (magic number)".into()));
    }
    let mut out = words.to_vec();
    let mut i = 5;
    let mut changed = false;
    while i < out.len() {
        let count = (out[i] >> 16) as usize;
        let op = out[i] & 0xffff;
        if count == 0 || i + count > out.len() {
            return Err(Error::Invalid(format!("malformed SPIR-V instruction at word {i}")));
        }
        // OpTypeImage: result, sampled type, dim, depth, arrayed, ms, sampled, format.
        if op == OP_TYPE_IMAGE && count >= 9 && out[i + 7] == 2 {
            out[i + 8] = 0;
            changed = true;
        }
        i += count;
    }
    if changed {
        out.splice(5..5, [(2 << 16) | OP_CAPABILITY, CAPABILITY_STORAGE_IMAGE_WRITE_WITHOUT_FORMAT]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_image_format_becomes_unknown_and_the_capability_is_declared() {
        // header, OpTypeImage %1 %2 2D 0 0 0 sampled=2 Rgba32f(1), a sampled image left alone
        let module = vec![
            0x0723_0203,
            0x0001_0000,
            0,
            10,
            0,
            (9 << 16) | 25,
            1,
            2,
            1,
            0,
            0,
            0,
            2,
            1,
            (9 << 16) | 25,
            3,
            2,
            1,
            0,
            0,
            0,
            1,
            0,
        ];
        let out = storage_images_without_format(&module).unwrap();
        assert_eq!(&out[5..7], &[(2 << 16) | 17, 56]);
        assert_eq!(out[7 + 8], 0, "storage image format");
        assert_eq!(out[16 + 7], 1, "sampled image untouched");
        assert!(storage_images_without_format(&[1, 2, 3]).is_err());
        assert!(storage_images_without_format(&[0x0723_0203, 0, 0, 0, 0, (9 << 16) | 25, 1]).is_err());
    }
}
