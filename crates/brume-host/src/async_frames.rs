//! Frames in flight for the async path: four command buffers per frame and three
//! timelines, submitted in this order:
//!
//! ```text
//! graphics: [shadows] ──signal shadows_ready=f──►                    [surfaces]  [apply] ─► frame_done=f
//!              ▲ wait compute_done=f-1                                              ▲ wait compute_done=f
//! compute:            wait shadows_ready=f ─► [fog compute phase] ─signal compute_done=f
//! ```
//!
//! The compute phase waits only for the shadow maps, so on a device with a compute queue
//! it overlaps the depth prepass and surfaces; the next frame's shadows wait for this
//! frame's compute phase (it reads the atlases the shadows pass rewrites). With one queue
//! (lavapipe) the same four submissions go to it in the same order with the same
//! semaphores: the single-queue path is this path.
use brume_vk::{submit, vk, CommandBuffer, Device, Result, TimelineSemaphore};
use std::sync::Arc;

/// One frame's command buffers, recording.
#[derive(Clone, Copy, Debug)]
pub struct AsyncFrame {
    /// Graphics: what the compute phase needs (sun cascades, light shadow faces).
    pub shadows: vk::CommandBuffer,
    /// Compute queue: the fog's compute phase (`FogPlugin::record_compute`).
    pub compute: vk::CommandBuffer,
    /// Graphics: depth prepass and surfaces.
    pub surfaces: vk::CommandBuffer,
    /// Graphics: the fog's apply (`FogPlugin::record_apply`) and anything after it.
    pub apply: vk::CommandBuffer,
}

/// A ring of async frames.
pub struct AsyncFrames {
    device: Arc<Device>,
    slots: Vec<[CommandBuffer; 4]>,
    shadows_ready: TimelineSemaphore,
    compute_done: TimelineSemaphore,
    frame_done: TimelineSemaphore,
    frame: u64,
}

impl AsyncFrames {
    /// `count` (≥ 1) frames in flight on the device's graphics and compute queues.
    pub fn new(device: &Arc<Device>, count: usize) -> Result<AsyncFrames> {
        let (g, c) = (device.graphics_queue().family, device.compute_queue().family);
        let slots = (0..count.max(1))
            .map(|i| {
                Ok([
                    CommandBuffer::new(device, g, &format!("async {i} shadows"))?,
                    CommandBuffer::new(device, c, &format!("async {i} fog compute"))?,
                    CommandBuffer::new(device, g, &format!("async {i} surfaces"))?,
                    CommandBuffer::new(device, g, &format!("async {i} apply"))?,
                ])
            })
            .collect::<Result<_>>()?;
        Ok(AsyncFrames {
            device: device.clone(),
            slots,
            shadows_ready: TimelineSemaphore::new(device, 0, "shadows ready")?,
            compute_done: TimelineSemaphore::new(device, 0, "fog compute done")?,
            frame_done: TimelineSemaphore::new(device, 0, "frame done")?,
            frame: 0,
        })
    }

    /// The frame being recorded as a serial (the `frame_done` value it signals, from 1)
    /// and the newest serial the GPU has finished (`brume_fog::FrameSerial`).
    pub fn serials(&self) -> Result<[u64; 2]> {
        Ok([self.frame + 1, self.frame_done.value()?])
    }

    /// Waits for the slot's previous frame, then begins its four command buffers.
    pub fn begin(&mut self) -> Result<AsyncFrame> {
        let n = self.slots.len() as u64;
        if self.frame >= n {
            self.frame_done.wait(self.frame - n + 1, u64::MAX)?;
        }
        let slot = &mut self.slots[(self.frame % n) as usize];
        Ok(AsyncFrame {
            shadows: slot[0].begin()?,
            compute: slot[1].begin()?,
            surfaces: slot[2].begin()?,
            apply: slot[3].begin()?,
        })
    }

    /// Ends and submits the frame (order and semaphores as in the module docs); returns
    /// its index.
    pub fn submit(&mut self) -> Result<u64> {
        let n = self.slots.len() as u64;
        let f = self.frame;
        let v = f + 1;
        let slot = &mut self.slots[(f % n) as usize];
        for cb in slot.iter_mut() {
            cb.end()?;
        }
        let (g, c) = (self.device.graphics_queue(), self.device.compute_queue());
        let all = vk::PipelineStageFlags2::ALL_COMMANDS;
        let compute = vk::PipelineStageFlags2::COMPUTE_SHADER;
        submit(&self.device, g, slot[0].raw(), &[(&self.compute_done, f, all)], &[(&self.shadows_ready, v)])?;
        // ALL_COMMANDS: the compute phase starts with buffer uploads (copy stage), which must
        // wait too (the previous frame's apply may read the light buffer in ray-march mode).
        submit(&self.device, c, slot[1].raw(), &[(&self.shadows_ready, v, all)], &[(&self.compute_done, v)])?;
        submit(&self.device, g, slot[2].raw(), &[], &[])?;
        submit(
            &self.device,
            g,
            slot[3].raw(),
            &[(&self.compute_done, v, compute)],
            &[(&self.frame_done, v)],
        )?;
        self.frame += 1;
        Ok(f)
    }

    /// Waits until frame `index` has finished on the GPU.
    pub fn wait_frame(&self, index: u64) -> Result<()> {
        self.frame_done.wait(index + 1, u64::MAX)
    }

    /// Waits for every submitted frame.
    pub fn wait_all(&self) -> Result<()> {
        self.frame_done.wait(self.frame, u64::MAX)
    }
}

impl Drop for AsyncFrames {
    fn drop(&mut self) {
        let _ = self.wait_all();
        // The host seeing `frame_done` is not the end of the device's use of the other two
        // timelines: Mesa's runtime (lavapipe, any driver with emulated timelines) releases
        // a batch's waits on its submit thread after the batch's signal is visible. Idle
        // first, so the semaphores are not destroyed under it (CI once crashed on a freed
        // mutex; tests/async_compute.rs drops rings 2000 times to catch it).
        let _ = self.device.wait_idle();
    }
}
