//! The `brume` command line as a library, so tests drive exactly what the CLI runs.
//!
//! Data flow for `brume render`: scene file → [`brume_scene::Scene`] → [`render::render`]
//! (device, host, fog plugin, N frames through a frames-in-flight ring, GPU timestamps per
//! pass, read-back of S, T and the composite) → [`output::write_render`] (EXR, PNG,
//! timings.json). `brume reference` runs [`reference::run`] (the CPU float64 reference and
//! its half-node error estimate), `brume compare` runs [`compare::compare_dirs`] and
//! `brume stability` runs [`stability::run`] (extreme cases against closed forms).

#![warn(missing_docs)]

pub mod budget;
pub mod compare;
pub mod demo;
pub mod demo_ui;
pub mod image_io;
pub mod output;
pub mod plot;
pub mod reference;
pub mod render;
pub mod report;
pub mod shader_reload;
pub mod soak;
pub mod stability;

/// Errors of the command line, each naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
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

impl From<brume_fog::InputError> for CliError {
    fn from(e: brume_fog::InputError) -> Self {
        CliError::Fog(e.into())
    }
}

/// The command line's result type.
pub type Result<T> = std::result::Result<T, CliError>;
