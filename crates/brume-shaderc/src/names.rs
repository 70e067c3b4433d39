//! Names for a module's descriptor variables. Optimised SPIR-V carries no debug names, so
//! the Rust side could only bind by number, restating what the HLSL's
//! `[[vk::binding(n, s)]]` already says. Instead, each `[[vk::binding]]` declaration of the
//! preprocessed source (includes resolved, `#if` branches taken) gives its variable's
//! name, and one `OpName` per descriptor variable goes back into the module: a debug
//! instruction, which changes no code the driver compiles.

/// (binding, set, name) of every `[[vk::binding(n[, s])]] Type name;` in `source`, with
/// any spacing (the preprocessor writes `[[vk :: binding(0, 0)]]StructuredBuffer < T > x;`).
pub(crate) fn declared_bindings(source: &str) -> Vec<(u32, u32, String)> {
    // One space between words, so spacing never matters and words stay apart.
    let spaced: String = source.split_whitespace().collect::<Vec<_>>().join(" ");
    const TAG: &str = "binding(";
    let mut out = Vec::new();
    let mut rest = spaced.as_str();
    while let Some(at) = rest.find(TAG) {
        let before: String = rest[..at].chars().rev().filter(|c| *c != ' ').take(6).collect();
        rest = &rest[at + TAG.len()..];
        if before != "::kv[[" {
            continue;
        }
        let Some(close) = rest.find(')') else { break };
        let numbers: Vec<Option<u32>> = rest[..close].split(',').map(|n| n.trim().parse().ok()).collect();
        let after = rest[close + 1..].trim_start();
        let Some(after) = after.strip_prefix("]]") else { continue };
        let Some(end) = after.find(';') else { break };
        // `Type<T> name : register(...)` or `Type name[4]`: the name is the last word
        // before any register or array suffix.
        let decl = after[..end].split(':').next().unwrap_or("");
        let decl = decl.split('[').next().unwrap_or("");
        let name = decl.split(|c: char| !(c.is_alphanumeric() || c == '_')).rfind(|w| !w.is_empty());
        match (numbers.as_slice(), name) {
            ([Some(b)], Some(n)) => out.push((*b, 0, n.to_string())),
            ([Some(b), Some(s)], Some(n)) => out.push((*b, *s, n.to_string())),
            _ => {}
        }
        rest = &after[end..];
    }
    out
}

const OP_NAME: u32 = 5;
const OP_DECORATE: u32 = 71;
const OP_VARIABLE: u32 = 59;
const DECORATION_BINDING: u32 = 33;
const DECORATION_DESCRIPTOR_SET: u32 = 34;

/// `words` with an `OpName` for every variable decorated with a (binding, set) that
/// `declared` names and that has no name yet. Unchanged when there is nothing to name.
pub(crate) fn name_descriptor_variables(words: &[u32], declared: &[(u32, u32, String)]) -> Vec<u32> {
    if words.len() < 5 {
        return words.to_vec();
    }
    let mut binding = std::collections::HashMap::new();
    let mut set = std::collections::HashMap::new();
    let mut named = std::collections::HashSet::new();
    let mut variables = Vec::new();
    // Annotations (OpDecorate and its kin) follow the debug section: insert before them.
    let mut first_annotation = None;
    let mut i = 5;
    while i < words.len() {
        let (count, op) = ((words[i] >> 16) as usize, words[i] & 0xffff);
        if count == 0 || i + count > words.len() {
            return words.to_vec();
        }
        let w = &words[i + 1..i + count];
        match (op, w) {
            (OP_NAME, [id, ..]) => {
                named.insert(*id);
            }
            (OP_DECORATE, [id, DECORATION_BINDING, n, ..]) => {
                binding.insert(*id, *n);
            }
            (OP_DECORATE, [id, DECORATION_DESCRIPTOR_SET, n, ..]) => {
                set.insert(*id, *n);
            }
            (OP_VARIABLE, [_, id, ..]) => variables.push(*id),
            _ => {}
        }
        if first_annotation.is_none() && matches!(op, 71..=75 | 332 | 5632 | 5633) {
            first_annotation = Some(i);
        }
        i += count;
    }
    let Some(at) = first_annotation else { return words.to_vec() };
    let mut names = Vec::new();
    for id in variables {
        let (Some(&b), false) = (binding.get(&id), named.contains(&id)) else { continue };
        let s = set.get(&id).copied().unwrap_or(0);
        let Some((_, _, name)) = declared.iter().find(|(db, ds, _)| *db == b && *ds == s) else { continue };
        let mut bytes = name.as_bytes().to_vec();
        bytes.resize((bytes.len() / 4 + 1) * 4, 0);
        let string: Vec<u32> =
            bytes.chunks(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        names.push((((string.len() as u32 + 2) << 16) | OP_NAME, id, string));
    }
    if names.is_empty() {
        return words.to_vec();
    }
    let mut out = words[..at].to_vec();
    for (head, id, string) in names {
        out.push(head);
        out.push(id);
        out.extend(string);
    }
    out.extend_from_slice(&words[at..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declarations_give_binding_set_and_name() {
        let src = "[[vk::binding(0, 0)]] StructuredBuffer<FogConstants> fog_constants;\n\
                   [[vk::binding(4)]] RWTexture3D<float4> out_source;   // J\n\
                   [[vk::binding(3, 1)]] SamplerState linear_clamp : register(s3);\n\
                   [[vk::binding(7, 0)]]\nTexture2D<float> atlases[2];\n\
                   [[vk :: binding(9, 0)]]RWStructuredBuffer < uint > bin_counts;";
        assert_eq!(
            declared_bindings(src),
            [
                (0, 0, "fog_constants".to_string()),
                (4, 0, "out_source".to_string()),
                (3, 1, "linear_clamp".to_string()),
                (7, 0, "atlases".to_string()),
                (9, 0, "bin_counts".to_string()),
            ]
        );
    }

    #[test]
    fn the_variable_gets_its_name_before_the_annotations() {
        // header; OpDecorate %9 Binding 2; OpDecorate %9 DescriptorSet 0; OpVariable %8 %9 Uniform
        let m = vec![
            0x0723_0203,
            0x0001_0300,
            0,
            10,
            0,
            (4 << 16) | 71,
            9,
            33,
            2,
            (4 << 16) | 71,
            9,
            34,
            0,
            (4 << 16) | 59,
            8,
            9,
            2,
        ];
        let out = name_descriptor_variables(&m, &[(2, 0, "lights".into())]);
        assert_eq!(
            &out[5..9],
            &[(4 << 16) | 5, 9, u32::from_le_bytes(*b"ligh"), u32::from_le_bytes(*b"ts\0\0")]
        );
        assert_eq!(&out[9..], &m[5..]);
        assert_eq!(name_descriptor_variables(&out, &[(2, 0, "lights".into())]), out, "named once");
    }
}
