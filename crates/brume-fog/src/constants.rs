//! The frame constants and light records exactly as `fog_common.hlsli` declares them.
use crate::{FogScene, LightKind, LightShadows, LocalLight, ShadowCascades, SunShadowFilter};
use std::ops::Range;

/// `FogConstants` of fog_common.hlsli: 67 float4s.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FogConstants {
    /// Every float4 in declaration order (uint4 members carry their bits).
    pub data: [[f32; 4]; 67],
}

const FLAG_SUN: u32 = 1;
const FLAG_SUN_SHADOWS: u32 = 2;
const FLAG_SUN_DIMMED: u32 = 4;
const FLAG_BOUNDED: u32 = 8;
const FLAG_SUN_PCF: u32 = 16;
/// Apply writes the S and T images too.
pub(crate) const FLAG_DEBUG_OUTPUTS: u32 = 32;
const FLAG_RIEMANN: u32 = 64;

fn v4(v: glam::Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

fn u4(v: [u32; 4]) -> [f32; 4] {
    v.map(f32::from_bits)
}

impl Default for FogConstants {
    fn default() -> Self {
        FogConstants { data: [[0.0; 4]; 67] }
    }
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
        let mut d = [[0.0f32; 4]; 67];
        d[0] = v4(cam.position, cam.near);
        d[1] = v4(right * tx, cam.offset[0]);
        d[2] = v4(up * ty, cam.offset[1]);
        d[3] = v4(fwd, s.far);
        d[4] = u4([s.resolution[0], s.resolution[1], s.resolution[2], light_count]);
        d[5] = u4([output_size[0], output_size[1], flags, cascades.cascades.len() as u32]);
        d[6] = slicing;
        d[7] = v4(m.scattering, m.anisotropy);
        d[8] = v4(m.extinction(), m.height_falloff);
        d[9] = v4(bounds.min, m.base_height);
        d[10] = v4(bounds.max, s.lod_distance.unwrap_or(f32::MAX));
        let depth = cam.depth_encoding();
        d[11] = v4(sun_dir, depth.a);
        d[12] = v4(sun_illum, depth.b);
        d[13] = v4(scene.ambient, s.esm_sharpness);
        for (i, cascade) in cascades.cascades.iter().take(4).enumerate() {
            for r in 0..3 {
                d[14 + 3 * i + r] = cascade.rows[r];
            }
            d[26][i] = cascade.far;
        }
        d[27] = [esm_size[0] as f32, esm_size[1] as f32, 1.0 / esm_size[0] as f32, 1.0 / esm_size[1] as f32];
        for (i, c) in scene.sky_sh.iter().enumerate() {
            d[28 + i] = v4(*c, 0.0);
        }
        // No history: the previous camera is this one.
        for k in 0..4 {
            d[38 + k] = d[k];
        }
        // The noise: octaves and the camera's lattice origin per octave (f64 on the CPU).
        let noise = &m.noise;
        let octaves = if noise.is_on() && m.extinction().max_element() > 0.0 { noise.octaves } else { 0 };
        d[42] = u4([0, octaves, 0, 0]);
        d[43] = [noise.amplitude, noise.frequency, 0.0, 0.0];
        let (cells, fracs) = crate::media::noise_rows(scene);
        for o in 0..8 {
            d[44 + o] = fracs[o];
            d[52 + o] = u4(cells[o]);
        }
        FogConstants { data: d }
    }

    /// The camera rows (cam_pos .. cam_fwd), what the next frame's reprojection needs.
    pub fn camera_rows(&self) -> [[f32; 4]; 4] {
        [self.data[0], self.data[1], self.data[2], self.data[3]]
    }

    /// Temporal reprojection this frame: the history weight (0: none), the offset in [0, 1)
    /// of this frame's stratified sun and light nodes (`None`: the fixed Gauss nodes), and
    /// the previous frame's camera rows.
    pub fn set_temporal(&mut self, weight: f32, node_offset: Option<f32>, previous_camera: &[[f32; 4]; 4]) {
        let (strata, offset) = node_offset.map(|o| (1.0, o)).unwrap_or((0.0, 0.0));
        self.data[37] = [weight, strata, offset, 0.0];
        self.data[38..42].copy_from_slice(previous_camera);
    }

    /// The fog volumes on the GPU this frame (the visible ones, which density + lighting
    /// loops over) and the extinction volume, if built.
    pub fn set_media(
        &mut self,
        visible_volumes: u32,
        all_volumes: u32,
        grid: Option<&crate::media::ExtinctionGrid>,
    ) {
        self.data[42][0] = f32::from_bits(visible_volumes);
        self.data[42][3] = f32::from_bits(all_volumes);
        self.data[42][2] = f32::from_bits(grid.is_some() as u32);
        if let Some(g) = grid {
            self.data[60] = v4(g.origin, g.steps[2].length());
            for k in 0..3 {
                self.data[61 + k] = v4(g.steps[k], 0.0);
            }
            let rows = g.rows();
            self.data[64..67].copy_from_slice(&rows);
        }
    }

    /// Sets a FLAG_* bit (fog_common.hlsli) in the flags word.
    pub(crate) fn set_flag(&mut self, flag: u32) {
        let bits = self.data[5][2].to_bits() | flag;
        self.data[5][2] = f32::from_bits(bits);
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
        self.data.iter().flatten().flat_map(|f| f.to_le_bytes()).collect()
    }
}

/// `LocalLight` of fog_common.hlsli.
#[derive(Clone, Copy, Debug, Default)]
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
            let face = shadows.first_face.get(i).copied().flatten();
            let packed = GpuLight::pack(&lights[i], face);
            for f in packed.data.iter().flatten() {
                out.extend_from_slice(&f.to_le_bytes());
            }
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
        ] {
            assert_eq!(hlsl_define(name), value, "{name}");
        }
    }
}
