//! The frame constants and light records exactly as `fog_common.hlsli` declares them.
use crate::{FogScene, LightKind, LightShadows, LocalLight, ShadowCascades, SunShadowFilter};
use std::ops::Range;

/// `FogConstants` of fog_common.hlsli, member for member (a test checks every name and
/// offset against the HLSL). Each member is a float4 or uint4, so there is no padding.
/// What each holds is said beside it in fog_common.hlsli.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[allow(missing_docs)]
pub struct FogConstants {
    pub cam_pos: [f32; 4],
    pub cam_right: [f32; 4],
    pub cam_up: [f32; 4],
    pub cam_fwd: [f32; 4],
    pub volume: [u32; 4],
    pub screen: [u32; 4],
    pub slicing: [f32; 4],
    pub scattering: [f32; 4],
    pub extinction: [f32; 4],
    pub bounds_min: [f32; 4],
    pub bounds_max: [f32; 4],
    pub sun_dir: [f32; 4],
    pub sun_illum: [f32; 4],
    pub ambient: [f32; 4],
    pub cascade_rows: [[f32; 4]; 12],
    pub cascade_far: [f32; 4],
    pub shadow_atlas: [f32; 4],
    pub sky_sh: [[f32; 4]; 9],
    pub temporal: [f32; 4],
    pub prev_cam_pos: [f32; 4],
    pub prev_cam_right: [f32; 4],
    pub prev_cam_up: [f32; 4],
    pub prev_cam_fwd: [f32; 4],
    pub media: [u32; 4],
    pub noise: [f32; 4],
    pub noise_frac: [[f32; 4]; 8],
    pub noise_cell: [[u32; 4]; 8],
    pub grid_origin: [f32; 4],
    pub grid_step: [[f32; 4]; 3],
    pub grid_rows: [[f32; 4]; 3],
}

const FLAG_SUN: u32 = 1;
const FLAG_SUN_SHADOWS: u32 = 2;
const FLAG_SUN_DIMMED: u32 = 4;
const FLAG_BOUNDED: u32 = 8;
const FLAG_SUN_PCF: u32 = 16;
/// Apply writes the S and T images too.
pub(crate) const FLAG_DEBUG_OUTPUTS: u32 = 32;
const FLAG_RIEMANN: u32 = 64;
/// Test hook (`FogPlugin::poison_next_history`): the temporal pass meets NaN in every
/// history fetch this frame, as it would from a history with NaN in every other texel.
pub(crate) const FLAG_POISON_HISTORY: u32 = 128;
/// The camera moved since the frame the history holds: the temporal pass resamples the
/// history with its sharp filter and clamps it (fog_temporal.cs); a still view skips both.
const FLAG_VIEW_MOVED: u32 = 256;
/// Density + lighting computes half the columns this frame, those whose x + y +
/// parity (FLAG_CHECKER_PARITY) is even; the temporal pass fills the rest (docs/temporal.md).
const FLAG_CHECKERBOARD: u32 = 512;
const FLAG_CHECKER_PARITY: u32 = 1024;

