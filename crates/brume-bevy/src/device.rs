//! Bevy's Vulkan device, as Brume's: the features Brume needs are switched on when wgpu
//! creates the device ([`request_features`]), then the device is wrapped once
//! ([`wrap`]) with `brume_vk::Device::from_raw`: no second device, no second queue.
use ash::vk;
use bevy::prelude::App;
use bevy::render::renderer::raw_vulkan_init::{AdditionalVulkanFeatures, RawVulkanInitSettings};
use bevy::render::renderer::RenderDevice;
use std::sync::Arc;
use wgpu::hal::api::Vulkan;

/// In `AdditionalVulkanFeatures` when the device was created with what Brume needs.
pub(crate) struct BrumeVulkanFeatures;

/// Asks wgpu to enable, at device creation, the features Brume uses and wgpu does not:
/// synchronization2 (Brume's barriers) and hostQueryReset (its profiler). (timeline
/// semaphores wgpu enables itself; storage writes without a format are core in 1.3.)
/// Must run before Bevy's `RenderPlugin` is built: false when it is too late.
pub(crate) fn request_features(app: &mut App) -> bool {
    if app.is_plugin_added::<bevy::render::RenderPlugin>() {
        return false;
    }
    let mut settings = app.world_mut().get_resource_or_init::<RawVulkanInitSettings>();
    // SAFETY: the callback only adds features the physical device reports.
    unsafe {
        settings.add_create_device_callback(|args, adapter, features| {
            let instance = adapter.shared_instance().raw_instance();
            let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
            let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
            let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12).push_next(&mut f13);
            // SAFETY (the callback runs inside the unsafe block): valid instance and
            // physical device; the chain outlives the call.
            instance.get_physical_device_features2(adapter.raw_physical_device(), &mut f2);
            if f13.synchronization2 == vk::FALSE || f12.host_query_reset == vk::FALSE {
                return;
            }
            // The chain must outlive vkCreateDevice, which runs after this callback
            // returns: two small structs, leaked once per device creation.
            let sync2 = Box::leak(Box::new(
                vk::PhysicalDeviceSynchronization2Features::default().synchronization2(true),
            ));
            let reset = Box::leak(Box::new(
                vk::PhysicalDeviceHostQueryResetFeatures::default().host_query_reset(true),
            ));
            let info = std::mem::take(args.create_info);
            *args.create_info = info.push_next(sync2).push_next(reset);
            features.insert::<BrumeVulkanFeatures>();
        });
    }
    true
}

/// Whether the device was created with Brume's features.
pub(crate) fn has_features(features: Option<&AdditionalVulkanFeatures>) -> bool {
    features.is_some_and(|f| f.has::<BrumeVulkanFeatures>())
}

/// Brume's view of Bevy's device: the same `VkDevice`, its one queue, a Brume allocator
/// and command pool on it (destroyed with it; the device itself stays Bevy's).
pub(crate) fn wrap(render_device: &RenderDevice) -> Result<Arc<brume_vk::Device>, String> {
    // SAFETY: only handles are copied out; the guard is dropped at the end of the block.
    let (entry, instance, physical, device, queue, debug_utils) = unsafe {
        let hal = render_device.wgpu_device().as_hal::<Vulkan>().ok_or("Bevy's renderer is not on Vulkan")?;
        let shared = hal.shared_instance();
        (
            shared.entry().clone(),
            shared.raw_instance().clone(),
            hal.raw_physical_device(),
            hal.raw_device().clone(),
            (hal.queue_family_index(), hal.queue_index()),
            shared.extensions().contains(&ash::ext::debug_utils::NAME),
        )
    };
    let instance = brume_vk::Instance::from_raw(entry, instance, debug_utils);
    brume_vk::Device::from_raw(brume_vk::ForeignDeviceDesc {
        instance,
        physical,
        device,
        graphics: queue,
        compute: None,
    })
    .map_err(|e| e.to_string())
}
