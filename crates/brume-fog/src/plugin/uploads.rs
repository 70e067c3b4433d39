//! What a frame uploads, and the `fog_constants` pass that records it: the leading
//! barrier, first-use layout moves, then the constants, the changed light slots, the
//! light shadow faces, the fog volumes and (when they changed) the density texels, all by
//! vkCmdUpdateBuffer in the command stream, so no staging memory is allocated per frame.
use super::resources::{Retired, Table, GENERAL};
use super::FogPlugin;
use crate::media::{ExtinctionGrid, GpuVolume};
use crate::plan::{FramePlan, V_MEDIA_GRID, V_VOLUMES, V_VOLUME_PATHS};
use crate::{
    Executor, FogConstants, FogError, FogScene, FrameInputs, GpuLight, LightChanges, LightShadows, Pass,
    Result,
};
use brume_vk::{barrier, vk, Image};
use std::sync::Arc;

/// Slots per vkCmdUpdateBuffer, which takes at most 64 KiB.
const LIGHTS_PER_UPDATE: usize = 65536 / std::mem::size_of::<GpuLight>();
/// Changed light slots temporal reprojection is told of per frame; more, and every cell's
/// history starts again that frame.
pub(crate) const MAX_CHANGED_LIGHTS: usize = 16;

impl FogPlugin {
    /// Packs the light slots this frame uploads into `lights.bytes`, split into
    /// `lights.uploads` of at most 64 KiB: all of them unless the host named the changed
    /// ranges and the buffer holds every other slot (same shadow faces, last record good).
    pub(super) fn pack_light_changes(
        &mut self,
        scene: &FogScene,
        shadows: &LightShadows,
        changes: LightChanges,
    ) {
        let l = &mut self.lights;
        let n = scene.lights.len();
        let faces_moved = l.faces_packed != shadows.first_face;
        if faces_moved {
            l.faces_packed.clone_from(&shadows.first_face);
        }
        let all = 0..n as u32;
        let everything = std::slice::from_ref(&all);
        let ranges = match changes {
            LightChanges::Ranges(r) if l.current && !faces_moved => r,
            _ => everything,
        };
        // Until this frame is recorded, the buffer may miss what it uploads.
        l.current = false;
        l.bytes.clear();
        l.uploads.clear();
        // What temporal reprojection must know: each slot whose packed light differs from
        // last frame's, as (old, new) (fog_temporal.cs lets the cells it lights start again).
        let mut changed = std::mem::take(&mut l.changed);
        changed.clear();
        let mut overflow = false;
        let mut note = |old: GpuLight, new: GpuLight| {
            if old != new {
                if changed.len() < MAX_CHANGED_LIGHTS {
                    changed.push((old, new));
                } else {
                    overflow = true;
                }
            }
        };
        l.packed.resize(n.max(l.packed.len()), GpuLight::EMPTY);
        for r in ranges {
            let (mut first, end) = ((r.start as usize).min(n), (r.end as usize).min(n));
            while first < end {
                let count = (end - first).min(LIGHTS_PER_UPDATE);
                for i in first..first + count {
                    let new = GpuLight::pack(&scene.lights[i], shadows.first_face.get(i).copied().flatten());
                    new.write(&mut l.bytes);
                    note(std::mem::replace(&mut l.packed[i], new), new);
                }
                l.uploads.push((first, count));
                first += count;
            }
        }
        // Slots past the end of the table are gone (the passes loop over n slots).
        for old in l.packed.drain(n..) {
            note(old, GpuLight::EMPTY);
        }
        l.changed = changed;
        l.changed_overflow = overflow;
    }

