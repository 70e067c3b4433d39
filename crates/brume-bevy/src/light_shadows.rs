//! Shadowed point and spot lights from Bevy's own shadow maps. Bevy renders each face of a
//! light's shadow map (6 for a point light, 1 for a spot) as a view of its own, with a
//! reverse-Z infinite perspective: the stored depth is near / distance along the face's
//! axis, which is what the fog's light atlas holds. Each face is copied into a square tile
//! of the fog's atlas (shaders_hlsl/bevy_shadow_face.cs.hlsl), and its view's matrices
//! become the fog's [`LightShadowFace`] rows, so faces need no fixed orientation.
use bevy::math::Mat4;
use brume_fog::{vk, HostImage, LightShadowFace};
use brume_vk::Resource as R;
use brume_vk::{Binding, BindingKind, ComputePipeline, ComputePipelineDesc, DescriptorSet, Image, ImageDesc};
use std::sync::Arc;

/// Tiles per atlas row.
const COLUMNS: u32 = 6;

/// One face as Bevy rendered it.
pub(crate) struct BevyFace {
    /// The face's single-layer depth view (DEPTH_STENCIL_READ_ONLY_OPTIMAL while the fog reads it).
    pub view: vk::ImageView,
    /// Texels per side.
    pub size: u32,
    /// World → view of the face's camera.
    pub view_from_world: Mat4,
    /// Bevy's projection of the face (wgpu clip space).
    pub clip_from_view: Mat4,
}

/// The face's rows in the fog's convention: Vulkan clip (y down), z = near, w = distance.
fn rows(f: &BevyFace) -> ([[f32; 4]; 4], f32) {
    let flip = Mat4::from_diagonal(bevy::math::Vec4::new(1.0, -1.0, 1.0, 1.0));
    let m = flip * f.clip_from_view * f.view_from_world;
    let near = f.clip_from_view.col(3).z;
    ([m.row(0).to_array(), m.row(1).to_array(), m.row(2).to_array(), m.row(3).to_array()], near)
}

const BINDINGS: &[Binding] =
    &[Binding::new(0, BindingKind::SampledImage), Binding::new(1, BindingKind::StorageImage)];

/// The fog's light atlas and the pass that fills it.
pub(crate) struct LightAtlas {
    device: Arc<brume_vk::Device>,
    pipeline: ComputePipeline,
    atlas: Option<(Image, u32, u32)>,
    written: bool,
    /// Per frame in flight, one descriptor set per face (rewritten only when its frame is done).
    sets: Vec<Vec<DescriptorSet>>,
}

impl LightAtlas {
    pub(crate) fn new(device: &Arc<brume_vk::Device>, frames: u32) -> brume_vk::Result<LightAtlas> {
        let spirv = brume_shaders::spirv("bevy_shadow_face.cs")
            .ok_or_else(|| brume_vk::Error::Invalid("bevy_shadow_face.cs is not built in".into()))?;
        let pipeline = ComputePipeline::new(
            device,
            &ComputePipelineDesc {
                name: "bevy_shadow_face",
                spirv: &spirv,
                bindings: BINDINGS,
                push_constant_bytes: 12,
                specialization: &[],
            },
        )?;
        Ok(LightAtlas {
            device: device.clone(),
            pipeline,
            atlas: None,
            written: false,
            sets: (0..frames).map(|_| Vec::new()).collect(),
        })
    }

    /// Whether the atlas must grow for `faces` faces of side `cell` (the caller waits for
    /// the GPU before calling [`LightAtlas::record`] then: the old atlas is dropped).
    pub(crate) fn must_grow(&self, faces: usize, cell: u32) -> bool {
        let rows = (faces as u32).div_ceil(COLUMNS).max(1);
        !matches!(&self.atlas, Some((_, c, r)) if *c >= cell && *r >= rows)
    }

    /// Copies `faces` into tiles and returns the atlas and the faces' rows, in order.
    pub(crate) fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        faces: &[BevyFace],
        frame: u64,
    ) -> brume_vk::Result<(HostImage, Vec<LightShadowFace>)> {
        let cell = faces.iter().map(|f| f.size).max().unwrap_or(1);
        let rows_needed = (faces.len() as u32).div_ceil(COLUMNS).max(1);
        if self.must_grow(faces.len(), cell) {
            let image = Image::new(
                &self.device,
                &ImageDesc::d2(
                    "brume-bevy light atlas",
                    cell * COLUMNS,
                    cell * rows_needed,
                    vk::Format::R32_SFLOAT,
                    vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED,
                ),
            )?;
            self.atlas = Some((image, cell, rows_needed));
            self.written = false;
        }
        let Some((atlas, cell, _)) = &self.atlas else { unreachable!("made above") };
        let cell = *cell;
        let slot = (frame % self.sets.len() as u64) as usize;
        while self.sets[slot].len() < faces.len() {
            let set = self.pipeline.descriptor_set(&[
                (0, R::View(atlas.view(), vk::ImageLayout::GENERAL)),
                (1, R::Image(atlas, vk::ImageLayout::GENERAL)),
            ])?;
            self.sets[slot].push(set);
        }
        crate::shadows::before_writes(&self.device, cmd, atlas, self.written);
        self.written = true;
        let mut out = Vec::with_capacity(faces.len());
        for (i, f) in faces.iter().enumerate() {
            let origin = [(i as u32 % COLUMNS) * cell, (i as u32 / COLUMNS) * cell];
            let set = &self.sets[slot][i];
            set.write(&[
                (0, R::View(f.view, vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL)),
                (1, R::Image(atlas, vk::ImageLayout::GENERAL)),
            ])?;
            let push: Vec<u8> = [f.size, origin[0], origin[1]].iter().flat_map(|v| v.to_ne_bytes()).collect();
            self.pipeline.push(cmd, &push)?;
            self.pipeline.dispatch(cmd, set, [f.size.div_ceil(8), f.size.div_ceil(8), 1]);
            let (rows, near) = rows(f);
            out.push(LightShadowFace { rows, tile_origin: origin, tile_size: f.size, near });
        }
        let image = HostImage {
            view: atlas.view(),
            extent: [atlas.extent()[0], atlas.extent()[1]],
            format: vk::Format::R32_SFLOAT,
            usage: atlas.usage(),
            layout: vk::ImageLayout::GENERAL,
            last_use: (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
        };
        Ok((image, out))
    }
}
