//! 2D and 3D images with a default view.
use crate::{Device, Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// How to create an [`Image`].
#[derive(Clone, Debug)]
pub struct ImageDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Width, height, depth in texels.
    pub extent: [u32; 3],
    /// A 3D image (and view), even when its depth is 1 (a 1-slice froxel volume is
    /// still read as a `Texture3D`).
    pub is_3d: bool,
    /// Texel format.
    pub format: vk::Format,
    /// Usage flags.
    pub usage: vk::ImageUsageFlags,
}

impl<'a> ImageDesc<'a> {
    /// A 2D image.
    pub fn d2(
        name: &'a str,
        width: u32,
        height: u32,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
    ) -> Self {
        ImageDesc { name, extent: [width, height, 1], is_3d: false, format, usage }
    }

    /// A 3D image.
    pub fn d3(name: &'a str, extent: [u32; 3], format: vk::Format, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc { name, extent, is_3d: true, format, usage }
    }
}

/// Whether `format` is a depth format.
pub fn is_depth(format: vk::Format) -> bool {
    matches!(
        format,
        vk::Format::D32_SFLOAT
            | vk::Format::D16_UNORM
            | vk::Format::D24_UNORM_S8_UINT
            | vk::Format::D32_SFLOAT_S8_UINT
    )
}

/// An image, its memory and a view of the whole image; destroyed on drop.
pub struct Image {
    device: Arc<Device>,
    raw: vk::Image,
    view: vk::ImageView,
    allocation: Option<Allocation>,
    extent: [u32; 3],
    format: vk::Format,
    usage: vk::ImageUsageFlags,
}

impl Image {
    /// Creates the image (layout UNDEFINED) and its view.
    pub fn new(device: &Arc<Device>, desc: &ImageDesc) -> Result<Image> {
        if desc.extent.contains(&0) {
            return Err(Error::Invalid(format!("image {:?} has a zero extent {:?}", desc.name, desc.extent)));
        }
        let is_3d = desc.is_3d || desc.extent[2] > 1;
        let families = device.sharing_families();
        let info = vk::ImageCreateInfo::default()
            .image_type(if is_3d { vk::ImageType::TYPE_3D } else { vk::ImageType::TYPE_2D })
            .format(desc.format)
            .extent(vk::Extent3D { width: desc.extent[0], height: desc.extent[1], depth: desc.extent[2] })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // Shared between the graphics and compute families when they differ (see
        // Device::sharing_families): no ownership transfers between the fog's queues.
        let info = if families.len() > 1 {
            info.sharing_mode(vk::SharingMode::CONCURRENT).queue_family_indices(&families)
        } else {
            info.sharing_mode(vk::SharingMode::EXCLUSIVE)
        };
        // SAFETY: valid device and create-info.
        let raw = unsafe { device.raw.create_image(&info, None) }?;
        // SAFETY: live image.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let allocation = device.allocator().and_then(|mut a| {
            a.allocate(&AllocationCreateDesc {
                name: desc.name,
                requirements,
                location: MemoryLocation::GpuOnly,
                linear: false,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(Error::from)
        });
        let mut image = Image {
            device: device.clone(),
            raw,
            view: vk::ImageView::null(),
            allocation: None,
            extent: desc.extent,
            format: desc.format,
            usage: desc.usage,
        };
        image.allocation = Some(allocation?);
        let alloc = image.allocation.as_ref().ok_or_else(|| Error::Invalid("allocation missing".into()))?;
        // SAFETY: memory matches the image's requirements.
        unsafe { device.raw.bind_image_memory(raw, alloc.memory(), alloc.offset()) }?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(if is_3d { vk::ImageViewType::TYPE_3D } else { vk::ImageViewType::TYPE_2D })
            .format(desc.format)
            .subresource_range(image.subresource_range());
        // SAFETY: bound image.
        image.view = unsafe { device.raw.create_image_view(&view_info, None) }?;
        device.set_name(raw, desc.name);
        device.set_name(image.view, desc.name);
        Ok(image)
    }

    /// Device memory the image's allocation takes, in bytes.
    pub fn memory_bytes(&self) -> u64 {
        self.allocation.as_ref().map_or(0, |a| a.size())
    }

    /// The raw image.
    pub fn raw(&self) -> vk::Image {
        self.raw
    }

    /// The view of the whole image.
    pub fn view(&self) -> vk::ImageView {
        self.view
    }

    /// Extent in texels.
    pub fn extent(&self) -> [u32; 3] {
        self.extent
    }

    /// The usage it was created with.
    pub fn usage(&self) -> vk::ImageUsageFlags {
        self.usage
    }

    /// Format.
    pub fn format(&self) -> vk::Format {
        self.format
    }

    /// Colour or depth aspect, all of it.
    pub fn subresource_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.aspect(),
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        }
    }

    /// The image's aspect.
    pub fn aspect(&self) -> vk::ImageAspectFlags {
        if is_depth(self.format) {
            vk::ImageAspectFlags::DEPTH
        } else {
            vk::ImageAspectFlags::COLOR
        }
    }

    /// Bytes per texel of the formats Brume uses.
    pub fn texel_size(&self) -> Result<u64> {
        Ok(match self.format {
            vk::Format::R32G32B32A32_SFLOAT => 16,
            vk::Format::R16G16B16A16_SFLOAT => 8,
            vk::Format::R32_SFLOAT
            | vk::Format::D32_SFLOAT
            | vk::Format::R8G8B8A8_UNORM
            | vk::Format::B8G8R8A8_UNORM
            | vk::Format::R32_UINT => 4,
            f => return Err(Error::Invalid(format!("no texel size known for {f:?}"))),
        })
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the GPU no longer uses the image.
        unsafe {
            if self.view != vk::ImageView::null() {
                self.device.raw.destroy_image_view(self.view, None);
            }
            self.device.raw.destroy_image(self.raw, None);
        }
        if let (Some(a), Ok(mut alloc)) = (self.allocation.take(), self.device.allocator()) {
            let _ = alloc.free(a);
        }
    }
}
