//! Command buffers with a pool of their own.
use crate::{Device, Result};
use ash::vk;
use std::sync::Arc;

/// A primary command buffer and the pool it came from; destroyed on drop.
pub struct CommandBuffer {
    device: Arc<Device>,
    pool: vk::CommandPool,
    raw: vk::CommandBuffer,
}

impl CommandBuffer {
    /// A command buffer for queue family `family`.
    pub fn new(device: &Arc<Device>, family: u32, name: &str) -> Result<CommandBuffer> {
        let info = vk::CommandPoolCreateInfo::default().queue_family_index(family);
        // SAFETY: valid device.
        let pool = unsafe { device.raw.create_command_pool(&info, None) }?;
        let alloc = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
        // SAFETY: valid pool.
        let raw = match unsafe { device.raw.allocate_command_buffers(&alloc) } {
            Ok(b) => b[0],
            Err(e) => {
                // SAFETY: nothing allocated from it.
                unsafe { device.raw.destroy_command_pool(pool, None) };
                return Err(e.into());
            }
        };
        device.set_name(raw, name);
        Ok(CommandBuffer { device: device.clone(), pool, raw })
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::CommandBuffer {
        self.raw
    }

    /// Resets the pool and begins recording (the previous submission must have finished).
    pub fn begin(&mut self) -> Result<vk::CommandBuffer> {
        // SAFETY: the caller guarantees the buffer is not pending.
        unsafe {
            self.device.raw.reset_command_pool(self.pool, vk::CommandPoolResetFlags::empty())?;
            let begin =
                vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            self.device.raw.begin_command_buffer(self.raw, &begin)?;
        }
        Ok(self.raw)
    }

    /// Ends recording.
    pub fn end(&mut self) -> Result<()> {
        // SAFETY: recording.
        unsafe { self.device.raw.end_command_buffer(self.raw) }?;
        Ok(())
    }
}

impl Drop for CommandBuffer {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the buffer is not pending.
        unsafe { self.device.raw.destroy_command_pool(self.pool, None) };
    }
}