    /// This frame's fog volumes and density textures, packed for upload into
    /// `media.volume_bytes` and (only when the set of textures changed) `media.texel_bytes`,
    /// and the extinction volume's placement. Returns (volumes in view, volumes uploaded,
    /// the grid if the plan builds it).
    pub(super) fn prepare_media(
        &mut self,
        scene: &FogScene,
        plan: &FramePlan,
    ) -> Result<(u32, u32, Option<ExtinctionGrid>)> {
        // What this replaces, the frames recorded so far may still read.
        let serial = self.last_serial.map_or(0, |l| l.frame);
        let media = &mut self.res.media;
        media.volume_bytes.clear();
        media.texel_bytes.clear();
        let need_grid = plan.variant & V_MEDIA_GRID != 0 || plan.full;
        if plan.variant & (V_VOLUMES | V_VOLUME_PATHS) == 0 || scene.volumes.is_empty() {
            let grid = need_grid.then(|| crate::media::select(scene, true).1).flatten();
            return Ok((0, 0, grid));
        }
        // The volumes that shade the view from the sun come with the grid's placement.
        let (sel, grid) = crate::media::select(scene, true);
        let grid = if need_grid { grid } else { None };
        if sel.indices.len() > brume_data::MAX_FOG_VOLUMES {
            return Err(FogError::invalid(
                "volumes",
                format!(
                    "{} fog volumes reach the view (in it or shading it), at most {}",
                    sel.indices.len(),
                    brume_data::MAX_FOG_VOLUMES
                ),
            ));
        }
        // Each distinct texture (by Arc) once; uploaded again only when the list changes.
        let mut textures: Vec<&Arc<brume_data::DensityTexture>> = Vec::new();
        let mut key_first: Vec<u32> = Vec::new();
        let mut firsts = Vec::with_capacity(sel.indices.len());
        let mut total = 0usize;
        for &i in &sel.indices {
            let first = scene.volumes[i].density.as_ref().map(|t| {
                match textures.iter().position(|k| Arc::ptr_eq(k, t)) {
                    Some(pos) => key_first[pos],
                    None => {
                        let first = total as u32;
                        textures.push(t);
                        key_first.push(first);
                        total += t.texels.len();
                        first
                    }
                }
            });
            firsts.push(first);
        }
        if total > brume_data::MAX_DENSITY_TEXELS {
            return Err(FogError::invalid(
                "volumes.density",
                format!("{total} density texels reach the view, at most {}", brume_data::MAX_DENSITY_TEXELS),
            ));
        }
        let same = media.textures_current
            && textures.len() == media.textures.len()
            && textures.iter().zip(&media.textures).all(|(a, b)| Arc::ptr_eq(a, b));
        if !same {
            if total > media.texel_capacity {
                let capacity = total.next_power_of_two();
                let texels =
                    Table::new(&self.device, "fog density texels", capacity * 4, vk::Format::R32_SFLOAT)?;
                let old = std::mem::replace(&mut media.texels, texels);
                self.res.retired.push(serial, Retired { images: Vec::new(), tables: vec![old] });
                media.texel_capacity = capacity;
            }
            for t in &textures {
                media.texel_bytes.extend(t.texels.iter().flat_map(|v| v.to_le_bytes()));
            }
            media.textures = textures.into_iter().cloned().collect();
            media.textures_current = false;
        }
        let eye = scene.camera.position.as_dvec3();
        for (&i, first) in sel.indices.iter().zip(&firsts) {
            let packed = GpuVolume::pack(&scene.volumes[i], eye, *first);
            media.volume_bytes.extend(packed.data.iter().flatten().flat_map(|f| f.to_le_bytes()));
        }
        Ok((sel.visible as u32, sel.indices.len() as u32, grid))
    }

    /// The plugin's images still in UNDEFINED: everything before the first frame, the new
    /// debug S/T after a resize, a new temporal history (the rest keep contents and layout).
    fn new_images(&self) -> Vec<&Image> {
        let r = &self.res;
        let mut images = if self.uninitialised { r.fixed_images() } else { Vec::new() };
        if self.uninitialised || self.debug_uninitialised {
            images.extend(r.debug.iter().flat_map(|(s, t)| [s, t]));
        }
        images.extend(r.slots.iter().filter(|s| s.uninitialised).flat_map(|s| [&s.q, &s.tau]));
        if let Some(h) = r.history.as_ref().filter(|h| h.uninitialised) {
            images.extend(h.volumes.iter().flat_map(|(j, e)| [j, e]));
        }
        images
    }

