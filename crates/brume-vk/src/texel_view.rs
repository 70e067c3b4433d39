//! Texel views: a buffer read as an array of formatted texels (`Buffer<float4>` in HLSL, a
//! uniform texel buffer). lavapipe reads a storage buffer inside control flow one lane at a
//! time, each load behind its own bounds check; a texel fetch is one gather for all lanes,
//! so the tables the fog reads per cell and per light are bound this way
//! (docs/frame-plan.md, "Tables as texel buffers").
use crate::{Buffer, Device, Error, Result};
use ash::vk;
use std::sync::Arc;

/// A view of a whole [`Buffer`] as texels of one format; destroyed on drop. The buffer must
/// have been created with `UNIFORM_TEXEL_BUFFER` usage and outlive the view.
pub struct TexelView {
    device: Arc<Device>,
    raw: vk::BufferView,
}

impl TexelView {
    /// Views all of `buffer` as `format` texels (e.g. `R32G32B32A32_SFLOAT`).
    pub fn new(device: &Arc<Device>, buffer: &Buffer, format: vk::Format, name: &str) -> Result<TexelView> {
        if buffer.size() == 0 {
            return Err(Error::Invalid(format!("texel view {name:?} of an empty buffer")));
        }
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw())
            .format(format)
            .offset(0)
            .range(vk::WHOLE_SIZE);
        // SAFETY: valid device, live buffer.
        let raw = unsafe { device.raw.create_buffer_view(&info, None) }?;
        device.set_name(raw, name);
        Ok(TexelView { device: device.clone(), raw })
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::BufferView {
        self.raw
    }
}

impl Drop for TexelView {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the GPU no longer uses it.
        unsafe { self.device.raw.destroy_buffer_view(self.raw, None) };
    }
}
