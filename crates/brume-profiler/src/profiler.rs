//! The GPU timestamp profiler: a ring of query pools over the frames in flight, nested
//! scopes per queue, non-blocking read-back through the availability bit.
use crate::{ProfilerError, Result};
use brume_vk::{vk, Device};
use std::sync::Arc;

/// The id [`GpuProfiler::begin_scope`] returns for a scope it did not time (the profiler
/// is disabled, or the frame ran out of query slots, which `end_frame` reports).
pub const UNTIMED: usize = usize::MAX;

/// One timed scope of one frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScopeTiming {
    /// The scope's name (a pass, `fog`, or a queue submission).
    pub name: String,
    /// The queue it ran on (`"graphics"` or `"compute"`).
    pub queue: String,
    /// GPU time in milliseconds.
    pub gpu_ms: f64,
    /// Start relative to the frame's first timestamp, in milliseconds.
    pub start_ms: f64,
    /// Start relative to the profiler's first resolved timestamp, in milliseconds (the
    /// trace's time axis).
    pub abs_start_ms: f64,
    /// Nesting depth: 0 for a scope opened with no other open.
    pub depth: u32,
    /// Index (in this frame's list) of the enclosing scope.
    pub parent: Option<usize>,
    /// Start on the CPU's CLOCK_MONOTONIC, ns, where the device has calibrated timestamps
    /// (VK_EXT_calibrated_timestamps): GPU work and CPU work on one time axis.
    pub cpu_start_ns: Option<u64>,
    /// No scope was opened inside it: a pass. Statistics and totals count leaves only, so
    /// nested scopes are not counted twice.
    pub leaf: bool,
}

struct Scope {
    name: String,
    queue: String,
    depth: u32,
    parent: Option<usize>,
    leaf: bool,
    open: bool,
}

struct FrameSlot {
    pool: vk::QueryPool,
    scopes: Vec<Scope>,
    frame: Option<u64>,
    resolved: bool,
}

/// Timestamp scopes over a ring of `frames_in_flight` query pools.
///
/// Per frame: [`GpuProfiler::begin_frame`] resets the frame's pool on the host → scopes
/// are opened and closed around passes (by the executor) and submissions (by the host),
/// nested LIFO → [`GpuProfiler::end_frame`] reports misuse → once the GPU is done,
/// [`GpuProfiler::try_resolve`] (never waits) or [`GpuProfiler::resolve`] reads them.
/// A frame's pool is reused `frames_in_flight` frames later; if it was never resolved by
/// then, that frame's `end_frame` says so.
pub struct GpuProfiler {
    device: Arc<Device>,
    slots: Vec<FrameSlot>,
    max_scopes: u32,
    frame: u64,
    recording: bool,
    enabled: bool,
    open: Vec<usize>,
    overflow: u32,
    order_error: Option<(String, String)>,
    lost: Option<u64>,
    epoch: Option<u64>,
    /// (GPU ticks, CLOCK_MONOTONIC ns) read together, once.
    calibration: Option<(u64, u64)>,
}

impl GpuProfiler {
    /// A profiler for up to `max_scopes` scopes per frame and `frames_in_flight` frames.
    pub fn new(device: &Arc<Device>, max_scopes: u32, frames_in_flight: usize) -> Result<GpuProfiler> {
        let mut slots = Vec::new();
        for _ in 0..frames_in_flight.max(1) {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(2 * max_scopes.max(1));
            // SAFETY: valid device.
            let pool = unsafe { device.raw().create_query_pool(&info, None) }?;
            device.set_name(pool, "brume-profiler timestamps");
            // Host reset (Vulkan 1.2 hostQueryReset, which brume-vk requires): a fresh pool
            // must be reset before its first use.
            // SAFETY: the pool is new and unused.
            unsafe { device.raw().reset_query_pool(pool, 0, 2 * max_scopes.max(1)) };
            slots.push(FrameSlot { pool, scopes: Vec::new(), frame: None, resolved: true });
        }
        Ok(GpuProfiler {
            device: device.clone(),
            slots,
            max_scopes: max_scopes.max(1),
            frame: 0,
            recording: false,
            enabled: true,
            open: Vec::new(),
            overflow: 0,
            order_error: None,
            lost: None,
            epoch: None,
            calibration: None,
        })
    }