    /// The `fog_constants` pass: the leading barrier, layout moves, this frame's uploads
    /// into slot `slot`, and the barrier that makes them visible to the passes after.
    pub(super) fn record_uploads(
        &self,
        exec: &mut Executor,
        inputs: &FrameInputs,
        constants: &FogConstants,
        slot: usize,
    ) {
        let device = self.device.clone();
        let faces: Vec<u8> = inputs
            .shadows
            .lights
            .faces
            .iter()
            .flat_map(|f| f.packed())
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let (cbuf, lbuf, fbuf) = (
            self.res.slots[slot].constants.raw(),
            self.res.lights.buffer.raw(),
            self.res.light_faces.buffer.raw(),
        );
        let (vbuf, tbuf) = (self.res.media.volumes.buffer.raw(), self.res.media.texels.buffer.raw());
        let (volume_bytes, texel_bytes) = (&self.res.media.volume_bytes, &self.res.media.texel_bytes);
        let slot_bytes = std::mem::size_of::<GpuLight>();
        let changed_buf = self.res.changed_lights.buffer.raw();
        let mut changed = Vec::with_capacity(self.lights.changed.len() * 2 * slot_bytes);
        for (old, new) in &self.lights.changed {
            old.write(&mut changed);
            new.write(&mut changed);
        }
        let (host_stage, host_access) = if exec.compute_only() {
            // On the compute queue the host's last uses are graphics stages this queue does
            // not have; the semaphore the submission waits on orders them.
            (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE)
        } else {
            inputs.last_uses()
        };
        let later = exec.later_stages();
        let own_images = self.new_images();
        // vkCmdUpdateBuffer runs in the CLEAR stage.
        let fog_work = (
            vk::PipelineStageFlags2::COMPUTE_SHADER
                | vk::PipelineStageFlags2::COPY
                | vk::PipelineStageFlags2::CLEAR,
            vk::AccessFlags2::SHADER_READ
                | vk::AccessFlags2::SHADER_WRITE
                | vk::AccessFlags2::TRANSFER_WRITE
                | vk::AccessFlags2::TRANSFER_READ,
        );
        let bytes = constants.bytes();
        // The closure cannot fail (scoped's result is its own).
        let _ = exec.scoped(Pass::FogConstants.name(), |cmd| {
            // Leading barrier: the host's last uses of what it hands in, and the previous
            // frame's fog work (and the host's reads of its debug outputs), before this
            // frame's compute and constant writes.
            barrier::memory(
                &device,
                cmd,
                (host_stage | fog_work.0, host_access | fog_work.1),
                (fog_work.0, fog_work.1 | vk::AccessFlags2::UNIFORM_READ),
            );
            for image in &own_images {
                barrier::image(
                    &device,
                    cmd,
                    image,
                    (vk::ImageLayout::UNDEFINED, GENERAL),
                    fog_work,
                    fog_work,
                );
            }
            // SAFETY: recording; sizes are multiples of 4 and below 64 KiB. Writing in the
            // command stream orders the update after the previous frame's reads.
            unsafe {
                device.raw().cmd_update_buffer(cmd, cbuf, 0, &bytes);
                let mut at = 0;
                for &(first, count) in &self.lights.uploads {
                    let chunk = &self.lights.bytes[at..at + count * slot_bytes];
                    device.raw().cmd_update_buffer(cmd, lbuf, (first * slot_bytes) as u64, chunk);
                    at += chunk.len();
                }
                if !faces.is_empty() {
                    device.raw().cmd_update_buffer(cmd, fbuf, 0, &faces);
                }
                if !changed.is_empty() {
                    device.raw().cmd_update_buffer(cmd, changed_buf, 0, &changed);
                }
                if !volume_bytes.is_empty() {
                    device.raw().cmd_update_buffer(cmd, vbuf, 0, volume_bytes);
                }
                for (i, chunk) in texel_bytes.chunks(65536).enumerate() {
                    device.raw().cmd_update_buffer(cmd, tbuf, (i * 65536) as u64, chunk);
                }
            }
            barrier::memory(
                &device,
                cmd,
                (
                    vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::CLEAR,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                // Compute, and (on a graphics queue) the host's transparents reading the
                // constants; the fog volumes are also read as texels (SHADER_SAMPLED_READ).
                (
                    later,
                    vk::AccessFlags2::UNIFORM_READ
                        | vk::AccessFlags2::SHADER_STORAGE_READ
                        | vk::AccessFlags2::SHADER_SAMPLED_READ,
                ),
            );
            Ok(())
        });
    }
}
