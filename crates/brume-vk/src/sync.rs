//! Timeline semaphores and a bounded ring of frames in flight.
use crate::{CommandBuffer, Device, Queue, Result};
use ash::vk;
use std::sync::Arc;

/// A timeline semaphore; destroyed on drop.
pub struct TimelineSemaphore {
    device: Arc<Device>,
    raw: vk::Semaphore,
}

impl TimelineSemaphore {
    /// A timeline semaphore starting at `initial`.
    pub fn new(device: &Arc<Device>, initial: u64, name: &str) -> Result<TimelineSemaphore> {
        let mut kind = vk::SemaphoreTypeCreateInfo::default()
            .semaphore_type(vk::SemaphoreType::TIMELINE)
            .initial_value(initial);
        let info = vk::SemaphoreCreateInfo::default().push_next(&mut kind);
        // SAFETY: valid device.
        let raw = unsafe { device.raw.create_semaphore(&info, None) }?;
        device.set_name(raw, name);
        Ok(TimelineSemaphore { device: device.clone(), raw })
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::Semaphore {
        self.raw
    }

    /// The current counter value.
    pub fn value(&self) -> Result<u64> {
        // SAFETY: live timeline semaphore.
        Ok(unsafe { self.device.raw.get_semaphore_counter_value(self.raw) }?)
    }

    /// Waits until the counter reaches `value` (or `timeout_ns` passes: `vk::Result::TIMEOUT`).
    pub fn wait(&self, value: u64, timeout_ns: u64) -> Result<()> {
        let sems = [self.raw];
        let values = [value];
        let info = vk::SemaphoreWaitInfo::default().semaphores(&sems).values(&values);
        // SAFETY: live semaphore.
        unsafe { self.device.raw.wait_semaphores(&info, timeout_ns) }?;
        Ok(())
    }

    /// Signals `value` from the host.
    pub fn signal(&self, value: u64) -> Result<()> {
        let info = vk::SemaphoreSignalInfo::default().semaphore(self.raw).value(value);
        // SAFETY: live semaphore; value must be greater than the current one.
        unsafe { self.device.raw.signal_semaphore(&info) }?;
        Ok(())
    }
}

impl Drop for TimelineSemaphore {
    fn drop(&mut self) {
        // SAFETY: owner guarantees no pending use. With emulated timelines (lavapipe) a
        // batch's waits are released after its signal reaches the host: idle the device.
        unsafe { self.device.raw.destroy_semaphore(self.raw, None) };
    }
}

/// Submits `cmd` (ended) to `queue`, first waiting on each `(semaphore, value, stage)` and
/// then signalling each `(semaphore, value)`: the one call an async frame needs per
/// queue submission, for a host that lets Brume submit.
pub fn submit(
    device: &Device,
    queue: Queue,
    cmd: vk::CommandBuffer,
    waits: &[(&TimelineSemaphore, u64, vk::PipelineStageFlags2)],
    signals: &[(&TimelineSemaphore, u64)],
) -> Result<()> {
    let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
    let wait: Vec<_> = waits
        .iter()
        .map(|(s, v, stage)| {
            vk::SemaphoreSubmitInfo::default().semaphore(s.raw()).value(*v).stage_mask(*stage)
        })
        .collect();
    let signal: Vec<_> = signals
        .iter()
        .map(|(s, v)| {
            vk::SemaphoreSubmitInfo::default()
                .semaphore(s.raw())
                .value(*v)
                .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        })
        .collect();
    let info = [vk::SubmitInfo2::default()
        .command_buffer_infos(&cmds)
        .wait_semaphore_infos(&wait)
        .signal_semaphore_infos(&signal)];
    // SAFETY: an ended command buffer and live semaphores, as the caller passes them.
    unsafe { device.raw.queue_submit2(queue.raw, &info, vk::Fence::null()) }?;
    Ok(())
}

/// A ring of `count` command buffers guarded by one timeline: frame `n` signals `n + 1`,
/// and frame `n` may start recording once frame `n - count` has finished.
pub struct FramesInFlight {
    device: Arc<Device>,
    timeline: TimelineSemaphore,
    slots: Vec<CommandBuffer>,
    frame: u64,
}

impl FramesInFlight {
    /// `count` (≥ 1) frames in flight on queue family `family`.
    pub fn new(device: &Arc<Device>, family: u32, count: usize) -> Result<FramesInFlight> {
        let count = count.max(1);
        let slots = (0..count)
            .map(|i| CommandBuffer::new(device, family, &format!("frame slot {i}")))
            .collect::<Result<_>>()?;
        Ok(FramesInFlight {
            device: device.clone(),
            timeline: TimelineSemaphore::new(device, 0, "frames in flight")?,
            slots,
            frame: 0,
        })
    }