fn v4(v: glam::Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

impl FogConstants {
    /// Packs `scene` for an output of `output_size` pixels, with the host's cascades.
    pub fn new(
        scene: &FogScene,
        output_size: [u32; 2],
        cascades: &ShadowCascades,
        esm_size: [u32; 2],
        light_count: u32,
    ) -> FogConstants {
        let cam = &scene.camera;
        let (right, up, fwd) = cam.basis();
        let (tx, ty) = cam.tan_half_fov();
        let s = &scene.settings;
        let m = &scene.medium;
        let mut flags = 0;
        if let Some(sun) = &scene.sun {
            flags |= FLAG_SUN;
            if sun.shadows && !cascades.cascades.is_empty() {
                flags |= FLAG_SUN_SHADOWS;
                if s.sun_shadow_filter == SunShadowFilter::Pcf {
                    flags |= FLAG_SUN_PCF;
                }
            }
            if sun.dimmed_by_medium {
                flags |= FLAG_SUN_DIMMED;
            }
        }
        if m.bounds.is_some() {
            flags |= FLAG_BOUNDED;
        }
        if s.integration == crate::Integration::Riemann {
            flags |= FLAG_RIEMANN;
        }
        let c = s.depth_concentration;
        let slicing = if c > 0.0 { [c, c.exp_m1(), 1.0 / c, 0.0] } else { [0.0; 4] };
        let bounds =
            m.bounds.unwrap_or(crate::Aabb { min: glam::Vec3::splat(-1e30), max: glam::Vec3::splat(1e30) });
        let (sun_dir, sun_illum) =
            scene.sun.as_ref().map(|s| (s.direction_to_sun, s.illuminance)).unwrap_or_default();
        let depth = cam.depth_encoding();
        let mut k = FogConstants {
            cam_pos: v4(cam.position, cam.near),
            cam_right: v4(right * tx, cam.offset[0]),
            cam_up: v4(up * ty, cam.offset[1]),
            cam_fwd: v4(fwd, s.far),
            volume: [s.resolution[0], s.resolution[1], s.resolution[2], light_count],
            screen: [output_size[0], output_size[1], flags, cascades.cascades.len() as u32],
            slicing,
            scattering: v4(m.scattering, m.anisotropy),
            extinction: v4(m.extinction(), m.height_falloff),
            bounds_min: v4(bounds.min, m.base_height),
            bounds_max: v4(bounds.max, s.lod_distance.unwrap_or(f32::MAX)),
            sun_dir: v4(sun_dir, depth.a),
            sun_illum: v4(sun_illum, depth.b),
            ambient: v4(scene.ambient, s.esm_sharpness),
            shadow_atlas: [
                esm_size[0] as f32,
                esm_size[1] as f32,
                1.0 / esm_size[0] as f32,
                1.0 / esm_size[1] as f32,
            ],
            ..Default::default()
        };
        for (i, cascade) in cascades.cascades.iter().take(4).enumerate() {
            k.cascade_rows[3 * i..3 * i + 3].copy_from_slice(&cascade.rows);
            k.cascade_far[i] = cascade.far;
        }
        for (i, c) in scene.sky_sh.iter().enumerate() {
            k.sky_sh[i] = v4(*c, 0.0);
        }
        // No history: the previous camera is this one.
        let camera = k.camera_rows();
        k.set_previous_camera(&camera);
        // The noise: octaves and the camera's lattice origin per octave (f64 on the CPU).
        let noise = &m.noise;
        let octaves = if noise.is_on() && m.extinction().max_element() > 0.0 { noise.octaves } else { 0 };
        k.media = [0, octaves, 0, 0];
        k.noise = [noise.amplitude, noise.frequency, 0.0, 0.0];
        let (cells, fracs) = crate::media::noise_rows(scene);
        k.noise_frac = fracs;
        k.noise_cell = cells;
        k
    }

    fn set_previous_camera(&mut self, rows: &[[f32; 4]; 4]) {
        [self.prev_cam_pos, self.prev_cam_right, self.prev_cam_up, self.prev_cam_fwd] = *rows;
    }

    /// The camera rows (cam_pos .. cam_fwd), what the next frame's reprojection needs.
    pub fn camera_rows(&self) -> [[f32; 4]; 4] {
        [self.cam_pos, self.cam_right, self.cam_up, self.cam_fwd]
    }

    /// Temporal reprojection this frame: the largest history weight (0: none; each cell
    /// takes at most its running mean's n / (n + 1)), the offset in [0, 1) of this frame's
    /// one node per cell (`None`: the fixed Gauss nodes), whether that offset is rotated
    /// per cell (from the second frame of a history on), the number of (old, new) light
    /// pairs in the changed-light buffer, and the previous frame's camera rows.
    pub fn set_temporal(
        &mut self,
        weight: f32,
        node_offset: Option<f32>,
        per_cell: bool,
        changed_lights: u32,
        previous_camera: &[[f32; 4]; 4],
    ) {
        let (strata, offset) = match node_offset {
            Some(o) => (if per_cell { 2.0 } else { 1.0 }, o),
            None => (0.0, 0.0),
        };
        self.temporal = [weight, strata, offset, changed_lights as f32];
        if *previous_camera != self.camera_rows() {
            self.set_flag(FLAG_VIEW_MOVED);
        }
        self.set_previous_camera(previous_camera);
    }

    /// The fog volumes on the GPU this frame (the visible ones, which density + lighting
    /// loops over) and the extinction volume, if built.
    pub fn set_media(
        &mut self,
        visible_volumes: u32,
        all_volumes: u32,
        grid: Option<&crate::media::ExtinctionGrid>,
    ) {
        self.media[0] = visible_volumes;
        self.media[3] = all_volumes;
        self.media[2] = grid.is_some() as u32;
        if let Some(g) = grid {
            self.grid_origin = v4(g.origin, g.steps[2].length());
            self.grid_step = g.steps.map(|step| v4(step, 0.0));
            self.grid_rows = g.rows();
        }
    }

    /// Sets a FLAG_* bit (fog_common.hlsli) in the flags word.
    pub(crate) fn set_flag(&mut self, flag: u32) {
        self.screen[2] |= flag;
    }

    /// Density + lighting computes this frame's half of the checkerboard (`parity`: which).
    pub(crate) fn set_checkerboard(&mut self, parity: bool) {
        self.set_flag(FLAG_CHECKERBOARD | if parity { FLAG_CHECKER_PARITY } else { 0 });
    }

    /// Whether density + lighting computes half the columns this frame.
    pub(crate) fn checkerboard(&self) -> bool {
        self.screen[2] & FLAG_CHECKERBOARD != 0
    }

    /// Whether the camera moved since the frame the history was written from.
    pub(crate) fn view_moved(&self) -> bool {
        self.screen[2] & FLAG_VIEW_MOVED != 0
    }

    /// A device-local uniform buffer sized for the constants, written with
    /// `vkCmdUpdateBuffer` in the command stream.
    pub fn create_buffer(
        device: &std::sync::Arc<brume_vk::Device>,
        name: &str,
    ) -> brume_vk::Result<brume_vk::Buffer> {
        use brume_vk::vk;
        brume_vk::Buffer::new(
            device,
            &brume_vk::BufferDesc {
                name,
                size: std::mem::size_of::<FogConstants>() as u64,
                // Storage for the fog's passes, uniform for the host's shaders (fog_common.hlsli).
                usage: vk::BufferUsageFlags::UNIFORM_BUFFER
                    | vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_DST,
                location: brume_vk::MemoryLocation::GpuOnly,
            },
        )
    }

    /// The bytes to upload.
    pub fn bytes(&self) -> Vec<u8> {
        bytemuck::bytes_of(self).to_vec()
    }
}

/// `LocalLight` of fog_common.hlsli.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpuLight {
    /// Four float4s.
    pub data: [[f32; 4]; 4],
}

