//! A window's swapchain (VK_KHR_swapchain on a surface the caller made, for example with
//! ash-window): format and present-mode choice, acquire, present, recreate on resize.
use crate::{Device, Error, Result};
use ash::vk;
use std::sync::Arc;

/// A swapchain and the surface it presents to; both destroyed on drop.
pub struct Swapchain {
    device: Arc<Device>,
    surface_loader: ash::khr::surface::Instance,
    loader: ash::khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    raw: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    format: vk::Format,
    extent: [u32; 2],
    usage: vk::ImageUsageFlags,
}

impl Swapchain {
    /// The device extension a swapchain needs (enable it with `DeviceDesc::extensions`).
    pub const EXTENSION: &'static std::ffi::CStr = ash::khr::swapchain::NAME;

    /// A swapchain of about `size` pixels on `surface`, which it takes over. The graphics
    /// queue must be able to present to it.
    pub fn new(device: &Arc<Device>, surface: vk::SurfaceKHR, size: [u32; 2]) -> Result<Swapchain> {
        let inst = device.instance();
        let surface_loader = ash::khr::surface::Instance::new(inst.entry(), inst.raw());
        let loader = ash::khr::swapchain::Device::new(inst.raw(), device.raw());
        // SAFETY: valid physical device, family and surface.
        let ok = unsafe {
            surface_loader.get_physical_device_surface_support(
                device.physical(),
                device.graphics_queue().family,
                surface,
            )
        }?;
        if !ok {
            // SAFETY: the surface is ours now and unused.
            unsafe { surface_loader.destroy_surface(surface, None) };
            return Err(Error::Invalid("the graphics queue cannot present to this window".into()));
        }
        let mut s = Swapchain {
            device: device.clone(),
            surface_loader,
            loader,
            surface,
            raw: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format: vk::Format::B8G8R8A8_UNORM,
            extent: size,
            usage: vk::ImageUsageFlags::empty(),
        };
        s.recreate(size)?;
        Ok(s)
    }

    /// Rebuilds the swapchain for a window of `size` pixels (after a resize). The GPU must
    /// be done with the old images.
    pub fn recreate(&mut self, size: [u32; 2]) -> Result<()> {
        let pd = self.device.physical();
        // SAFETY: valid physical device and surface.
        let caps = unsafe { self.surface_loader.get_physical_device_surface_capabilities(pd, self.surface) }?;
        // SAFETY: as above.
        let formats = unsafe { self.surface_loader.get_physical_device_surface_formats(pd, self.surface) }?;
        let chosen = formats
            .iter()
            .find(|f| f.format == vk::Format::B8G8R8A8_UNORM)
            .or(formats.first())
            .copied()
            .ok_or_else(|| Error::Invalid("the surface offers no format".into()))?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: size[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: size[1].clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|a| caps.supported_composite_alpha.contains(*a))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        // Read-back of the presented picture (the demo's window screenshot) where offered.
        let usage = vk::ImageUsageFlags::TRANSFER_DST
            | vk::ImageUsageFlags::COLOR_ATTACHMENT
            | (caps.supported_usage_flags & vk::ImageUsageFlags::TRANSFER_SRC);
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(chosen.format)
            .image_color_space(chosen.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(alpha)
            .present_mode(vk::PresentModeKHR::FIFO)
            .clipped(true)
            .old_swapchain(self.raw);
        // SAFETY: valid create-info; the old swapchain is retired by this call.
        let raw = unsafe { self.loader.create_swapchain(&info, None) }?;
        if self.raw != vk::SwapchainKHR::null() {
            // SAFETY: retired above; the caller waited for the GPU.
            unsafe { self.loader.destroy_swapchain(self.raw, None) };
        }
        self.raw = raw;
        // SAFETY: the swapchain just made.
        self.images = unsafe { self.loader.get_swapchain_images(raw) }?;
        self.format = chosen.format;
        self.usage = usage;
        self.extent = [extent.width, extent.height];
        Ok(())
    }

    /// The next image's index, signalling `signal` when it may be written; `None` when the
    /// swapchain is out of date (recreate it).
    pub fn acquire(&self, signal: vk::Semaphore) -> Result<Option<u32>> {
        // SAFETY: a valid swapchain and an unsignalled binary semaphore.
        match unsafe { self.loader.acquire_next_image(self.raw, u64::MAX, signal, vk::Fence::null()) } {
            Ok((i, _)) => Ok(Some(i)),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// Presents image `index` on the graphics queue once `wait` is signalled; false when the
    /// swapchain is out of date or suboptimal (recreate it).
    pub fn present(&self, index: u32, wait: vk::Semaphore) -> Result<bool> {
        let (waits, chains, indices) = ([wait], [self.raw], [index]);
        let info =
            vk::PresentInfoKHR::default().wait_semaphores(&waits).swapchains(&chains).image_indices(&indices);
        // SAFETY: the image was acquired and rendered; the semaphore is signalled by that work.
        match unsafe { self.loader.queue_present(self.device.graphics_queue().raw, &info) } {
            Ok(suboptimal) => Ok(!suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// Image `index`.
    pub fn image(&self, index: u32) -> vk::Image {
        self.images[index as usize]
    }

    /// How many images.
    pub fn image_count(&self) -> usize {
        self.images.len()
    }

    /// Width and height, pixels.
    pub fn extent(&self) -> [u32; 2] {
        self.extent
    }

    /// The images' format.
    /// Whether the images can be copied from (TRANSFER_SRC), for a read-back of what is shown.
    pub fn readable(&self) -> bool {
        self.usage.contains(vk::ImageUsageFlags::TRANSFER_SRC)
    }

    /// The images' format.
    pub fn format(&self) -> vk::Format {
        self.format
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        // SAFETY: the owner waited for the GPU; both are ours.
        unsafe {
            self.loader.destroy_swapchain(self.raw, None);
            self.surface_loader.destroy_surface(self.surface, None);
        }
    }
}

/// A binary semaphore (acquire and present need them); destroyed on drop.
pub struct BinarySemaphore {
    device: Arc<Device>,
    raw: vk::Semaphore,
}

impl BinarySemaphore {
    /// A new, unsignalled semaphore.
    pub fn new(device: &Arc<Device>) -> Result<BinarySemaphore> {
        // SAFETY: valid device.
        let raw = unsafe { device.raw().create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }?;
        Ok(BinarySemaphore { device: device.clone(), raw })
    }

    /// The handle.
    pub fn raw(&self) -> vk::Semaphore {
        self.raw
    }
}

impl Drop for BinarySemaphore {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees no pending use.
        unsafe { self.device.raw().destroy_semaphore(self.raw, None) };
    }
}