    /// Index of the frame being recorded (0-based) and its slot.
    pub fn frame(&self) -> (u64, usize) {
        (self.frame, (self.frame % self.slots.len() as u64) as usize)
    }

    /// The frame being recorded as a serial (the timeline value its submission signals,
    /// from 1) and the newest serial the GPU has finished: what a plugin that frees by
    /// frame serial needs (`brume_fog::FrameSerial`).
    pub fn serials(&self) -> Result<[u64; 2]> {
        Ok([self.frame + 1, self.timeline.value()?])
    }

    /// Waits for the slot's previous frame, then begins recording frame `self.frame()`.
    pub fn begin(&mut self) -> Result<vk::CommandBuffer> {
        let n = self.slots.len() as u64;
        if self.frame >= n {
            self.timeline.wait(self.frame - n + 1, u64::MAX)?;
        }
        let (_, slot) = self.frame();
        self.slots[slot].begin()
    }

    /// Ends and submits the current frame to `queue`, signalling its timeline value; returns it.
    pub fn submit(&mut self, queue: Queue) -> Result<u64> {
        self.submit_with(queue, &[], &[])
    }

    /// [`FramesInFlight::submit`], also waiting on binary semaphores `(semaphore, stage)`
    /// and signalling binary `signals` (a swapchain's acquire and present semaphores).
    pub fn submit_with(
        &mut self,
        queue: Queue,
        waits: &[(vk::Semaphore, vk::PipelineStageFlags2)],
        signals: &[vk::Semaphore],
    ) -> Result<u64> {
        let (_, slot) = self.frame();
        self.slots[slot].end()?;
        let value = self.frame + 1;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.slots[slot].raw())];
        let mut signal = vec![vk::SemaphoreSubmitInfo::default()
            .semaphore(self.timeline.raw())
            .value(value)
            .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
        signal.extend(signals.iter().map(|s| {
            vk::SemaphoreSubmitInfo::default().semaphore(*s).stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        }));
        let wait: Vec<_> = waits
            .iter()
            .map(|(s, stage)| vk::SemaphoreSubmitInfo::default().semaphore(*s).stage_mask(*stage))
            .collect();
        let submit = [vk::SubmitInfo2::default()
            .command_buffer_infos(&cmds)
            .wait_semaphore_infos(&wait)
            .signal_semaphore_infos(&signal)];
        // SAFETY: recorded buffer, live semaphore.
        unsafe { self.device.raw.queue_submit2(queue.raw, &submit, vk::Fence::null()) }?;
        self.frame += 1;
        Ok(value)
    }

    /// Waits until frame `index` (0-based) has finished on the GPU.
    pub fn wait_frame(&self, index: u64) -> Result<()> {
        self.timeline.wait(index + 1, u64::MAX)
    }

    /// Waits for every submitted frame.
    pub fn wait_all(&self) -> Result<()> {
        self.timeline.wait(self.frame, u64::MAX)
    }
}

impl Drop for FramesInFlight {
    fn drop(&mut self) {
        let _ = self.wait_all();
        // A signal the host has seen may still be in the driver's bookkeeping (Mesa's submit
        // thread); idle before the timeline is destroyed (brume_host::AsyncFrames' drop).
        let _ = self.device.wait_idle();
    }
}