    /// Turns timing on or off (off: scopes cost nothing and frames resolve empty).
    pub fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
    }

    /// Whether scopes are timed.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Frames in flight the ring holds.
    pub fn frames_in_flight(&self) -> usize {
        self.slots.len()
    }

    fn slot_index(&self, frame: u64) -> usize {
        (frame % self.slots.len() as u64) as usize
    }

    /// Starts the next frame: resets its query pool on the host. The GPU must be done
    /// with the frame that used this pool `frames_in_flight` frames ago (the host's ring of
    /// the same size guarantees it).
    pub fn begin_frame(&mut self) -> Result<()> {
        if self.recording {
            return Err(ProfilerError::Misuse("begin_frame twice without end_frame".into()));
        }
        let i = self.slot_index(self.frame);
        let max = self.max_scopes;
        let slot = &mut self.slots[i];
        if let (Some(f), false) = (slot.frame, slot.resolved) {
            self.lost = Some(f);
        }
        slot.scopes.clear();
        slot.frame = Some(self.frame);
        slot.resolved = false;
        // SAFETY: no pending submission uses the pool (see above).
        unsafe { self.device.raw().reset_query_pool(slot.pool, 0, 2 * max) };
        self.open.clear();
        self.overflow = 0;
        self.order_error = None;
        self.recording = true;
        Ok(())
    }

    /// Opens a scope inside the innermost open one; returns its id for
    /// [`GpuProfiler::end_scope`] ([`UNTIMED`] when disabled or out of query slots).
    pub fn begin_scope(&mut self, cmd: vk::CommandBuffer, name: &str, queue: &str) -> Result<usize> {
        if !self.recording {
            return Err(ProfilerError::Misuse(format!(
                "scope {name:?} opened outside begin_frame/end_frame"
            )));
        }
        if !self.enabled {
            return Ok(UNTIMED);
        }
        let i = self.slot_index(self.frame);
        let slot = &mut self.slots[i];
        let id = slot.scopes.len();
        if id as u32 >= self.max_scopes {
            self.overflow += 1;
            return Ok(UNTIMED);
        }
        let parent = self.open.last().copied();
        if let Some(p) = parent {
            slot.scopes[p].leaf = false;
        }
        slot.scopes.push(Scope {
            name: name.to_string(),
            queue: queue.to_string(),
            depth: self.open.len() as u32,
            parent,
            leaf: true,
            open: true,
        });
        self.open.push(id);
        // SAFETY: the query index is within the pool, reset this frame.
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

    /// Closes scope `id` (it must be the innermost open scope; otherwise `end_frame`
    /// reports it).
    pub fn end_scope(&mut self, cmd: vk::CommandBuffer, id: usize) {
        if id == UNTIMED || !self.recording {
            return;
        }
        let i = self.slot_index(self.frame);
        let slot = &mut self.slots[i];
        let Some(scope) = slot.scopes.get_mut(id) else { return };
        if !scope.open {
            return;
        }
        if self.open.last() != Some(&id) && self.order_error.is_none() {
            let inner = self.open.last().map(|&o| slot.scopes[o].name.clone()).unwrap_or_default();
            self.order_error = Some((slot.scopes[id].name.clone(), inner));
        }
        let scope = &mut slot.scopes[id];
        scope.open = false;
        self.open.retain(|&o| o != id);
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

    /// Ends the frame; returns its index (for [`GpuProfiler::try_resolve`]) or the first
    /// misuse found: a scope left open, scopes closed out of order, more scopes than the
    /// pool holds, or an earlier frame whose pool was reused before it was resolved.
    pub fn end_frame(&mut self) -> Result<u64> {
        if !self.recording {
            return Err(ProfilerError::Misuse("end_frame without begin_frame".into()));
        }
        let i = self.slot_index(self.frame);
        self.recording = false;
        let frame = self.frame;
        self.frame += 1;
        if let Some(open) = self.slots[i].scopes.iter().find(|s| s.open) {
            let name = open.name.clone();
            // Its end timestamp is never written: the frame resolves empty rather than
            // waiting for a query that will not come.
            self.slots[i].scopes.clear();
            return Err(ProfilerError::UnclosedScope(name));
        }
        if let Some((closed, inner)) = self.order_error.take() {
            return Err(ProfilerError::Misuse(format!(
                "scope {closed:?} closed while {inner:?} was open inside it"
            )));
        }
        if self.overflow > 0 {
            return Err(ProfilerError::TooManyScopes(self.max_scopes));
        }
        if let Some(f) = self.lost.take() {
            return Err(ProfilerError::FrameNeverResolved(f));
        }
        Ok(frame)
    }

    /// Frame `frame`'s timings if the GPU has written all of them; `None` while any is
    /// still pending. Never waits.
    pub fn try_resolve(&mut self, frame: u64) -> Result<Option<Vec<ScopeTiming>>> {
        self.read(frame, false)
    }

    /// Frame `frame`'s timings, waiting for the GPU if it has not finished the frame (so
    /// only for a frame that was submitted; [`GpuProfiler::try_resolve`] never waits).
    pub fn resolve(&mut self, frame: u64) -> Result<Vec<ScopeTiming>> {
        Ok(self.read(frame, true)?.unwrap_or_default())
    }

    fn read(&mut self, frame: u64, wait: bool) -> Result<Option<Vec<ScopeTiming>>> {
        let index = self.slot_index(frame);
        let slot = &self.slots[index];
        if slot.frame != Some(frame) || (self.recording && frame == self.frame) {
            return Err(ProfilerError::FrameNotAvailable(frame, self.slots.len()));
        }
        if slot.scopes.is_empty() {
            self.slots[index].resolved = true;
            return Ok(Some(Vec::new()));
        }
        let n = 2 * slot.scopes.len();
        // (value, availability) per query.
        let mut ticks = vec![[0u64; 2]; n];
        let flags = vk::QueryResultFlags::TYPE_64
            | if wait { vk::QueryResultFlags::WAIT } else { vk::QueryResultFlags::WITH_AVAILABILITY };
        // SAFETY: the queries were reset this frame and written by its submission; with
        // WITH_AVAILABILITY each result is followed by its availability word.
        let r = unsafe {
            if wait {
                let mut plain = vec![0u64; n];
                let r = self.device.raw().get_query_pool_results(slot.pool, 0, &mut plain, flags);
                for (t, p) in ticks.iter_mut().zip(plain) {
                    *t = [p, 1];
                }
                r
            } else {
                self.device.raw().get_query_pool_results(slot.pool, 0, &mut ticks, flags)
            }
        };
        match r {
            Ok(()) | Err(vk::Result::NOT_READY) => {}
            Err(e) => return Err(e.into()),
        }
        if ticks.iter().any(|t| t[1] == 0) {
            return Ok(None);
        }
        let ns = self.device.timestamp_period_ns() as f64;
        let bits = |queue: &str| {
            let q =
                if queue == "compute" { self.device.compute_queue() } else { self.device.graphics_queue() };
            q.timestamp_bits
        };
        let mask = |b: u32| if b >= 64 { u64::MAX } else { (1u64 << b) - 1 };
        // Masked to each scope's queue before comparing.
        let first = slot
            .scopes
            .iter()
            .enumerate()
            .map(|(i, s)| ticks[2 * i][0] & mask(bits(&s.queue)))
            .min()
            .unwrap_or(0);
        let epoch = *self.epoch.get_or_insert(first);
        if self.calibration.is_none() {
            self.calibration = self.device.calibrated_timestamps().map(|(gpu, cpu, _)| (gpu, cpu));
        }
        let calibration = self.calibration;
        let scopes = slot
            .scopes
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let m = mask(bits(&s.queue));
                let (a, b) = (ticks[2 * i][0] & m, ticks[2 * i + 1][0] & m);
                let ms = |t: u64| t as f64 * ns * 1e-6;
                ScopeTiming {
                    name: s.name.clone(),
                    queue: s.queue.clone(),
                    gpu_ms: ms(b.wrapping_sub(a) & m),
                    start_ms: ms(a.wrapping_sub(first & m) & m),
                    abs_start_ms: ms(a.wrapping_sub(epoch & m) & m),
                    depth: s.depth,
                    parent: s.parent,
                    leaf: s.leaf,
                    cpu_start_ns: calibration.map(|(gpu, cpu)| {
                        let dt = (a as i128 - (gpu & m) as i128) as f64 * ns;
                        (cpu as f64 + dt).max(0.0) as u64
                    }),
                }
            })
            .collect();
        self.slots[index].resolved = true;
        Ok(Some(scopes))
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
