//! Small, checked edits and reflection of SPIR-V modules.
use crate::{Binding, BindingKind, Error, Result};
use std::collections::HashMap;

const OP_NAME: u32 = 5;
const OP_CAPABILITY: u32 = 17;
const OP_TYPE_IMAGE: u32 = 25;
const OP_TYPE_SAMPLER: u32 = 26;
const OP_TYPE_STRUCT: u32 = 30;
const OP_TYPE_POINTER: u32 = 32;
const OP_VARIABLE: u32 = 59;
const OP_DECORATE: u32 = 71;
const DECORATION_BLOCK: u32 = 2;
const DECORATION_BUFFER_BLOCK: u32 = 3;
const DECORATION_BINDING: u32 = 33;
const DECORATION_DESCRIPTOR_SET: u32 = 34;
const STORAGE_UNIFORM_CONSTANT: u32 = 0;
const STORAGE_UNIFORM: u32 = 2;
const STORAGE_STORAGE_BUFFER: u32 = 12;
const DIM_BUFFER: u32 = 5;

/// One resource a shader declares in descriptor set 0: its variable's name in the source
/// and its binding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReflectedBinding {
    /// The variable's name (`OpName`), e.g. `fog_constants` for
    /// `StructuredBuffer<FogConstants> fog_constants`.
    pub name: String,
    /// Its `[[vk::binding(n, 0)]]` and what it holds.
    pub binding: Binding,
}

/// Each instruction of `words` as (opcode, operands), after the header.
fn instructions(words: &[u32]) -> Result<Vec<(u32, &[u32])>> {
    if words.len() < 5 || words[0] != 0x0723_0203 {
        return Err(Error::Invalid("not a SPIR-V module (magic number)".into()));
    }
    let mut out = Vec::new();
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        if count == 0 || i + count > words.len() {
            return Err(Error::Invalid(format!("malformed SPIR-V instruction at word {i}")));
        }
        out.push((words[i] & 0xffff, &words[i + 1..i + count]));
        i += count;
    }
    Ok(out)
}

/// A SPIR-V literal string: UTF-8, packed little-endian, nul-terminated.
fn literal_string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).take_while(|&b| b != 0).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The descriptor-set-0 resources `words` declares, sorted by binding: what a pipeline
/// layout for it needs, so the Rust side never restates the HLSL's binding numbers.
/// Declared resources the shader does not use may be among them. Errors on what a
/// Brume layout cannot hold (storage texel buffers, one binding used twice with two kinds).
pub fn reflect_bindings(words: &[u32]) -> Result<Vec<ReflectedBinding>> {
    let ins = instructions(words)?;
    let mut names: HashMap<u32, String> = HashMap::new();
    let mut binding: HashMap<u32, u32> = HashMap::new();
    let mut set: HashMap<u32, u32> = HashMap::new();
    let mut block: HashMap<u32, u32> = HashMap::new();
    let mut images: HashMap<u32, (u32, u32)> = HashMap::new();
    let mut samplers = Vec::new();
    let mut structs = Vec::new();
    let mut pointers: HashMap<u32, (u32, u32)> = HashMap::new();
    let mut variables = Vec::new();
    for &(op, w) in &ins {
        match (op, w) {
            (OP_NAME, [id, rest @ ..]) => {
                names.insert(*id, literal_string(rest));
            }
            (OP_DECORATE, [id, DECORATION_BINDING, n, ..]) => {
                binding.insert(*id, *n);
            }
            (OP_DECORATE, [id, DECORATION_DESCRIPTOR_SET, n, ..]) => {
                set.insert(*id, *n);
            }
            (OP_DECORATE, [id, d @ (DECORATION_BLOCK | DECORATION_BUFFER_BLOCK), ..]) => {
                block.insert(*id, *d);
            }
            // result, sampled type, dim, depth, arrayed, ms, sampled, format
            (OP_TYPE_IMAGE, [id, _, dim, _, _, _, sampled, ..]) => {
                images.insert(*id, (*dim, *sampled));
            }
            (OP_TYPE_SAMPLER, [id]) => samplers.push(*id),
            (OP_TYPE_STRUCT, [id, ..]) => structs.push(*id),
            (OP_TYPE_POINTER, [id, class, pointee]) => {
                pointers.insert(*id, (*class, *pointee));
            }
            (OP_VARIABLE, [ty, id, class, ..]) => variables.push((*ty, *id, *class)),
            _ => {}
        }
    }
    let mut out: Vec<ReflectedBinding> = Vec::new();
    for (ty, id, class) in variables {
        let Some(&index) = binding.get(&id) else { continue };
        if set.get(&id).copied().unwrap_or(0) != 0 {
            continue;
        }
        let name = names.get(&id).cloned().unwrap_or_else(|| format!("binding {index}"));
        let pointee = pointers.get(&ty).map(|p| p.1).unwrap_or(0);
        let kind = match class {
            STORAGE_UNIFORM_CONSTANT => match images.get(&pointee) {
                Some((DIM_BUFFER, 1)) => BindingKind::UniformTexelBuffer,
                Some((DIM_BUFFER, _)) => {
                    return Err(Error::Invalid(format!("{name}: storage texel buffers are not supported")))
                }
                Some((_, 1)) => BindingKind::SampledImage,
                Some((_, 2)) => BindingKind::StorageImage,
                Some(_) => return Err(Error::Invalid(format!("{name}: an image of unknown use"))),
                None if samplers.contains(&pointee) => BindingKind::Sampler,
                None => return Err(Error::Invalid(format!("{name}: not an image or a sampler"))),
            },
            STORAGE_UNIFORM if structs.contains(&pointee) => match block.get(&pointee) {
                Some(&DECORATION_BUFFER_BLOCK) => BindingKind::StorageBuffer,
                _ => BindingKind::UniformBuffer,
            },
            STORAGE_STORAGE_BUFFER => BindingKind::StorageBuffer,
            _ => return Err(Error::Invalid(format!("{name}: storage class {class} is not a descriptor"))),
        };
        if let Some(other) = out.iter().find(|r| r.binding.index == index) {
            if other.binding.kind != kind {
                return Err(Error::Invalid(format!(
                    "binding {index} is both {:?} ({}) and {kind:?} ({name})",
                    other.binding.kind, other.name
                )));
            }
            continue;
        }
        out.push(ReflectedBinding { name, binding: Binding::new(index, kind) });
    }
    out.sort_by_key(|r| r.binding.index);
    Ok(out)
}
const CAPABILITY_STORAGE_IMAGE_WRITE_WITHOUT_FORMAT: u32 = 56;

