//! `brume budget`: render a scene for N frames and check each pass's median against the
//! per-device budget table, scaled by the calibration dispatch timed in the same run. Also
//! the Rust API a host's own automated perf-budget test calls.
use crate::render::{render, RenderOptions, RenderResult};
use crate::{LabError, Result};
use brume_profiler::{BudgetReport, Budgets};
use brume_scene::Scene;

/// Renders `scene` with `opts` (its `budgets` decide the table) and returns the render
/// and its budget report.
///
/// ```no_run
/// # fn main() -> brume_lab::Result<()> {
/// let scene = brume_scene::Scene::load("assets/scenes/default.toml".as_ref())?;
/// let opts = brume_lab::render::RenderOptions { frames: 8, ..Default::default() };
/// let (_, report) = brume_lab::budget::check(&scene, &opts)?;
/// assert!(report.within(), "{report}");
/// # Ok(()) }
/// ```
pub fn check(scene: &Scene, opts: &RenderOptions) -> Result<(RenderResult, BudgetReport)> {
    let r = render(scene, opts)?;
    let report = r.budget.clone().ok_or_else(|| {
        LabError::Other(format!(
            "no budget table matches device {:?}, or its calibration was not measured",
            r.device
        ))
    })?;
    Ok((r, report))
}

/// The budget tables from `path`, or the built-in AC4 table; either must count every
/// scope the fog records and only those (`brume_fog::check_budgets`).
pub fn budgets(path: Option<&std::path::Path>) -> Result<Budgets> {
    let (budgets, origin) = match path {
        Some(p) => (Budgets::load(p)?, p.display().to_string()),
        None => (Budgets::default(), "built-in ac4.toml".to_string()),
    };
    brume_fog::check_budgets(&budgets, &origin)?;
    Ok(budgets)
}
