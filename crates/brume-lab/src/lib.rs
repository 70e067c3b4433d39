//! brume-lab: the measuring bench behind the `brume` command line — headless renders with
//! per-pass GPU timings, the CPU reference, image comparisons, the error-against-time
//! report, the stability suite, the memory soak and the budget check — as a library, so
//! the CLI stays a thin argument parser and the tests drive exactly what it runs.
//!
//! Data flow for `brume render`: scene file → [`brume_scene::Scene`] → [`render::render`]
//! (device, host, fog plugin, N frames through a frames-in-flight ring, GPU timestamps per
//! pass, read-back of S, T and the composite) → [`output::write_render`] (EXR, PNG,
//! timings.json). [`reference::run`] is the CPU float64 reference and its half-node error
//! estimate, [`compare::compare_dirs`] compares two outputs, [`report`] sweeps froxels
//! against the per-pixel march and [`plot`] draws it, [`stability::run`] checks extreme
//! cases against closed forms, [`soak::run`] checks that a frame costs no memory, and
//! [`budget::check`] holds a render to a budget table.

#![warn(missing_docs)]

pub mod budget;
pub mod compare;
pub mod image_io;
pub mod motion;
pub mod output;
pub mod plot;
pub mod reference;
pub mod render;
pub mod report;
pub mod soak;
pub mod stability;

/// A progress bar of `len` steps on stderr (hidden unless `show`, and by indicatif when
/// stderr is not a terminal): the one style every long loop of the bench uses.
pub fn progress_bar(len: u64, show: bool, unit: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let template = format!("{{bar:40}} {{pos}}/{{len}} {unit} [{{elapsed}} elapsed, {{eta}} left] {{msg}}");
    indicatif::ProgressBar::new(len).with_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    )
}

/// Errors of the bench, each naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// The scene file.
    #[error(transparent)]
    Scene(#[from] brume_scene::SceneError),
    /// The fog or host.
    #[error(transparent)]
    Fog(#[from] brume_fog::FogError),
    /// Vulkan.
    #[error(transparent)]
    Vk(#[from] brume_vk::Error),
    /// The profiler.
    #[error(transparent)]
    Profiler(#[from] brume_profiler::ProfilerError),
    /// Files.
    #[error("{path}: {problem}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        problem: String,
    },
    /// Bad arguments.
    #[error("{0}")]
    Usage(String),
    /// A budget file.
    #[error(transparent)]
    Budget(#[from] brume_profiler::BudgetError),
    /// Anything else, said plainly.
    #[error("{0}")]
    Other(String),
}

impl From<brume_fog::InputError> for LabError {
    fn from(e: brume_fog::InputError) -> Self {
        LabError::Fog(e.into())
    }
}

/// The bench's result type.
pub type Result<T> = std::result::Result<T, LabError>;
