//! Samplers.
use crate::{Device, Result};
use ash::vk;
use std::sync::Arc;

/// How to create a [`Sampler`].
#[derive(Clone, Debug)]
pub struct SamplerDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Linear (true) or nearest filtering.
    pub linear: bool,
    /// Addressing on all axes.
    pub address: vk::SamplerAddressMode,
}

/// A sampler; destroyed on drop.
pub struct Sampler {
    device: Arc<Device>,
    raw: vk::Sampler,
}

impl Sampler {
    /// Creates the sampler.
    pub fn new(device: &Arc<Device>, desc: &SamplerDesc) -> Result<Sampler> {
        let filter = if desc.linear { vk::Filter::LINEAR } else { vk::Filter::NEAREST };
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(desc.address)
            .address_mode_v(desc.address)
            .address_mode_w(desc.address)
            .max_lod(0.0);
        // SAFETY: valid device and create-info.
        let raw = unsafe { device.raw.create_sampler(&info, None) }?;
        device.set_name(raw, desc.name);
        Ok(Sampler { device: device.clone(), raw })
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::Sampler {
        self.raw
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the GPU no longer uses it.
        unsafe { self.device.raw.destroy_sampler(self.raw, None) };
    }
}
