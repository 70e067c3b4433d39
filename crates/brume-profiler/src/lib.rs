//! brume-profiler: GPU timestamp scopes around passes.
//!
//! Data flow: [`GpuProfiler::begin_frame`] picks the frame's query pool from a bounded
//! ring and resets it → each pass is wrapped in [`GpuProfiler::begin_scope`] /
//! [`GpuProfiler::end_scope`] (two timestamps) by the executor, never by the pass itself →
//! [`GpuProfiler::end_frame`] reports misuse (a scope left open, too many scopes) as an
//! error → once the GPU has finished that frame, [`GpuProfiler::resolve`] turns the
//! timestamps into [`ScopeTiming`]s → [`PassStats`] aggregates frames into
//! median/min/max.

#![warn(missing_docs)]

mod stats;
pub use stats::{PassStats, Summary};

use brume_vk::{vk, Device};
use std::sync::Arc;

/// Profiler misuse or a failed query.
#[derive(Debug, thiserror::Error)]
pub enum ProfilerError {
    /// A scope was opened and never closed before the frame ended.
    #[error("GPU scope {0:?} was not closed before end_frame")]
    UnclosedScope(String),
    /// More scopes than the query pool holds.
    #[error("more than {0} GPU scopes in one frame")]
    TooManyScopes(u32),
    /// A frame was resolved that was never recorded or has been overwritten.
    #[error("frame {0} is not in the profiler's ring (it holds the last {1})")]
    FrameNotAvailable(u64, usize),
    /// Vulkan failed.
    #[error(transparent)]
    Vk(#[from] brume_vk::Error),
}

impl From<vk::Result> for ProfilerError {
    fn from(e: vk::Result) -> Self {
        ProfilerError::Vk(e.into())
    }
}

/// The profiler's result type.
pub type Result<T> = std::result::Result<T, ProfilerError>;

/// One timed scope of one frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScopeTiming {
    /// The pass name.
    pub name: String,
    /// The queue it ran on (`"graphics"` or `"compute"`).
    pub queue: String,
    /// GPU time in milliseconds.
    pub gpu_ms: f64,
    /// Start relative to the frame's first timestamp, in milliseconds.
    pub start_ms: f64,
}

struct Scope {
    name: String,
    queue: String,
    open: bool,
}

struct FrameSlot {
    pool: vk::QueryPool,
    scopes: Vec<Scope>,
    frame: Option<u64>,
}

/// Timestamp scopes over a ring of `frames_in_flight` query pools.
pub struct GpuProfiler {
    device: Arc<Device>,
    slots: Vec<FrameSlot>,
    max_scopes: u32,
    frame: u64,
    recording: bool,
}

impl GpuProfiler {
    /// A profiler for up to `max_scopes` scopes per frame and `frames_in_flight` frames.
    pub fn new(device: &Arc<Device>, max_scopes: u32, frames_in_flight: usize) -> Result<GpuProfiler> {
        let mut slots = Vec::new();
        for _ in 0..frames_in_flight.max(1) {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(2 * max_scopes);
            // SAFETY: valid device.
            let pool = unsafe { device.raw().create_query_pool(&info, None) }?;
            device.set_name(pool, "brume-profiler timestamps");
            slots.push(FrameSlot { pool, scopes: Vec::new(), frame: None });
        }
        Ok(GpuProfiler { device: device.clone(), slots, max_scopes, frame: 0, recording: false })
    }

    fn slot_index(&self, frame: u64) -> usize {
        (frame % self.slots.len() as u64) as usize
    }

    /// Starts frame recording into `cmd` (resets this frame's queries).
    pub fn begin_frame(&mut self, cmd: vk::CommandBuffer) {
        let i = self.slot_index(self.frame);
        let slot = &mut self.slots[i];
        slot.scopes.clear();
        slot.frame = Some(self.frame);
        // SAFETY: cmd is recording; the pool's previous frame has finished (frames in flight
        // are bounded by the caller's ring of the same size).
        unsafe { self.device.raw().cmd_reset_query_pool(cmd, slot.pool, 0, 2 * self.max_scopes) };
        self.recording = true;
    }

