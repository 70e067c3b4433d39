//! Upload and read-back helpers (staging buffer + one-shot submission).
use crate::{barrier, Buffer, BufferDesc, Device, Error, Image, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

impl Buffer {
    /// A device-local buffer filled with `data` (usage gets TRANSFER_DST added).
    pub fn with_data(
        device: &Arc<Device>,
        name: &str,
        usage: vk::BufferUsageFlags,
        data: &[u8],
    ) -> Result<Buffer> {
        let size = data.len() as u64;
        let buffer = Buffer::new(
            device,
            &BufferDesc {
                name,
                size,
                usage: usage | vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuOnly,
            },
        )?;
        let mut staging = Buffer::new(
            device,
            &BufferDesc {
                name: "staging upload",
                size,
                usage: vk::BufferUsageFlags::TRANSFER_SRC,
                location: MemoryLocation::CpuToGpu,
            },
        )?;
        staging.write(0, data)?;
        device.submit_and_wait(|cmd| {
            let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size }];
            // SAFETY: both buffers are live and large enough.
            unsafe { device.raw.cmd_copy_buffer(cmd, staging.raw(), buffer.raw(), &region) };
            Ok(())
        })?;
        Ok(buffer)
    }

    /// Copies a (device-local) buffer back to the host. The buffer must have
    /// TRANSFER_SRC usage; earlier GPU writes must be finished (this waits on the queue).
    pub fn read_back(&self, device: &Arc<Device>) -> Result<Vec<u8>> {
        let staging = Buffer::new(
            device,
            &BufferDesc {
                name: "staging read-back",
                size: self.size(),
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuToCpu,
            },
        )?;
        device.submit_and_wait(|cmd| {
            barrier::memory(
                device,
                cmd,
                (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::MEMORY_WRITE),
                (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ),
            );
            let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: self.size() }];
            // SAFETY: both buffers live, sizes equal.
            unsafe { device.raw.cmd_copy_buffer(cmd, self.raw(), staging.raw(), &region) };
            barrier::memory(
                device,
                cmd,
                (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE),
                (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
            );
            Ok(())
        })?;
        staging.read()
    }
}

fn whole_copy(image: &Image) -> vk::BufferImageCopy {
    let [w, h, d] = image.extent();
    vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: image.aspect(),
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D { width: w, height: h, depth: d },
    }
}

impl Image {
    /// Size of the whole image in bytes.
    pub fn byte_size(&self) -> Result<u64> {
        let [w, h, d] = self.extent();
        Ok(w as u64 * h as u64 * d as u64 * self.texel_size()?)
    }

    /// Fills the image with `data` (tightly packed texels) and leaves it in `final_layout`.
    /// The image must have TRANSFER_DST usage and be UNDEFINED before.
    pub fn upload(&self, device: &Arc<Device>, data: &[u8], final_layout: vk::ImageLayout) -> Result<()> {
        if data.len() as u64 != self.byte_size()? {
            return Err(Error::Invalid(format!(
                "upload of {} bytes into an image of {}",
                data.len(),
                self.byte_size()?
            )));
        }
        let mut staging = Buffer::new(
            device,
            &BufferDesc {
                name: "staging image upload",
                size: data.len() as u64,
                usage: vk::BufferUsageFlags::TRANSFER_SRC,
                location: MemoryLocation::CpuToGpu,
            },
        )?;
        staging.write(0, data)?;
        device.submit_and_wait(|cmd| {
            let none = (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE);
            let copy = (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE);
            barrier::image(
                device,
                cmd,
                self,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_DST_OPTIMAL),
                none,
                copy,
            );
            // SAFETY: live image in TRANSFER_DST layout, staging large enough.
            unsafe {
                device.raw.cmd_copy_buffer_to_image(
                    cmd,
                    staging.raw(),
                    self.raw(),
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &[whole_copy(self)],
                )
            };
            barrier::image(
                device,
                cmd,
                self,
                (vk::ImageLayout::TRANSFER_DST_OPTIMAL, final_layout),
                copy,
                (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::MEMORY_READ),
            );
            Ok(())
        })
    }

    /// Reads the whole image back (it must be in `layout` with TRANSFER_SRC usage, and the
    /// GPU writes to it must have been submitted). The layout is kept.
    pub fn read_back(&self, device: &Arc<Device>, layout: vk::ImageLayout) -> Result<Vec<u8>> {
        let staging = Buffer::new(
            device,
            &BufferDesc {
                name: "staging image read-back",
                size: self.byte_size()?,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuToCpu,
            },
        )?;
        device.submit_and_wait(|cmd| {
            let all = (
                vk::PipelineStageFlags2::ALL_COMMANDS,
                vk::AccessFlags2::MEMORY_WRITE | vk::AccessFlags2::MEMORY_READ,
            );
            let copy = (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ);
            barrier::image(device, cmd, self, (layout, vk::ImageLayout::TRANSFER_SRC_OPTIMAL), all, copy);
            // SAFETY: live image in TRANSFER_SRC layout.
            unsafe {
                device.raw.cmd_copy_image_to_buffer(
                    cmd,
                    self.raw(),
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    staging.raw(),
                    &[whole_copy(self)],
                )
            };
            barrier::image(device, cmd, self, (vk::ImageLayout::TRANSFER_SRC_OPTIMAL, layout), copy, all);
            barrier::memory(
                device,
                cmd,
                (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE),
                (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
            );
            Ok(())
        })?;
        staging.read()
    }
}
