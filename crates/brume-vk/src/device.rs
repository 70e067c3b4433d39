//! The logical device: queues, allocator, pipeline cache, debug names and labels.
use crate::{
    choose_physical_device, plan_queues, Error, Instance, InstanceDesc, PhysicalDeviceInfo, QueueFamilyDesc,
    Result,
};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// An engine's own device, for [`Device::from_raw`]. The engine keeps ownership: Brume
/// creates its allocator, pipeline cache and one command pool on it and destroys only those.
pub struct ForeignDeviceDesc {
    /// The engine's instance, wrapped by [`Instance::from_raw`].
    pub instance: Arc<Instance>,
    /// The physical device the engine chose.
    pub physical: vk::PhysicalDevice,
    /// The engine's device, created with the features [`Device::REQUIRED`] lists.
    pub device: ash::Device,
    /// The graphics (+compute) queue family and the queue index within it.
    pub graphics: (u32, u32),
    /// A compute-only queue family and index for async compute, if the engine has one.
    pub compute: Option<(u32, u32)>,
}

/// The device memory a [`Device`]'s allocator holds ([`Device::memory_usage`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryUsage {
    /// Live allocations (buffers and images).
    pub allocations: u64,
    /// Bytes allocated to them.
    pub allocated_bytes: u64,
    /// `VkDeviceMemory` blocks the allocator holds.
    pub blocks: u64,
    /// Bytes in those blocks, used or not.
    pub block_bytes: u64,
}

/// How to create a [`Device`].
#[derive(Clone, Debug, Default)]
pub struct DeviceDesc {
    /// The instance to create it from.
    pub instance: InstanceDesc,
    /// Device name substring to pick; default: `BRUME_DEVICE` from the environment.
    pub device_name: Option<String>,
    /// More device extensions to enable (`VK_KHR_swapchain` for a window). Default none.
    pub extensions: Vec<std::ffi::CString>,
}

impl DeviceDesc {
    /// Validation and synchronization validation on: what every GPU test uses.
    pub fn validated() -> Self {
        DeviceDesc { instance: InstanceDesc::validated(), device_name: None, extensions: Vec::new() }
    }
}

/// A queue and its family.
#[derive(Clone, Copy, Debug)]
pub struct Queue {
    /// The raw queue.
    pub raw: vk::Queue,
    /// Its family index.
    pub family: u32,
    /// Nanoseconds per timestamp tick, and how many bits are valid (0: none).
    pub timestamp_bits: u32,
}

/// The logical device and what hangs off it. Everything created from it holds an
/// `Arc<Device>`, so it is destroyed last.
pub struct Device {
    pub(crate) instance: Arc<Instance>,
    pub(crate) physical: vk::PhysicalDevice,
    pub(crate) raw: ash::Device,
    graphics: Queue,
    compute: Queue,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    debug_utils: Option<ash::ext::debug_utils::Device>,
    pipeline_cache: vk::PipelineCache,
    name: String,
    properties: vk::PhysicalDeviceProperties,
    command_pool: Mutex<vk::CommandPool>,
    /// False for an engine's device wrapped by [`Device::from_raw`].
    owned: bool,
    blocking_submits: AtomicU64,
    pipelines_created: AtomicU64,
    /// VK_EXT_calibrated_timestamps, when the device offers the device and
    /// CLOCK_MONOTONIC time domains (set once, after creation).
    calibrated: std::sync::OnceLock<ash::ext::calibrated_timestamps::Device>,
}

