//! The fog's GPU pass times in Bevy's diagnostics: every pass is a profiler scope
//! (brume-profiler's timestamps, opened by the fog's executor), resolved once the GPU has
//! finished its frame and handed to the main world, where each pass is a
//! `DiagnosticPath` `brume/<scope>` in milliseconds (Bevy's `DiagnosticsStore`, shown by
//! e.g. `LogDiagnosticsPlugin`).
use bevy::diagnostic::{Diagnostic, DiagnosticPath, Diagnostics, RegisterDiagnostic};
use bevy::prelude::*;
use std::sync::{Arc, Mutex};

/// The last resolved frame's scopes, (name, GPU ms), shared by both worlds.
#[derive(Resource, Clone, Default)]
pub struct FogTimings(pub Arc<Mutex<Vec<(String, f64)>>>);

impl FogTimings {
    /// A copy of the last resolved frame's scopes.
    pub fn get(&self) -> Vec<(String, f64)> {
        self.0.lock().map(|t| t.clone()).unwrap_or_default()
    }

    pub(crate) fn set(&self, scopes: Vec<(String, f64)>) {
        if let Ok(mut t) = self.0.lock() {
            *t = scopes;
        }
    }
}

/// The diagnostic path of a fog scope.
pub fn path(scope: &str) -> DiagnosticPath {
    DiagnosticPath::new(format!("brume/{scope}"))
}

/// Registers one diagnostic per scope a fog pass can open.
pub(crate) fn register(app: &mut App) {
    for pass in brume_fog::Pass::ALL {
        for scope in pass.scopes() {
            app.register_diagnostic(Diagnostic::new(path(scope)).with_suffix("ms"));
        }
    }
}

/// Main world: the newest timings into Bevy's diagnostics.
pub(crate) fn publish(timings: Res<FogTimings>, mut diagnostics: Diagnostics) {
    for (name, ms) in timings.get() {
        diagnostics.add_measurement(&path(&name), || ms);
    }
}
