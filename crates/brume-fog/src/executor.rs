//! The pass executor: every pass runs inside a debug label and a profiler scope, followed
//! by a barrier that makes its writes visible to the next pass, so passes never instrument
//! or synchronise themselves. A scope the profiler cannot open leaves its pass recorded
//! untimed (the frame is never cut short): [`Executor::take_scope_errors`] says why.
use crate::Result;
use brume_vk::{barrier, vk, ComputePipeline, DescriptorSet, Device};
use std::sync::Arc;

/// Where the executor reports its scopes: brume-profiler's `GpuProfiler` (feature
/// `profiler`, on by default), or an engine's own GPU profiler.
pub trait PassScopes {
    /// Opens a scope named `name` on `queue` in `cmd`; returns its id.
    fn begin(&mut self, cmd: vk::CommandBuffer, name: &str, queue: &str) -> Result<usize>;
    /// Closes scope `id`.
    fn end(&mut self, cmd: vk::CommandBuffer, id: usize);
}

#[cfg(feature = "profiler")]
impl PassScopes for brume_profiler::GpuProfiler {
    fn begin(&mut self, cmd: vk::CommandBuffer, name: &str, queue: &str) -> Result<usize> {
        Ok(self.begin_scope(cmd, name, queue)?)
    }
    fn end(&mut self, cmd: vk::CommandBuffer, id: usize) {
        self.end_scope(cmd, id)
    }
}

/// A scope opened by [`Executor::open_scope`], to hand back to [`Executor::close_scope`].
#[must_use = "close it with Executor::close_scope"]
pub struct OpenScope(Option<usize>);

/// Records passes into one command buffer.
pub struct Executor<'a> {
    device: &'a Arc<Device>,
    cmd: vk::CommandBuffer,
    profiler: Option<&'a mut dyn PassScopes>,
    queue: &'a str,
    /// Why scopes could not open (their passes were recorded untimed).
    missed_scopes: Vec<crate::FogError>,
}

/// One compute pass being declared: `exec.pass(name).compute(&pipeline, &set).push(&pc).dispatch(groups)`.
pub struct ComputePass<'e, 'a> {
    exec: &'e mut Executor<'a>,
    name: &'e str,
    pipeline: &'e ComputePipeline,
    set: &'e DescriptorSet,
    push: Vec<u8>,
}

/// A pass whose pipeline is not chosen yet.
pub struct PassBuilder<'e, 'a> {
    exec: &'e mut Executor<'a>,
    name: &'e str,
}

impl<'a> Executor<'a> {
    /// An executor recording into `cmd`, timing into `profiler`, labelling scopes with `queue`.
    pub fn new(
        device: &'a Arc<Device>,
        cmd: vk::CommandBuffer,
        profiler: Option<&'a mut dyn PassScopes>,
        queue: &'a str,
    ) -> Self {
        Executor { device, cmd, profiler, queue, missed_scopes: Vec::new() }
    }

    /// The errors of the profiler scopes that could not open since the last call: their
    /// passes were recorded all the same, untimed.
    pub fn take_scope_errors(&mut self) -> Vec<crate::FogError> {
        std::mem::take(&mut self.missed_scopes)
    }

    /// Opens a profiler scope, or notes why it could not.
    fn begin_scope(&mut self, name: &str) -> Option<usize> {
        match self.profiler.as_deref_mut()?.begin(self.cmd, name, self.queue) {
            Ok(id) => Some(id),
            Err(e) => {
                self.missed_scopes.push(e);
                None
            }
        }
    }

    /// Whether this executor records for a compute-only queue (`"compute"`): its barriers
    /// then name no graphics stage, which such a queue does not have.
    pub fn compute_only(&self) -> bool {
        self.queue == "compute"
    }

    /// The stages a pass's writes must be visible to: compute and copies, and fragment
    /// shaders (the host's transparents) on a graphics queue.
    pub(crate) fn later_stages(&self) -> vk::PipelineStageFlags2 {
        let stages = vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::COPY;
        if self.compute_only() {
            stages
        } else {
            stages | vk::PipelineStageFlags2::FRAGMENT_SHADER
        }
    }