impl Device {
    /// What Brume needs of a device: Vulkan 1.3 with these features enabled. (The host
    /// renderer in brume-host also uses dynamicRendering.)
    pub const REQUIRED: &'static [&'static str] = &[
        "Vulkan 1.3",
        "synchronization2 (1.3)",
        "timelineSemaphore (1.2)",
        "hostQueryReset (1.2, for the profiler)",
        "shaderStorageImageWriteWithoutFormat (1.0)",
    ];

    /// Which of [`Device::REQUIRED`] `physical` lacks (empty: it has them all).
    pub fn missing_features(instance: &Instance, physical: vk::PhysicalDevice) -> Vec<&'static str> {
        let inst = &instance.raw;
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12).push_next(&mut f13);
        // SAFETY: valid instance and physical device; the chain outlives the call.
        let props = unsafe {
            inst.get_physical_device_features2(physical, &mut f2);
            inst.get_physical_device_properties(physical)
        };
        let base = f2.features;
        let mut missing = Vec::new();
        if vk::api_version_major(props.api_version) < 1
            || (vk::api_version_major(props.api_version) == 1 && vk::api_version_minor(props.api_version) < 3)
        {
            missing.push(Self::REQUIRED[0]);
        }
        for (have, name) in [
            (f13.synchronization2, Self::REQUIRED[1]),
            (f12.timeline_semaphore, Self::REQUIRED[2]),
            (f12.host_query_reset, Self::REQUIRED[3]),
            (base.shader_storage_image_write_without_format, Self::REQUIRED[4]),
        ] {
            if have == vk::FALSE {
                missing.push(name);
            }
        }
        missing
    }

    /// Wraps an engine's own device (see [`ForeignDeviceDesc`]). Fails, naming them, when
    /// the physical device lacks any of [`Device::REQUIRED`]; the engine must also have
    /// enabled them when it created the device (Vulkan gives no way to ask afterwards).
    pub fn from_raw(desc: ForeignDeviceDesc) -> Result<Arc<Device>> {
        let ForeignDeviceDesc { instance, physical, device: raw, graphics, compute } = desc;
        let missing = Self::missing_features(&instance, physical);
        if !missing.is_empty() {
            return Err(Error::NoDevice(format!("the engine's device lacks {}", missing.join(", "))));
        }
        let inst = &instance.raw;
        // SAFETY: valid physical device.
        let properties = unsafe { inst.get_physical_device_properties(physical) };
        // SAFETY: as above.
        let families = unsafe { inst.get_physical_device_queue_family_properties(physical) };
        let queue = |(family, index): (u32, u32)| -> Result<Queue> {
            let f = families
                .get(family as usize)
                .filter(|f| index < f.queue_count)
                .ok_or_else(|| Error::Invalid(format!("queue {index} of family {family} does not exist")))?;
            // SAFETY: the engine created the device with this queue.
            let raw_queue = unsafe { raw.get_device_queue(family, index) };
            Ok(Queue { raw: raw_queue, family, timestamp_bits: f.timestamp_valid_bits })
        };
        let graphics = queue(graphics)?;
        if !families[graphics.family as usize]
            .queue_flags
            .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
        {
            return Err(Error::Invalid(format!(
                "queue family {} is not graphics + compute",
                graphics.family
            )));
        }
        let compute = match compute {
            Some(c) => queue(c)?,
            None => graphics,
        };
        let name =
            properties.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::finish(instance, physical, raw, graphics, compute, name, properties, false)
    }

    /// Creates instance and device as `desc` says.
    pub fn new(desc: &DeviceDesc) -> Result<Arc<Device>> {
        let instance = Instance::new(&desc.instance)?;
        let wanted = desc.device_name.clone().or_else(|| std::env::var("BRUME_DEVICE").ok());
        Self::from_instance_with(instance, wanted, &desc.extensions)
    }

    /// A device with validation and synchronization validation on, for tests.
    pub fn new_validated() -> Result<Arc<Device>> {
        Self::new(&DeviceDesc::validated())
    }

    /// Creates the device on an existing instance.
    pub fn from_instance(instance: Arc<Instance>, wanted: Option<String>) -> Result<Arc<Device>> {
        Self::from_instance_with(instance, wanted, &[])
    }

    /// [`Device::from_instance`] with more device extensions enabled.
    pub fn from_instance_with(
        instance: Arc<Instance>,
        wanted: Option<String>,
        extra_extensions: &[std::ffi::CString],
    ) -> Result<Arc<Device>> {
        let inst = &instance.raw;
        // SAFETY: queries on a valid instance.
        let physicals = unsafe { inst.enumerate_physical_devices() }?;
        let infos: Vec<PhysicalDeviceInfo> = physicals
            .iter()
            .map(|&p| {
                // SAFETY: p comes from enumerate_physical_devices.
                let props = unsafe { inst.get_physical_device_properties(p) };
                PhysicalDeviceInfo {
                    name: props
                        .device_name_as_c_str()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    kind: props.device_type.into(),
                    api_version: props.api_version,
                }
            })
            .collect();
        let index = choose_physical_device(&infos, wanted.as_deref())?;
        let physical = physicals[index];
        // SAFETY: valid physical device.
        let properties = unsafe { inst.get_physical_device_properties(physical) };
        // SAFETY: as above.
        let families = unsafe { inst.get_physical_device_queue_family_properties(physical) };
        let table: Vec<QueueFamilyDesc> = families
            .iter()
            .map(|f| QueueFamilyDesc {
                flags: f.queue_flags,
                count: f.queue_count,
                timestamp_bits: f.timestamp_valid_bits,
            })
            .collect();
        let plan = plan_queues(&table).ok_or_else(|| {
            Error::NoDevice(format!("{} has no graphics+compute queue family", infos[index].name))
        })?;
        let priorities = [1.0f32];
        let mut queue_infos = vec![vk::DeviceQueueCreateInfo::default()
            .queue_family_index(plan.graphics.0)
            .queue_priorities(&priorities)];
        if plan.has_async_compute() {
            queue_infos.push(
                vk::DeviceQueueCreateInfo::default()
                    .queue_family_index(plan.compute.0)
                    .queue_priorities(&priorities),
            );
        }
        let mut f12 =
            vk::PhysicalDeviceVulkan12Features::default().timeline_semaphore(true).host_query_reset(true);
        let mut f13 =
            vk::PhysicalDeviceVulkan13Features::default().synchronization2(true).dynamic_rendering(true);
        let features = vk::PhysicalDeviceFeatures::default().shader_storage_image_write_without_format(true);
        let calibrated = calibration_domains(&instance, physical);
        let mut extensions: Vec<*const std::ffi::c_char> =
            extra_extensions.iter().map(|e| e.as_ptr()).collect();
        if calibrated {
            extensions.push(ash::ext::calibrated_timestamps::NAME.as_ptr());
        }
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_infos)
            .enabled_features(&features)
            .enabled_extension_names(&extensions)
            .push_next(&mut f12)
            .push_next(&mut f13);
        // SAFETY: valid physical device and create-info.
        let raw = unsafe { inst.create_device(physical, &info, None) }?;
        let queue = |(family, _): (u32, u32)| Queue {
            // SAFETY: the family was requested with one queue.
            raw: unsafe { raw.get_device_queue(family, 0) },
            family,
            timestamp_bits: table[family as usize].timestamp_bits,
        };
        let graphics = queue(plan.graphics);
        let compute = queue(plan.compute);
        let loader = calibrated.then(|| ash::ext::calibrated_timestamps::Device::new(inst, &raw));
        let device = Self::finish(
            instance,
            physical,
            raw,
            graphics,
            compute,
            infos[index].name.clone(),
            properties,
            true,
        )?;
        if let Some(l) = loader {
            let _ = device.calibrated.set(l);
        }
        Ok(device)
    }

    /// A pair of simultaneous readings (GPU timestamp ticks, CLOCK_MONOTONIC ns) and their
    /// maximum deviation in ns, when the device has calibrated timestamps.
    pub fn calibrated_timestamps(&self) -> Option<(u64, u64, u64)> {
        let loader = self.calibrated.get()?;
        let infos = [
            vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::DEVICE),
            vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::CLOCK_MONOTONIC),
        ];
        // SAFETY: the extension is enabled on this device; both domains were reported.
        let (t, deviation) = unsafe { loader.get_calibrated_timestamps(&infos) }.ok()?;
        Some((t[0], t[1], deviation))
    }

    /// What both constructors share: the allocator, the pipeline cache, the command pool.
    /// On failure an owned device is destroyed; a foreign one is left to the engine.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        instance: Arc<Instance>,
        physical: vk::PhysicalDevice,
        raw: ash::Device,
        graphics: Queue,
        compute: Queue,
        name: String,
        properties: vk::PhysicalDeviceProperties,
        owned: bool,
    ) -> Result<Arc<Device>> {
        let inst = &instance.raw;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: inst.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let destroy = |raw: &ash::Device| {
            if owned {
                // SAFETY: nothing else was created from the device yet.
                unsafe { raw.destroy_device(None) };
            }
        };
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => {
                destroy(&raw);
                return Err(e.into());
            }
        };
        let debug_utils = instance.debug_utils.then(|| ash::ext::debug_utils::Device::new(inst, &raw));
        // SAFETY: valid device.
        let pipeline_cache =
            match unsafe { raw.create_pipeline_cache(&vk::PipelineCacheCreateInfo::default(), None) } {
                Ok(c) => c,
                Err(e) => {
                    drop(allocator);
                    destroy(&raw);
                    return Err(e.into());
                }
            };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(graphics.family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid device.
        let command_pool = match unsafe { raw.create_command_pool(&pool_info, None) } {
            Ok(p) => p,
            Err(e) => {
                // SAFETY: nothing uses the cache yet.
                unsafe { raw.destroy_pipeline_cache(pipeline_cache, None) };
                drop(allocator);
                destroy(&raw);
                return Err(e.into());
            }
        };
        Ok(Arc::new(Device {
            name,
            instance,
            physical,
            raw,
            graphics,
            compute,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug_utils,
            pipeline_cache,
            properties,
            command_pool: Mutex::new(command_pool),
            owned,
            blocking_submits: AtomicU64::new(0),
            pipelines_created: AtomicU64::new(0),
            calibrated: std::sync::OnceLock::new(),
        }))
    }

    /// How many pipelines have been created on this device (a frame plan switching between
    /// cached variants creates none).
    pub fn pipelines_created(&self) -> u64 {
        self.pipelines_created.load(Ordering::Relaxed)
    }

    pub(crate) fn count_pipeline(&self) {
        self.pipelines_created.fetch_add(1, Ordering::Relaxed);
    }

    /// The device memory this device's allocator holds now: what is allocated to live
    /// buffers and images, and the blocks it took from the driver to hold them. An engine
    /// watches `allocated_bytes` for growth; a frame loop that holds steady keeps it flat.
    pub fn memory_usage(&self) -> Result<MemoryUsage> {
        let report = self.allocator()?.generate_report();
        Ok(MemoryUsage {
            allocations: report.allocations.len() as u64,
            allocated_bytes: report.total_allocated_bytes,
            block_bytes: report.total_capacity_bytes,
            blocks: report.blocks.len() as u64,
        })
    }

    /// How many times [`Device::submit_and_wait`] has run: the per-frame API of brume-fog
    /// never calls it (tested), so an engine's queue is never blocked by Brume.
    pub fn blocking_submits(&self) -> u64 {
        self.blocking_submits.load(Ordering::Relaxed)
    }

    /// The raw ash device, for hosts.
    pub fn raw(&self) -> &ash::Device {
        &self.raw
    }

    /// The instance.
    pub fn instance(&self) -> &Arc<Instance> {
        &self.instance
    }

    /// The physical device.
    pub fn physical(&self) -> vk::PhysicalDevice {
        self.physical
    }

    /// The device's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Nanoseconds per timestamp tick.
    pub fn timestamp_period_ns(&self) -> f32 {
        self.properties.limits.timestamp_period
    }

    /// The device limits.
    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.properties.limits
    }

    /// The graphics (+compute) queue.
    pub fn graphics_queue(&self) -> Queue {
        self.graphics
    }

    /// The async-compute queue; the graphics queue when the device has no compute-only family.
    pub fn compute_queue(&self) -> Queue {
        self.compute
    }

    /// The queue families a resource is shared between: the graphics and compute families
    /// when they differ (every brume-vk buffer and image is then created CONCURRENT, so
    /// the fog's compute phase and its apply pass can use them without ownership
    /// transfers), else just the graphics family (EXCLUSIVE).
    pub fn sharing_families(&self) -> Vec<u32> {
        if self.compute.family != self.graphics.family {
            vec![self.graphics.family, self.compute.family]
        } else {
            vec![self.graphics.family]
        }
    }

    /// Whether [`Device::compute_queue`] is a queue of its own.
    pub fn has_async_compute(&self) -> bool {
        self.compute.raw != self.graphics.raw
    }

    /// The pipeline cache every pipeline is created through.
    pub fn pipeline_cache(&self) -> vk::PipelineCache {
        self.pipeline_cache
    }

    /// The allocator.
    pub(crate) fn allocator(&self) -> Result<MutexGuard<'_, Allocator>> {
        self.allocator.lock().map_err(|_| Error::Invalid("allocator mutex poisoned".into()))
    }

    /// The validation log of the instance.
    pub fn validation_log(&self) -> Arc<crate::ValidationLog> {
        self.instance.validation_log()
    }

    /// Gives `handle` a debug name (no-op without debug utils).
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(d) = &self.debug_utils {
            let Ok(name) = std::ffi::CString::new(name) else { return };
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
            // SAFETY: handle is a live object of this device. Naming is best-effort.
            let _ = unsafe { d.set_debug_utils_object_name(&info) };
        }
    }

    /// Opens a debug label region in `cmd` (no-op without debug utils).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(d) = &self.debug_utils {
            let Ok(name) = std::ffi::CString::new(name) else { return };
            let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
            // SAFETY: cmd is recording.
            unsafe { d.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    /// Closes the region opened by [`Device::begin_label`].
    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(d) = &self.debug_utils {
            // SAFETY: cmd is recording and has an open label.
            unsafe { d.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Records commands with `record`, submits them to the graphics queue and waits.
    pub fn submit_and_wait<R>(&self, record: impl FnOnce(vk::CommandBuffer) -> Result<R>) -> Result<R> {
        self.blocking_submits.fetch_add(1, Ordering::Relaxed);
        let pool =
            self.command_pool.lock().map_err(|_| Error::Invalid("command pool mutex poisoned".into()))?;
        let alloc = vk::CommandBufferAllocateInfo::default().command_pool(*pool).command_buffer_count(1);
        // SAFETY: valid pool, used under its mutex.
        let cmd = unsafe { self.raw.allocate_command_buffers(&alloc) }?[0];
        let result = (|| {
            let begin =
                vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            // SAFETY: freshly allocated buffer.
            unsafe { self.raw.begin_command_buffer(cmd, &begin) }?;
            let out = record(cmd)?;
            // SAFETY: recording buffer; the fence is waited on and destroyed here.
            unsafe {
                self.raw.end_command_buffer(cmd)?;
                let fence = self.raw.create_fence(&vk::FenceCreateInfo::default(), None)?;
                let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
                let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
                let r = self
                    .raw
                    .queue_submit2(self.graphics.raw, &submit, fence)
                    .and_then(|_| self.raw.wait_for_fences(&[fence], true, u64::MAX));
                self.raw.destroy_fence(fence, None);
                r?;
            }
            Ok(out)
        })();
        // SAFETY: the submission finished (or never started).
        unsafe { self.raw.free_command_buffers(*pool, &[cmd]) };
        result
    }

    /// Waits until the device is idle.
    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: valid device.
        unsafe { self.raw.device_wait_idle() }?;
        Ok(())
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: all children hold Arc<Device>, so none is alive; the allocator is
        // dropped before the device it allocates from.
        unsafe {
            let _ = self.raw.device_wait_idle();
            if let Ok(pool) = self.command_pool.lock() {
                self.raw.destroy_command_pool(*pool, None);
            }
            self.raw.destroy_pipeline_cache(self.pipeline_cache, None);
            ManuallyDrop::drop(&mut self.allocator);
            if self.owned {
                self.raw.destroy_device(None);
            }
        }
    }
}

/// Whether `physical` offers VK_EXT_calibrated_timestamps with the device and
/// CLOCK_MONOTONIC domains (the profiler then puts GPU scopes on the CPU's clock too).
fn calibration_domains(instance: &Instance, physical: vk::PhysicalDevice) -> bool {
    // SAFETY: queries on a valid instance and physical device.
    let exts = unsafe { instance.raw.enumerate_device_extension_properties(physical) }.unwrap_or_default();
    let has = exts.iter().any(|e| {
        e.extension_name_as_c_str().map(|n| n == ash::ext::calibrated_timestamps::NAME).unwrap_or(false)
    });
    if !has {
        return false;
    }
    let loader = ash::ext::calibrated_timestamps::Instance::new(&instance.entry, &instance.raw);
    // SAFETY: the extension is there; a plain query.
    let domains =
        unsafe { loader.get_physical_device_calibrateable_time_domains(physical) }.unwrap_or_default();
    domains.contains(&vk::TimeDomainEXT::DEVICE) && domains.contains(&vk::TimeDomainEXT::CLOCK_MONOTONIC)
}