impl GpuLight {
    /// An empty or unflagged slot: range −1, skipped by the binning and lighting passes.
    pub const EMPTY: GpuLight =
        GpuLight { data: [[0.0, 0.0, 0.0, -1.0], [0.0; 4], [0.0; 4], [0.0, -1.0, 0.0, 0.0]] };

    /// Packs one slot of the light table: `first_face` is its first shadow face this
    /// frame, if it has one. A light that adds nothing to the fog packs as [`GpuLight::EMPTY`].
    pub fn pack(l: &LocalLight, first_face: Option<u32>) -> GpuLight {
        if !l.lights_fog() {
            return GpuLight::EMPTY;
        }
        let (spot, dir, cos_outer, cos_inner) = match &l.kind {
            LightKind::Point => (0.0, glam::Vec3::Z, -1.0, -1.0),
            LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } => {
                (1.0, *direction, outer_angle_deg.to_radians().cos(), inner_angle_deg.to_radians().cos())
            }
        };
        let first_face = match first_face {
            Some(f) if l.shadows => f as f32,
            _ => -1.0,
        };
        let dimmed = if l.dimmed_by_medium { 1.0 } else { 0.0 };
        GpuLight {
            data: [
                v4(l.position, l.range.unwrap_or(0.0)),
                v4(l.intensity * l.volumetric_scale, spot),
                v4(dir, cos_outer),
                [cos_inner, first_face, dimmed, 0.0],
            ],
        }
    }

    /// Appends the packed bytes of slots `range` of `lights` to `out` (no allocation once
    /// `out` has grown to the largest upload).
    pub fn pack_slots(lights: &[LocalLight], shadows: &LightShadows, range: Range<usize>, out: &mut Vec<u8>) {
        for i in range {
            GpuLight::pack(&lights[i], shadows.first_face.get(i).copied().flatten()).write(out);
        }
    }

    /// Appends the slot's bytes as the shader reads them.
    pub fn write(&self, out: &mut Vec<u8>) {
        for f in self.data.iter().flatten() {
            out.extend_from_slice(&f.to_le_bytes());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `#define NAME value` of fog_common.hlsli.
    fn hlsl_define(name: &str) -> u32 {
        let hlsl = include_str!("../../../shaders_hlsl/include/fog_common.hlsli");
        hlsl.lines()
            .find(|l| l.starts_with("#define") && l.split_whitespace().nth(1) == Some(name))
            .and_then(|l| l.split_whitespace().nth(2))
            .and_then(|v| v.trim_end_matches('u').parse().ok())
            .unwrap_or_else(|| panic!("{name} is not defined as a number in fog_common.hlsli"))
    }

    /// (name, offset in bytes, bytes, uint) of each member of an HLSL struct whose members
    /// are all float4 / uint4 (arrays too): their std430 and std140 offsets agree.
    fn hlsl_struct(name: &str) -> Vec<(String, usize, usize, bool)> {
        let hlsl = include_str!("../../../shaders_hlsl/include/fog_common.hlsli");
        let body =
            hlsl.split(&format!("struct {name}\n{{")).nth(1).expect("struct").split("};").next().unwrap();
        let mut at = 0;
        let mut out = Vec::new();
        for line in body.lines() {
            let code = line.split("//").next().unwrap_or("").trim();
            let Some(decl) = code.strip_suffix(';') else { continue };
            let (ty, member) = decl.split_once(char::is_whitespace).expect("type and name");
            assert!(ty == "float4" || ty == "uint4", "{member}: {ty} would need padding rules");
            let (member, count) = match member.trim().split_once('[') {
                Some((m, n)) => (m.to_string(), n.trim_end_matches(']').parse::<usize>().expect("count")),
                None => (member.trim().to_string(), 1),
            };
            out.push((member, at, 16 * count, ty == "uint4"));
            at += 16 * count;
        }
        out
    }

    #[test]
    fn fog_constants_matches_the_hlsl_struct_member_for_member() {
        let k = FogConstants::default();
        macro_rules! members {
            ($($f:ident),* $(,)?) => {
                vec![$((
                    stringify!($f).to_string(),
                    std::mem::offset_of!(FogConstants, $f),
                    std::mem::size_of_val(&k.$f),
                    std::any::type_name_of_val(&k.$f).contains("u32"),
                )),*]
            };
        }
        let rust = members!(
            cam_pos,
            cam_right,
            cam_up,
            cam_fwd,
            volume,
            screen,
            slicing,
            scattering,
            extinction,
            bounds_min,
            bounds_max,
            sun_dir,
            sun_illum,
            ambient,
            cascade_rows,
            cascade_far,
            shadow_atlas,
            sky_sh,
            temporal,
            prev_cam_pos,
            prev_cam_right,
            prev_cam_up,
            prev_cam_fwd,
            media,
            noise,
            noise_frac,
            noise_cell,
            grid_origin,
            grid_step,
            grid_rows,
        );
        let hlsl = hlsl_struct("FogConstants");
        assert_eq!(rust, hlsl, "FogConstants differs from fog_common.hlsli");
        let end = hlsl.last().map(|(_, at, n, _)| at + n).unwrap_or(0);
        assert_eq!(std::mem::size_of::<FogConstants>(), end, "no member left out");
        assert_eq!(hlsl_struct("LocalLight").len() * 16, std::mem::size_of::<GpuLight>());
    }

    #[test]
    fn the_flag_bits_match_fog_common_hlsli() {
        for (name, value) in [
            ("FLAG_SUN", FLAG_SUN),
            ("FLAG_SUN_SHADOWS", FLAG_SUN_SHADOWS),
            ("FLAG_SUN_DIMMED", FLAG_SUN_DIMMED),
            ("FLAG_BOUNDED", FLAG_BOUNDED),
            ("FLAG_SUN_PCF", FLAG_SUN_PCF),
            ("FLAG_DEBUG_OUTPUTS", FLAG_DEBUG_OUTPUTS),
            ("FLAG_RIEMANN", FLAG_RIEMANN),
            ("FLAG_POISON_HISTORY", FLAG_POISON_HISTORY),
            ("FLAG_VIEW_MOVED", FLAG_VIEW_MOVED),
            ("FLAG_CHECKERBOARD", FLAG_CHECKERBOARD),
            ("FLAG_CHECKER_PARITY", FLAG_CHECKER_PARITY),
        ] {
            assert_eq!(hlsl_define(name), value, "{name}");
        }
    }
}
