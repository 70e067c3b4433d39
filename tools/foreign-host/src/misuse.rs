//! The misuses an engine can make that the plugin used to miss (tests/misuse.rs): each is
//! committed once, at frame [`MISUSE_FRAME`], and the engine goes on as an engine would
//! after an error (it submits its command buffer, which then holds only its own work,
//! and stops misusing). What the plugin said and what the validation layer saw are in
//! the report.
use ash::vk;
use brume_fog::{FogError, PassScopes};

/// The frame (0-based) each misuse is committed at.
pub const MISUSE_FRAME: u32 = 2;

/// One misuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Misuse {
    /// The plugin is told one frame in flight while the engine keeps its two: frame 2 is
    /// recorded before frame 1 finished. After the error the engine waits for every frame.
    FramesInFlightUndercounted,
    /// The target handed in is an image created without STORAGE usage.
    TargetWithoutStorage,
    /// The depth handed in is an image of twice the output size (its create info says so).
    DepthOfAnotherSize,
    /// The depth is declared in SHADER_READ_ONLY_OPTIMAL but left in TRANSFER_DST_OPTIMAL:
    /// the plugin cannot see it; the validation layer does.
    DepthInAnotherLayout,
    /// The engine's last transition of depth and colour ends in stage NONE, and it declares
    /// the clear before it as their last use: nothing orders the transition before the fog.
    TransitionEndsInNone,
    /// docs/host-integration.md's rule: the transition ends in ALL_COMMANDS, declared as
    /// the last use (ALL_COMMANDS, NONE).
    TransitionEndsInAllCommands,
    /// Seventeen `record` calls in one frame: one more than the plugin has frame slots for.
    SeventeenRecordsInAFrame,
    /// The engine's profiler refuses the third scope the plugin opens.
    ProfilerRefuses,
}

/// The engine's own pass scopes: counts what the plugin opens, refuses one when told to.
#[derive(Default)]
pub struct CountingScopes {
    /// Scopes opened so far.
    pub begun: u32,
    /// Refuse the scope with this count (1-based), if any.
    pub refuse: Option<u32>,
}

impl PassScopes for CountingScopes {
    fn begin(&mut self, _cmd: vk::CommandBuffer, name: &str, _queue: &str) -> brume_fog::Result<usize> {
        self.begun += 1;
        if self.refuse == Some(self.begun) {
            return Err(FogError::Scopes(format!("the engine's profiler has no room for {name}")));
        }
        Ok(self.begun as usize)
    }

    fn end(&mut self, _cmd: vk::CommandBuffer, _id: usize) {}
}
