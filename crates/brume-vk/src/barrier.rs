//! synchronization2 barriers.
use crate::{Device, Image};
use ash::vk;

/// A global memory dependency from `src` (stage, access) to `dst` (stage, access).
pub fn memory(
    device: &Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)];
    let info = vk::DependencyInfo::default().memory_barriers(&barrier);
    // SAFETY: cmd is recording.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &info) };
}

/// A layout transition of the whole `image`, with the dependency `src` → `dst`.
pub fn image(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: &Image,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    image_range(device, cmd, image.raw(), image.subresource_range(), layouts, src, dst);
}

/// The same for an image brume-vk does not own (a swapchain image): its one mip level and
/// layer of colour.
pub fn color_image(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let range = vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(1);
    image_range(device, cmd, image, range, layouts, src, dst);
}

fn image_range(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let barrier = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)
        .old_layout(layouts.0)
        .new_layout(layouts.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)];
    let info = vk::DependencyInfo::default().image_memory_barriers(&barrier);
    // SAFETY: cmd is recording.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &info) };
}

/// Compute-shader writes → compute-shader reads and writes (between two dispatches).
pub fn compute_to_compute(device: &Device, cmd: vk::CommandBuffer) {
    let stage = vk::PipelineStageFlags2::COMPUTE_SHADER;
    memory(
        device,
        cmd,
        (stage, vk::AccessFlags2::SHADER_WRITE | vk::AccessFlags2::SHADER_READ),
        (stage, vk::AccessFlags2::SHADER_READ | vk::AccessFlags2::SHADER_WRITE),
    );
}