    /// The command buffer.
    pub fn cmd(&self) -> vk::CommandBuffer {
        self.cmd
    }

    /// The device.
    pub fn device(&self) -> &Arc<Device> {
        self.device
    }

    /// Starts declaring a pass.
    pub fn pass<'e>(&'e mut self, name: &'e str) -> PassBuilder<'e, 'a> {
        PassBuilder { exec: self, name }
    }

    /// Opens a scope (and label) that later passes nest inside, e.g. a queue submission or
    /// the whole fog; close it with [`Executor::close_scope`].
    pub fn open_scope(&mut self, name: &str) -> Result<OpenScope> {
        self.device.begin_label(self.cmd, name);
        let id = match self.profiler.as_deref_mut() {
            Some(p) => Some(p.begin(self.cmd, name, self.queue)?),
            None => None,
        };
        Ok(OpenScope(id))
    }

    /// Closes a scope from [`Executor::open_scope`].
    pub fn close_scope(&mut self, scope: OpenScope) {
        if let (Some(p), Some(id)) = (self.profiler.as_deref_mut(), scope.0) {
            p.end(self.cmd, id);
        }
        self.device.end_label(self.cmd);
    }

    /// Runs arbitrary recording (e.g. a host's raster pass) inside a label and a scope;
    /// its result is the closure's.
    pub fn scoped<R>(
        &mut self,
        name: &str,
        record: impl FnOnce(vk::CommandBuffer) -> Result<R>,
    ) -> Result<R> {
        self.device.begin_label(self.cmd, name);
        let scope = self.begin_scope(name);
        let result = record(self.cmd);
        if let (Some(p), Some(id)) = (self.profiler.as_deref_mut(), scope) {
            p.end(self.cmd, id);
        }
        self.device.end_label(self.cmd);
        result
    }
}

impl<'e, 'a> PassBuilder<'e, 'a> {
    /// The pass is a compute dispatch of `pipeline` with `set`.
    pub fn compute(self, pipeline: &'e ComputePipeline, set: &'e DescriptorSet) -> ComputePass<'e, 'a> {
        ComputePass { exec: self.exec, name: self.name, pipeline, set, push: Vec::new() }
    }
}

impl ComputePass<'_, '_> {
    /// Push constants for the dispatch.
    pub fn push(mut self, bytes: &[u8]) -> Self {
        self.push = bytes.to_vec();
        self
    }

    /// Records the dispatch of `groups` work groups, then a barrier that makes its
    /// writes visible to later compute, fragment and copy work. Push constants of another
    /// size than the pipeline declares are an error, and then nothing is recorded.
    pub fn dispatch(self, groups: [u32; 3]) -> Result<()> {
        let ComputePass { exec, name, pipeline, set, push } = self;
        if push.len() as u32 != pipeline.push_bytes() {
            return Err(crate::FogError::invalid(
                name,
                format!(
                    "push constants of {} bytes, the pipeline declares {}",
                    push.len(),
                    pipeline.push_bytes()
                ),
            ));
        }
        let device = exec.device.clone();
        exec.scoped(name, |cmd| {
            if !push.is_empty() {
                pipeline.push(cmd, &push)?;
            }
            pipeline.dispatch(cmd, set, groups);
            Ok(())
        })?;
        let read = vk::AccessFlags2::SHADER_SAMPLED_READ
            | vk::AccessFlags2::SHADER_STORAGE_READ
            | vk::AccessFlags2::SHADER_STORAGE_WRITE;
        barrier::memory(
            &device,
            exec.cmd,
            (
                vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE
                    | vk::AccessFlags2::SHADER_SAMPLED_READ
                    | vk::AccessFlags2::SHADER_STORAGE_READ,
            ),
            (exec.later_stages(), read | vk::AccessFlags2::TRANSFER_READ),
        );
        Ok(())
    }
}
