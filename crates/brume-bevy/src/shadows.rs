//! The sun's shadows from Bevy's own cascades: Bevy's directional shadow map (a 2D
//! array, one layer per cascade, reversed depth) is turned into the fog's sun atlas
//! (cascades side by side, depth 0 nearest the sun) by one small compute pass
//! (shaders_hlsl/bevy_cascades.cs.hlsl), and Bevy's cascade matrices become the fog's
//! [`Cascade`] rows. The fog then casts shafts from the shadows the game already renders.
use bevy::math::Mat4;
use brume_fog::{vk, Cascade, HostImage, ShadowCascades, SunAtlasDesc};
use brume_vk::Resource as R;
use brume_vk::{Binding, BindingKind, ComputePipeline, ComputePipelineDesc, DescriptorSet, Image, ImageDesc};
use std::sync::Arc;

/// One Bevy cascade: its world → clip matrix and where it stops (view depth, m).
pub(crate) struct BevyCascade {
    pub clip_from_world: Mat4,
    pub far: f32,
}

/// Bevy's cascade as the fog's: u = x/2 + 1/2, v = 1/2 − y/2 (wgpu draws y up into row
/// 0 at the top), depth = 1 − z (Bevy's shadow depth is reversed: 1 at the sun's side).
pub(crate) fn cascade(c: &BevyCascade) -> Cascade {
    let m = c.clip_from_world;
    let row = |i: usize| m.row(i).to_array();
    let (x, y, z) = (row(0), row(1), row(2));
    let mut rows = [[0.0f32; 4]; 3];
    for k in 0..4 {
        rows[0][k] = 0.5 * x[k];
        rows[1][k] = -0.5 * y[k];
        rows[2][k] = -z[k];
    }
    rows[0][3] += 0.5;
    rows[1][3] += 0.5;
    rows[2][3] += 1.0;
    Cascade { rows, far: c.far }
}

/// The fog's sun atlas and the pass that fills it from Bevy's array.
pub(crate) struct SunAtlas {
    pub desc: SunAtlasDesc,
    /// Texels per side of one cascade.
    size: u32,
    atlas: Image,
    pipeline: ComputePipeline,
    /// One descriptor set per frame in flight (rewritten only when its frame is done).
    sets: Vec<DescriptorSet>,
    written: bool,
}

const BINDINGS: &[Binding] =
    &[Binding::new(0, BindingKind::SampledImage), Binding::new(1, BindingKind::StorageImage)];

impl SunAtlas {
    pub(crate) fn new(
        device: &Arc<brume_vk::Device>,
        size: u32,
        tiles: u32,
        frames: u32,
    ) -> brume_vk::Result<SunAtlas> {
        let atlas = Image::new(
            device,
            &ImageDesc::d2(
                "brume-bevy sun atlas",
                size * tiles,
                size,
                vk::Format::R32_SFLOAT,
                vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED,
            ),
        )?;
        let spirv = brume_shaders::spirv("bevy_cascades.cs")
            .ok_or_else(|| brume_vk::Error::Invalid("bevy_cascades.cs is not built in".into()))?;
        let pipeline = ComputePipeline::new(
            device,
            &ComputePipelineDesc {
                name: "bevy_cascades",
                spirv: &spirv,
                bindings: BINDINGS,
                push_constant_bytes: 8,
                specialization: &[],
            },
        )?;
        let sets = (0..frames)
            .map(|_| {
                pipeline.descriptor_set(&[
                    (0, R::View(atlas.view(), vk::ImageLayout::GENERAL)),
                    (1, R::Image(&atlas, vk::ImageLayout::GENERAL)),
                ])
            })
            .collect::<brume_vk::Result<Vec<_>>>()?;
        Ok(SunAtlas {
            desc: SunAtlasDesc { size: [size * tiles, size], tiles },
            size,
            atlas,
            pipeline,
            sets,
            written: false,
        })
    }

    /// What it was made for: (texels per cascade side, cascades).
    pub(crate) fn key(&self) -> (u32, u32) {
        (self.size, self.desc.tiles)
    }

    /// Records the conversion of Bevy's layers `base_layer..base_layer + tiles` (seen
    /// through `bevy_view`, a 2D-array depth view in DEPTH_STENCIL_READ_ONLY_OPTIMAL) into
    /// the atlas, and returns the atlas as the fog's input.
    pub(crate) fn record(
        &mut self,
        device: &brume_vk::Device,
        cmd: vk::CommandBuffer,
        bevy_view: vk::ImageView,
        base_layer: u32,
        frame: u64,
    ) -> brume_vk::Result<HostImage> {
        let set = &self.sets[(frame % self.sets.len() as u64) as usize];
        set.write(&[
            (0, R::View(bevy_view, vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL)),
            (1, R::Image(&self.atlas, vk::ImageLayout::GENERAL)),
        ])?;
        before_writes(device, cmd, &self.atlas, self.written);
        self.written = true;
        let push = [self.size, base_layer];
        let bytes: Vec<u8> = push.iter().flat_map(|v| v.to_ne_bytes()).collect();
        self.pipeline.push(cmd, &bytes)?;
        self.pipeline.dispatch(cmd, set, [self.size.div_ceil(8), self.size.div_ceil(8), self.desc.tiles]);
        Ok(HostImage {
            view: self.atlas.view(),
            extent: self.desc.size,
            format: vk::Format::R32_SFLOAT,
            usage: self.atlas.usage(),
            layout: vk::ImageLayout::GENERAL,
            last_use: (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
        })
    }
}

/// The fog's cascades from Bevy's, nearest first (at most 4).
pub(crate) fn cascades(list: &[BevyCascade]) -> ShadowCascades {
    ShadowCascades { cascades: list.iter().take(4).map(cascade).collect() }
}

/// The barrier before a pass writes one of brume-bevy's atlases: after the fog's reads of
/// it in the last frame (`written`), or from UNDEFINED on its first use.
pub(crate) fn before_writes(device: &brume_vk::Device, cmd: vk::CommandBuffer, image: &Image, written: bool) {
    let barrier = vk::ImageMemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
        .src_access_mask(vk::AccessFlags2::SHADER_SAMPLED_READ | vk::AccessFlags2::SHADER_STORAGE_READ)
        .dst_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
        .dst_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
        .old_layout(if written { vk::ImageLayout::GENERAL } else { vk::ImageLayout::UNDEFINED })
        .new_layout(vk::ImageLayout::GENERAL)
        .image(image.raw())
        .subresource_range(image.subresource_range());
    let barriers = [barrier];
    // SAFETY: cmd is recording; the image is brume-bevy's own.
    unsafe {
        device
            .raw()
            .cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&barriers))
    };
}