    /// Opens a scope; returns its id for [`GpuProfiler::end_scope`].
    pub fn begin_scope(&mut self, cmd: vk::CommandBuffer, name: &str, queue: &str) -> Result<usize> {
        let i = self.slot_index(self.frame);
        let slot = &mut self.slots[i];
        let id = slot.scopes.len();
        if id as u32 >= self.max_scopes {
            return Err(ProfilerError::TooManyScopes(self.max_scopes));
        }
        slot.scopes.push(Scope { name: name.to_string(), queue: queue.to_string(), open: true });
        // SAFETY: query index within the pool, reset this frame.
        unsafe {
            self.device.raw().cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                slot.pool,
                2 * id as u32,
            )
        };
        latch(&self.device, cmd);
        Ok(id)
    }

    /// Closes scope `id`.
    pub fn end_scope(&mut self, cmd: vk::CommandBuffer, id: usize) {
        let i = self.slot_index(self.frame);
        let slot = &mut self.slots[i];
        if let Some(scope) = slot.scopes.get_mut(id) {
            scope.open = false;
            // SAFETY: as in begin_scope.
            unsafe {
                self.device.raw().cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::ALL_COMMANDS,
                    slot.pool,
                    2 * id as u32 + 1,
                )
            };
            latch(&self.device, cmd);
        }
    }

    /// Ends the frame; returns its index (for [`GpuProfiler::resolve`]) or the misuse found.
    pub fn end_frame(&mut self) -> Result<u64> {
        let i = self.slot_index(self.frame);
        self.recording = false;
        let frame = self.frame;
        self.frame += 1;
        if let Some(open) = self.slots[i].scopes.iter().find(|s| s.open) {
            return Err(ProfilerError::UnclosedScope(open.name.clone()));
        }
        Ok(frame)
    }

    /// Reads frame `frame`'s timestamps; the GPU must have finished it.
    pub fn resolve(&self, frame: u64) -> Result<Vec<ScopeTiming>> {
        let slot = &self.slots[self.slot_index(frame)];
        if slot.frame != Some(frame) || (self.recording && frame == self.frame) {
            return Err(ProfilerError::FrameNotAvailable(frame, self.slots.len()));
        }
        if slot.scopes.is_empty() {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; 2 * slot.scopes.len()];
        // SAFETY: the queries were written by a finished submission.
        unsafe {
            self.device.raw().get_query_pool_results(
                slot.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }?;
        let ns = self.device.timestamp_period_ns() as f64;
        let first = ticks.iter().step_by(2).copied().min().unwrap_or(0);
        Ok(slot
            .scopes
            .iter()
            .enumerate()
            .map(|(i, s)| ScopeTiming {
                name: s.name.clone(),
                queue: s.queue.clone(),
                gpu_ms: ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * ns * 1e-6,
                start_ms: ticks[2 * i].saturating_sub(first) as f64 * ns * 1e-6,
            })
            .collect())
    }
}

/// An execution dependency right after a timestamp. Some drivers latch a timestamp only
/// when the queue next flushes: lavapipe bins it and records the time at the next barrier,
/// so without this a scope's start would be taken after the dispatch it brackets and every
/// compute pass would read ~0 ms (measured: 0.03 ms for a dispatch that takes 1 s). On a
/// GPU it costs a pipeline drain at a pass boundary, where the passes are dependent anyway.
fn latch(device: &Device, cmd: vk::CommandBuffer) {
    brume_vk::barrier::memory(
        device,
        cmd,
        (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::NONE),
        (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::NONE),
    );
}

impl Drop for GpuProfiler {
    fn drop(&mut self) {
        for slot in &self.slots {
            // SAFETY: the owner guarantees no pending frame uses the pools.
            unsafe { self.device.raw().destroy_query_pool(slot.pool, None) };
        }
    }
}
