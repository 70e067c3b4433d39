//! Which of Bevy's frames the GPU has finished: a timeline semaphore that wgpu's next
//! submit (the frame's) signals with the frame's serial. The fog frees and reuses
//! per-frame data by these serials, and never records more than `frames_in_flight`
//! frames ahead of the GPU (it waits here first, which costs nothing while wgpu throttles).
use ash::vk;
use bevy::render::renderer::RenderQueue;
use brume_fog::FrameSerial;
use wgpu::hal::api::Vulkan;

/// Longest wait for an old frame before the fog skips a frame, nanoseconds.
const WAIT_NS: u64 = 5_000_000_000;

pub(crate) struct FrameClock {
    device: ash::Device,
    timeline: vk::Semaphore,
    /// The last serial handed out (0: none yet).
    last: u64,
}

impl FrameClock {
    pub(crate) fn new(device: &ash::Device) -> Result<FrameClock, vk::Result> {
        let mut kind = vk::SemaphoreTypeCreateInfo::default().semaphore_type(vk::SemaphoreType::TIMELINE);
        let info = vk::SemaphoreCreateInfo::default().push_next(&mut kind);
        // SAFETY: valid device; destroyed in Drop.
        let timeline = unsafe { device.create_semaphore(&info, None) }?;
        Ok(FrameClock { device: device.clone(), timeline, last: 0 })
    }

    /// The newest serial the GPU has finished.
    pub(crate) fn completed(&self) -> u64 {
        // SAFETY: valid timeline semaphore.
        unsafe { self.device.get_semaphore_counter_value(self.timeline) }.unwrap_or(0)
    }

    /// The next frame's serial, after waiting until at most `frames_in_flight − 1` earlier
    /// frames are unfinished; `None` when the GPU did not get there in time (skip the fog).
    pub(crate) fn next(&mut self, frames_in_flight: u64) -> Option<FrameSerial> {
        let serial = self.last + 1;
        let need = serial.saturating_sub(frames_in_flight);
        if need > 0 && self.completed() < need {
            let values = [need];
            let semaphores = [self.timeline];
            let wait = vk::SemaphoreWaitInfo::default().semaphores(&semaphores).values(&values);
            // SAFETY: valid timeline semaphore.
            if unsafe { self.device.wait_semaphores(&wait, WAIT_NS) }.is_err() {
                return None;
            }
        }
        Some(FrameSerial::new(serial, self.completed()))
    }

    /// Attaches "signal `serial`" to wgpu's next submit, the one that carries this frame.
    pub(crate) fn signal_on_submit(&mut self, queue: &RenderQueue, serial: u64) {
        // SAFETY: the semaphore lives until Drop, which waits for the last value first.
        if let Some(hal) = unsafe { queue.as_hal::<Vulkan>() } {
            hal.add_signal_semaphore(self.timeline, Some(serial));
            self.last = serial;
        }
    }

    /// Waits (bounded) until the GPU finished every frame that used the fog.
    pub(crate) fn wait_all(&self) {
        let values = [self.last];
        let semaphores = [self.timeline];
        let wait = vk::SemaphoreWaitInfo::default().semaphores(&semaphores).values(&values);
        // SAFETY: valid timeline semaphore.
        let _ = unsafe { self.device.wait_semaphores(&wait, WAIT_NS) };
    }
}

impl Drop for FrameClock {
    fn drop(&mut self) {
        self.wait_all();
        // SAFETY: no submit that signals it is pending any more (or the wait timed out
        // at exit, when wgpu's queue is being torn down as well).
        unsafe { self.device.destroy_semaphore(self.timeline, None) };
    }
}
