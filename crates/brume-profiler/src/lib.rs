//! brume-profiler: GPU timestamp scopes, statistics, budgets and export.
//!
//! Data flow: [`GpuProfiler::begin_frame`] resets the frame's query pool (a ring over the
//! frames in flight) → the executor opens a scope around every pass, the host around every
//! queue submission, nested LIFO, one timeline per queue → [`GpuProfiler::end_frame`]
//! reports misuse (a scope left open or closed out of order, too many scopes, a frame
//! never resolved) as an error → [`GpuProfiler::try_resolve`] reads a finished frame
//! without waiting (availability bits) → [`PassStats`] (whole series, for reports),
//! [`LiveStats`] (window + moving average, for the overlay) and [`TraceRecorder`] (Chrome
//! trace JSON, CSV) → [`Budgets`] checks the medians against a per-device table, scaled by
//! the [`Calibration`] dispatch timed in the same run. With feature `egui`,
//! `overlay::ProfilerOverlay` draws it all in any egui host.

#![warn(missing_docs)]

mod budget;
mod calibration;
mod profiler;
mod stats;
mod trace;

#[cfg(feature = "egui")]
pub mod overlay;

pub use budget::{BudgetError, BudgetReport, BudgetRow, Budgets, DeviceBudget, PassBudget, AC4_BUDGETS};
pub use calibration::{Calibration, CALIBRATION_EXTENT, CALIBRATION_SCOPE};
pub use profiler::{GpuProfiler, ScopeTiming, UNTIMED};
pub use stats::{LiveStats, PassStats, ScopeStats, Summary};
pub use trace::TraceRecorder;

use brume_vk::vk;

/// Profiler misuse or a failed query.
#[derive(Debug, thiserror::Error)]
pub enum ProfilerError {
    /// A scope was opened and never closed before the frame ended.
    #[error("GPU scope {0:?} was not closed before end_frame")]
    UnclosedScope(String),
    /// More scopes than the query pool holds.
    #[error("more than {0} GPU scopes in one frame (the rest were not timed)")]
    TooManyScopes(u32),
    /// A frame was resolved that was never recorded or has been overwritten.
    #[error("frame {0} is not in the profiler's ring (it holds the last {1})")]
    FrameNotAvailable(u64, usize),
    /// A frame's query pool was reused before the frame was resolved.
    #[error("frame {0} was never resolved before its query pool was reused")]
    FrameNeverResolved(u64),
    /// Calls out of order.
    #[error("profiler misuse: {0}")]
    Misuse(String),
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
