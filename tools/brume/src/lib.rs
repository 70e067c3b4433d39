//! The `brume` command line's library face: the bench ([`brume_lab`]: render, reference,
//! compare, report, stability, soak, budget) and the demo window ([`brume_demo`]) under
//! the paths the CLI and the tests use. `main.rs` only parses arguments and calls them.

#![warn(missing_docs)]

pub use brume_demo::{demo, demo_ui, shader_reload};
pub use brume_lab::{
    budget, compare, image_io, motion, output, plot, reference, render, report, soak, stability,
};
pub use brume_lab::{LabError as CliError, Result};
