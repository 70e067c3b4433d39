//! Frame serials: which engine frame a `record` belongs to and which frames the GPU has
//! finished. The plugin frees or reuses something a frame used only once the engine says
//! that frame has completed, so any number of `record` calls a frame is safe, and a
//! frame recorded too early is an error instead of a use-after-free.
use crate::{FogError, Result};

/// The engine's frame serial and the newest one its GPU work has finished.
///
/// Serials start at 1 and never decrease; 0 means "nothing yet". A timeline semaphore the
/// engine signals with the frame's serial gives both: `frame` is the value this frame will
/// signal, `completed` the semaphore's current value. With fences, `completed` is the
/// newest frame whose fence the engine has waited for. Several `record` calls in one
/// engine frame (split screen, a reflection probe) share its serial.
///
/// ```
/// use brume_fog::FrameSerial;
/// // Frame 12 of an engine with two frames in flight that has waited for frame 10:
/// let serial = FrameSerial::new(12, 10);
/// assert_eq!(serial, FrameSerial { frame: 12, completed: 10 });
/// // A tool that waits for each frame before recording the next:
/// assert_eq!(FrameSerial::after_wait(1), FrameSerial::new(1, 0));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameSerial {
    /// The serial of the frame being recorded (≥ 1).
    pub frame: u64,
    /// The newest serial whose GPU work has finished (below `frame`; 0: none yet).
    pub completed: u64,
}

impl FrameSerial {
    /// Frame `frame`, with every frame up to `completed` finished on the GPU.
    pub const fn new(frame: u64, completed: u64) -> FrameSerial {
        FrameSerial { frame, completed }
    }

    /// Frame `frame` of a host that waits for each frame before it records the next.
    pub const fn after_wait(frame: u64) -> FrameSerial {
        FrameSerial { frame, completed: frame.saturating_sub(1) }
    }

    /// Checks this serial against the last recorded one and the plugin's frames in flight.
    pub(crate) fn check(&self, last: Option<FrameSerial>, frames_in_flight: u32) -> Result<()> {
        let field = "inputs.serial";
        let FrameSerial { frame, completed } = *self;
        if frame == 0 {
            return Err(FogError::invalid(field, "frame 0: serials start at 1 (0 means nothing yet)"));
        }
        if completed >= frame {
            return Err(FogError::invalid(
                field,
                format!("completed {completed} is not below frame {frame}: a frame cannot have finished while it is recorded"),
            ));
        }
        if let Some(l) = last {
            if frame < l.frame || completed < l.completed {
                return Err(FogError::invalid(
                    field,
                    format!(
                        "went backwards: frame {frame} completed {completed} after frame {} completed {}",
                        l.frame, l.completed
                    ),
                ));
            }
        }
        if frame - completed > frames_in_flight as u64 {
            return Err(FogError::invalid(
                field,
                format!(
                    "frame {frame} recorded while the GPU has finished only up to {completed}: more than \
                     frames_in_flight ({frames_in_flight}) frames would be in flight; wait for frame {} first",
                    frame - frames_in_flight as u64
                ),
            ));
        }
        Ok(())
    }
}

/// `[frame, completed]`, as `brume_vk::FramesInFlight::serials` gives them.
impl From<[u64; 2]> for FrameSerial {
    fn from([frame, completed]: [u64; 2]) -> Self {
        FrameSerial { frame, completed }
    }
}

/// Things the GPU may still be using, each with the serial of the last frame that used it.
pub(crate) struct InFlight<T> {
    items: Vec<(u64, T)>,
}

impl<T> Default for InFlight<T> {
    fn default() -> Self {
        InFlight { items: Vec::new() }
    }
}

impl<T> InFlight<T> {
    /// Keeps `item` until frame `serial` has completed.
    pub fn push(&mut self, serial: u64, item: T) {
        self.items.push((serial, item));
    }

    /// Drops everything whose frame has completed.
    pub fn release(&mut self, completed: u64) {
        self.items.retain(|(s, _)| *s > completed);
    }

    /// What is still held.
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        self.items.iter().map(|(_, t)| t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serials_that_would_overrun_the_frames_in_flight_are_named() {
        let ok = |s: FrameSerial, last| s.check(last, 2).is_ok();
        assert!(ok(FrameSerial::new(1, 0), None));
        assert!(ok(FrameSerial::new(2, 0), Some(FrameSerial::new(1, 0))));
        assert!(ok(FrameSerial::new(2, 0), Some(FrameSerial::new(2, 0))), "two records a frame");
        assert!(!ok(FrameSerial::new(3, 0), Some(FrameSerial::new(2, 0))), "three frames in flight");
        assert!(!ok(FrameSerial::new(0, 0), None));
        assert!(!ok(FrameSerial::new(4, 4), None));
        assert!(!ok(FrameSerial::new(3, 2), Some(FrameSerial::new(4, 2))), "backwards");
        let e = FrameSerial::new(5, 1).check(None, 2).unwrap_err().to_string();
        assert!(e.contains("inputs.serial") && e.contains("wait for frame 3"), "{e}");
    }

    #[test]
    fn in_flight_items_go_when_their_frame_completes() {
        let mut f = InFlight::default();
        f.push(3, 'a');
        f.push(4, 'b');
        f.release(3);
        assert_eq!(f.iter().copied().collect::<Vec<_>>(), vec!['b']);
    }
}
