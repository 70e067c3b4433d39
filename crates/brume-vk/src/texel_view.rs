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
    /// Views all of `buffer` as `format` texels: `R32_SFLOAT`, `R32_UINT` or
    /// `R32G32B32A32_SFLOAT`, the formats every Vulkan device reads as uniform texels. A
    /// buffer of more texels than the device's `maxTexelBufferElements` is an error that
    /// names the view (the spec's minimum is 65 536).
    pub fn new(device: &Arc<Device>, buffer: &Buffer, format: vk::Format, name: &str) -> Result<TexelView> {
        let texel = match format {
            vk::Format::R32_SFLOAT | vk::Format::R32_UINT => 4,
            vk::Format::R32G32B32A32_SFLOAT => 16,
            _ => {
                return Err(Error::Invalid(format!(
                    "texel view {name:?}: format {format:?} is not supported"
                )))
            }
        };
        if buffer.size() == 0 {
            return Err(Error::Invalid(format!("texel view {name:?} of an empty buffer")));
        }
        let texels = buffer.size() / texel;
        let max = u64::from(device.limits().max_texel_buffer_elements);
        if texels > max {
            return Err(Error::Invalid(format!(
                "texel view {name:?}: {texels} texels, and this device reads at most {max} (maxTexelBufferElements)"
            )));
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
