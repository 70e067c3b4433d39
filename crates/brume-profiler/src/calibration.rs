//! The calibration dispatch the budget scaling rule times: one 160×90×64 RGBA32F froxel
//! volume streamed through a compute shader (29.5 MB read and written).
use crate::{ProfilerError, Result};
use brume_vk::{
    barrier, vk, Binding, BindingKind, ComputePipeline, ComputePipelineDesc, DescriptorSet, Device,
};
use brume_vk::{Image, ImageDesc, Resource};
use std::sync::Arc;

/// The scope name the calibration is timed under.
pub const CALIBRATION_SCOPE: &str = "calibration";

/// AC4's volume: what the default budget table was written for.
pub const CALIBRATION_EXTENT: [u32; 3] = [160, 90, 64];

/// The calibration dispatch, ready to record.
pub struct Calibration {
    device: Arc<Device>,
    pipeline: ComputePipeline,
    set: DescriptorSet,
    source: Image,
    target: Image,
    initialised: bool,
}

impl Calibration {
    /// Creates the two volumes and the pipeline.
    pub fn new(device: &Arc<Device>) -> Result<Calibration> {
        let spirv = brume_shaders::spirv("profiler_calibrate.cs")
            .ok_or_else(|| ProfilerError::Misuse("profiler_calibrate.cs is not built in".into()))?;
        let bindings =
            [Binding::new(0, BindingKind::StorageImage), Binding::new(1, BindingKind::StorageImage)];
        let pipeline = ComputePipeline::new(
            device,
            &ComputePipelineDesc {
                name: "profiler calibration",
                spirv: &spirv,
                bindings: &bindings,
                push_constant_bytes: 0,
                specialization: &[],
            },
        )?;
        let usage =
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        let f = vk::Format::R32G32B32A32_SFLOAT;
        let source = Image::new(device, &ImageDesc::d3("calibration source", CALIBRATION_EXTENT, f, usage))?;
        let target = Image::new(device, &ImageDesc::d3("calibration target", CALIBRATION_EXTENT, f, usage))?;
        let general = vk::ImageLayout::GENERAL;
        let set = pipeline.descriptor_set(&[
            (0, Resource::Image(&source, general)),
            (1, Resource::Image(&target, general)),
        ])?;
        Ok(Calibration { device: device.clone(), pipeline, set, source, target, initialised: false })
    }

    /// Records the dispatch with the barriers it needs before and after. Time it in a
    /// scope named [`CALIBRATION_SCOPE`] (the executor's `scoped`, or
    /// [`crate::GpuProfiler::begin_scope`]).
    pub fn record(&mut self, cmd: vk::CommandBuffer) {
        let work = (
            vk::PipelineStageFlags2::COMPUTE_SHADER,
            vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
        );
        if !self.initialised {
            let clear = (vk::PipelineStageFlags2::CLEAR, vk::AccessFlags2::TRANSFER_WRITE);
            for image in [&self.source, &self.target] {
                barrier::image(
                    &self.device,
                    cmd,
                    image,
                    (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
                    work,
                    clear,
                );
                let range = vk::ImageSubresourceRange::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .level_count(1)
                    .layer_count(1);
                let value = vk::ClearColorValue { float32: [0.5, 0.25, 0.125, 1.0] };
                // SAFETY: recording; the image is in GENERAL and has TRANSFER_DST usage.
                unsafe {
                    self.device.raw().cmd_clear_color_image(
                        cmd,
                        image.raw(),
                        vk::ImageLayout::GENERAL,
                        &value,
                        &[range],
                    )
                };
            }
            barrier::memory(&self.device, cmd, clear, work);
            self.initialised = true;
        } else {
            barrier::memory(&self.device, cmd, work, work);
        }
        let [x, y, z] = CALIBRATION_EXTENT;
        self.pipeline.dispatch(cmd, &self.set, [x.div_ceil(8), y.div_ceil(8), z]);
        barrier::memory(&self.device, cmd, work, work);
    }
}
