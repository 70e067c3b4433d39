//! Buffers with gpu-allocator memory.
use crate::{Device, Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// How to create a [`Buffer`].
#[derive(Clone, Debug)]
pub struct BufferDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Size in bytes (> 0).
    pub size: u64,
    /// Usage flags.
    pub usage: vk::BufferUsageFlags,
    /// Where the memory lives; `CpuToGpu` and `GpuToCpu` are mapped.
    pub location: MemoryLocation,
}

/// A buffer and its memory; destroyed on drop.
pub struct Buffer {
    device: Arc<Device>,
    raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
}

impl Buffer {
    /// Creates the buffer.
    pub fn new(device: &Arc<Device>, desc: &BufferDesc) -> Result<Buffer> {
        if desc.size == 0 {
            return Err(Error::Invalid(format!("buffer {:?} has size 0", desc.name)));
        }
        let families = device.sharing_families();
        let mut info = vk::BufferCreateInfo::default().size(desc.size).usage(desc.usage);
        info = if families.len() > 1 {
            info.sharing_mode(vk::SharingMode::CONCURRENT).queue_family_indices(&families)
        } else {
            info.sharing_mode(vk::SharingMode::EXCLUSIVE)
        };
        // SAFETY: valid device and create-info.
        let raw = unsafe { device.raw.create_buffer(&info, None) }?;
        // SAFETY: raw is a live buffer.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = device.allocator().and_then(|mut a| {
            a.allocate(&AllocationCreateDesc {
                name: desc.name,
                requirements,
                location: desc.location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(Error::from)
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: not bound or used yet.
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        let buffer = Buffer { device: device.clone(), raw, allocation: Some(allocation), size: desc.size };
        let alloc = buffer.allocation.as_ref().ok_or_else(|| Error::Invalid("allocation missing".into()))?;
        // SAFETY: memory from the allocator matches the requirements of raw.
        unsafe { device.raw.bind_buffer_memory(raw, alloc.memory(), alloc.offset()) }?;
        device.set_name(raw, desc.name);
        Ok(buffer)
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Device memory the buffer's allocation takes, in bytes (≥ [`Buffer::size`]).
    pub fn memory_bytes(&self) -> u64 {
        self.allocation.as_ref().map_or(0, |a| a.size())
    }

    /// Copies `data` into a mapped buffer at `offset`.
    pub fn write(&mut self, offset: u64, data: &[u8]) -> Result<()> {
        let end = offset.checked_add(data.len() as u64).filter(|&e| e <= self.size);
        let slice = self.allocation.as_mut().and_then(|a| a.mapped_slice_mut());
        match (end, slice) {
            (Some(_), Some(s)) => {
                s[offset as usize..offset as usize + data.len()].copy_from_slice(data);
                Ok(())
            }
            (None, _) => Err(Error::Invalid(format!(
                "write of {} bytes at {offset} past buffer end {}",
                data.len(),
                self.size
            ))),
            (_, None) => Err(Error::Invalid("buffer is not host-visible".into())),
        }
    }

    /// The contents of a mapped buffer.
    pub fn read(&self) -> Result<Vec<u8>> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| s[..self.size as usize].to_vec())
            .ok_or_else(|| Error::Invalid("buffer is not host-visible".into()))
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the GPU no longer uses the buffer.
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        if let (Some(a), Ok(mut alloc)) = (self.allocation.take(), self.device.allocator()) {
            let _ = alloc.free(a);
        }
    }
}