/// Declares every storage image of `words` with format Unknown (and adds the
/// StorageImageWriteWithoutFormat capability), so the shader can write any colour format
/// the device supports for storage. glslang gives every `RWTexture2D<float4>` the Rgba32f
/// format and ignores `[[vk::image_format]]`; a view of another format would then not
/// match. Needs the `shaderStorageImageWriteWithoutFormat` feature, and the shader must
/// not read those images (reads would need the read-without-format feature too).
pub fn storage_images_without_format(words: &[u32]) -> Result<Vec<u32>> {
    instructions(words)?;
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

    #[test]
    fn reflection_finds_names_bindings_and_kinds() {
        let name = |s: &str| -> Vec<u32> {
            let mut b = s.as_bytes().to_vec();
            b.resize((b.len() / 4 + 1) * 4, 0);
            b.chunks(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
        };
        let op = |code: u32, operands: &[u32]| -> Vec<u32> {
            let mut v = vec![((operands.len() as u32 + 1) << 16) | code];
            v.extend_from_slice(operands);
            v
        };
        let mut m = vec![0x0723_0203, 0x0001_0300, 0, 40, 0];
        m.extend(op(OP_NAME, &[[10].as_slice(), &name("scene_depth")].concat()));
        m.extend(op(OP_NAME, &[[11].as_slice(), &name("out_q")].concat()));
        m.extend(op(OP_NAME, &[[12].as_slice(), &name("lights")].concat()));
        m.extend(op(OP_NAME, &[[13].as_slice(), &name("linear_clamp")].concat()));
        m.extend(op(OP_NAME, &[[14].as_slice(), &name("light_table")].concat()));
        for (id, b) in [(10, 12), (11, 3), (12, 1), (13, 5), (14, 7)] {
            m.extend(op(OP_DECORATE, &[id, DECORATION_BINDING, b]));
            m.extend(op(OP_DECORATE, &[id, DECORATION_DESCRIPTOR_SET, 0]));
        }
        m.extend(op(OP_DECORATE, &[22, DECORATION_BUFFER_BLOCK]));
        m.extend(op(OP_TYPE_IMAGE, &[20, 1, 1, 0, 0, 0, 1, 0])); // sampled 2D
        m.extend(op(OP_TYPE_IMAGE, &[21, 1, 2, 0, 0, 0, 2, 1])); // storage 3D
        m.extend(op(OP_TYPE_STRUCT, &[22, 1]));
        m.extend(op(OP_TYPE_SAMPLER, &[23]));
        m.extend(op(OP_TYPE_IMAGE, &[24, 1, DIM_BUFFER, 0, 0, 0, 1, 2])); // Buffer<float4>
        for (ptr, class, pointee) in [(30, 0, 20), (31, 0, 21), (32, 2, 22), (33, 0, 23), (34, 0, 24)] {
            m.extend(op(OP_TYPE_POINTER, &[ptr, class, pointee]));
        }
        for (ptr, id, class) in [(30, 10, 0), (31, 11, 0), (32, 12, 2), (33, 13, 0), (34, 14, 0)] {
            m.extend(op(OP_VARIABLE, &[ptr, id, class]));
        }
        let r = reflect_bindings(&m).unwrap();
        let got: Vec<(&str, u32, BindingKind)> =
            r.iter().map(|r| (r.name.as_str(), r.binding.index, r.binding.kind)).collect();
        assert_eq!(
            got,
            [
                ("lights", 1, BindingKind::StorageBuffer),
                ("out_q", 3, BindingKind::StorageImage),
                ("linear_clamp", 5, BindingKind::Sampler),
                ("light_table", 7, BindingKind::UniformTexelBuffer),
                ("scene_depth", 12, BindingKind::SampledImage),
            ]
        );
        assert!(reflect_bindings(&[1, 2, 3]).is_err());
        // A storage texel buffer (RWBuffer<T>) has no binding kind here: an error, not a guess.
        let mut storage_texels = m.clone();
        let at = storage_texels
            .windows(8)
            .position(|w| w == [(9 << 16) | OP_TYPE_IMAGE, 24, 1, DIM_BUFFER, 0, 0, 0, 1])
            .expect("the texel buffer's type");
        storage_texels[at + 7] = 2;
        assert!(reflect_bindings(&storage_texels).is_err());
    }
}
