//! Which queues to create: a pure function over the queue-family table.
use ash::vk;

/// One row of the queue-family table.
#[derive(Clone, Copy, Debug)]
pub struct QueueFamilyDesc {
    /// `queueFlags`.
    pub flags: vk::QueueFlags,
    /// `queueCount`.
    pub count: u32,
    /// `timestampValidBits` (0: no timestamps).
    pub timestamp_bits: u32,
}

/// The chosen queues as (family, index in family).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QueuePlan {
    /// Graphics + compute queue.
    pub graphics: (u32, u32),
    /// Queue for async compute; equal to `graphics` when the device has no compute-only family.
    pub compute: (u32, u32),
}

impl QueuePlan {
    /// Whether compute work gets a queue of its own.
    pub fn has_async_compute(&self) -> bool {
        self.compute != self.graphics
    }
}

/// Graphics: the first family with GRAPHICS and COMPUTE. Async compute: a family with
/// COMPUTE but not GRAPHICS, preferring one with timestamps (so the profiler can time it).
/// A second queue of the graphics family is not used: it shares the same hardware.
pub fn plan_queues(families: &[QueueFamilyDesc]) -> Option<QueuePlan> {
    let gc = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let graphics = families.iter().position(|f| f.count > 0 && f.flags.contains(gc))? as u32;
    let compute_only = |f: &QueueFamilyDesc| {
        f.count > 0
            && f.flags.contains(vk::QueueFlags::COMPUTE)
            && !f.flags.contains(vk::QueueFlags::GRAPHICS)
    };
    let compute = families
        .iter()
        .enumerate()
        .filter(|(_, f)| compute_only(f))
        .max_by_key(|(i, f)| (f.timestamp_bits > 0, std::cmp::Reverse(*i)))
        .map(|(i, _)| i as u32);
    Some(QueuePlan { graphics: (graphics, 0), compute: compute.map(|c| (c, 0)).unwrap_or((graphics, 0)) })
}

#[cfg(test)]
mod tests {
    use super::*;
    const G: vk::QueueFlags = vk::QueueFlags::GRAPHICS;
    const C: vk::QueueFlags = vk::QueueFlags::COMPUTE;
    const T: vk::QueueFlags = vk::QueueFlags::TRANSFER;
    const SB: vk::QueueFlags = vk::QueueFlags::SPARSE_BINDING;
    fn f(flags: vk::QueueFlags, count: u32) -> QueueFamilyDesc {
        QueueFamilyDesc { flags, count, timestamp_bits: 64 }
    }

    #[test]
    fn async_queue_nvidia_like() {
        let t =
            [f(G | C | T | SB, 16), f(T | SB, 2), f(C | T | SB, 8), f(vk::QueueFlags::VIDEO_DECODE_KHR, 1)];
        let p = plan_queues(&t).unwrap();
        assert_eq!(p, QueuePlan { graphics: (0, 0), compute: (2, 0) });
        assert!(p.has_async_compute());
    }

    #[test]
    fn async_queue_amd_like() {
        let t = [f(G | C | T | SB, 1), f(C | T | SB, 4), f(T | SB, 2)];
        assert_eq!(plan_queues(&t).unwrap(), QueuePlan { graphics: (0, 0), compute: (1, 0) });
    }

    #[test]
    fn async_queue_intel_like_has_none() {
        let p = plan_queues(&[f(G | C | T, 1)]).unwrap();
        assert_eq!(p.compute, p.graphics);
        assert!(!p.has_async_compute());
    }

    #[test]
    fn async_queue_intel_arc_like_prefers_timestamped_compute() {
        let mut no_ts = f(C | T, 1);
        no_ts.timestamp_bits = 0;
        let t = [f(G | C | T, 1), no_ts, f(C | T, 1), f(T, 1)];
        assert_eq!(plan_queues(&t).unwrap().compute, (2, 0));
    }

    #[test]
    fn async_queue_lavapipe_like() {
        let p = plan_queues(&[f(G | C | T, 1)]).unwrap();
        assert_eq!(p, QueuePlan { graphics: (0, 0), compute: (0, 0) });
    }

    #[test]
    fn no_graphics_family() {
        assert!(plan_queues(&[f(C | T, 1)]).is_none());
        assert!(plan_queues(&[]).is_none());
    }
}
