//! The recorder: the frame's checks, its plan, its constants and temporal state, then one
//! walk over the plan's passes. Each arm says what its pass binds and pushes; the
//! executor wraps it in a debug label, a profiler scope and the barrier after it.
use super::pipelines::{declaration, Extents};
use super::resources::{cluster_count, History, Retired, GENERAL};
use super::{FogPlugin, Pending};
use crate::constants::FLAG_DEBUG_OUTPUTS;
use crate::inputs::check_scene;
use crate::plan::{FramePlan, PlanInputs};
use crate::{Executor, FogConstants, FogError, FogScene, FrameInputs, Pass, Result, ShadowCascades};

/// Most frame slots (constants + scatter volume) a plugin makes: enough for 8 frames in
/// flight of 2 records each.
pub(crate) const MAX_FRAME_SLOTS: usize = 16;
use brume_vk::{barrier, vk, DescriptorSet, Resource};

/// Little-endian bytes of 32-bit push constants.
fn push_words(words: [u32; 4]) -> Vec<u8> {
    words.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl FogPlugin {
    /// Records the fog for `scene` into the executor's command buffer: the compute phase
    /// and the apply, one after the other (the inline path). Checks `inputs` first
    /// (extents, formats, layouts, shadow faces) and records nothing when they are wrong.
    /// Then: a leading barrier from the host's declared last uses (and this plugin's
    /// previous frame) to its compute work; the frame constants; the ESM passes (sun
    /// filter ESM only); early out, light bins, density + lighting; scatter; apply into
    /// the host's target; a trailing barrier to the target's declared next use.
    pub fn record(&mut self, exec: &mut Executor, scene: &FogScene, inputs: &FrameInputs) -> Result<()> {
        self.compute_phase(exec, scene, inputs, false)?;
        self.record_apply(exec, inputs)
    }

    /// The compute phase alone, for a command buffer of the async compute queue (or any
    /// queue: on one queue it is the same path, submitted in order). It reads only the
    /// shadow maps and this plugin's own resources, so it can run while the host renders
    /// depth and surfaces; the early out, which needs this frame's depth, is left out
    /// (the plan says so). Follow it with [`FogPlugin::record_apply`] for the same frame,
    /// on the graphics queue, after a semaphore wait on this submission
    /// (docs/async-compute.md).
    pub fn record_compute(
        &mut self,
        exec: &mut Executor,
        scene: &FogScene,
        inputs: &FrameInputs,
    ) -> Result<()> {
        self.compute_phase(exec, scene, inputs, true)
    }

    /// The apply of the frame whose compute phase was recorded last: per pixel,
    /// `target = colour·T + S` (or the ray march, in that mode), then the trailing
    /// barrier. `inputs` are that frame's.
    pub fn record_apply(&mut self, exec: &mut Executor, inputs: &FrameInputs) -> Result<()> {
        // Every check before anything changes: a failed apply leaves the pending frame as
        // it was (its descriptor sets alive: the compute command buffer may be in flight).
        let Some(p) = self.pending.as_ref() else {
            return Err(FogError::invalid("record_apply", "no compute phase was recorded for this frame"));
        };
        if inputs.serial != p.serial {
            return Err(FogError::invalid(
                "inputs.serial",
                format!("{:?} is not the serial of the compute phase, {:?}", inputs.serial, p.serial),
            ));
        }
        inputs.check(self.output_size, |f| self.storable(f))?;
        let last = if p.march.is_some() { Pass::RayMarch } else { Pass::Apply };
        self.pipelines.get(last, p.plan.variant)?;
        let march_set = match p.march {
            Some(_) => Some(self.march_set(inputs, p.plan.runs(Pass::ShadowDownsample), p.slot)?),
            None => None,
        };
        let Some(p) = self.pending.take() else {
            return Err(FogError::invalid("record_apply", "no compute phase was recorded for this frame"));
        };
        self.record_last_pass(exec, inputs, &p, march_set.as_ref());
        let Pending { slot, plan, sets, advance_history, serial, .. } = p;
        let mut used = vec![sets.inject, sets.apply, sets.tiles];
        used.extend(sets.downsample);
        used.extend(sets.sun_columns);
        used.extend(sets.light_paths);
        used.extend(march_set);
        self.sets_in_flight.push(serial.frame, used);
        // The frame is recorded: what it uploads and initialises is now the GPU's.
        self.uninitialised = false;
        for s in &mut self.res.slots {
            s.uninitialised = false;
        }
        self.last_slot = slot;
        self.last_serial = Some(serial);
        self.debug_uninitialised = false;
        self.lights.current = true;
        self.res.media.textures_current = true;
        if let (Some(camera), Some(h)) = (advance_history, self.res.history.as_mut()) {
            h.read = 1 - h.read;
            h.frames = h.frames.saturating_add(1);
            h.camera = camera;
            h.uninitialised = false;
        }
        self.frame += 1;
        self.last_plan = Some(plan);
        Ok(())
    }

    /// The plan's inputs this frame, from what the host handed in and the plugin's state.
    fn plan_inputs(&self, scene: &FogScene, inputs: &FrameInputs, async_phase: bool) -> PlanInputs {
        let shadows = inputs.shadows;
        // A shadow-casting sun over a scene with nothing to cast shadows has no cascades:
        // it is simply unshadowed.
        let sun_cascades = inputs.sun_atlas.is_some()
            && !shadows.cascades.cascades.is_empty()
            && scene.sun.as_ref().map(|s| s.shadows).unwrap_or(false);
        PlanInputs {
            sun_cascades,
            light_shadow_faces: !shadows.lights.faces.is_empty() && inputs.light_atlas.is_some(),
            async_compute: async_phase,
            ray_march: self.ray_march.is_some(),
            full: self.full_plan,
            no_near_lights: !self.near_lights,
            no_sun_edges: !self.sun_edges,
            no_light_paths: !self.light_paths,
            history_frames: self.res.history.as_ref().map_or(0, |h| h.frames),
        }
    }

    fn compute_phase(
        &mut self,
        exec: &mut Executor,
        scene: &FogScene,
        inputs: &FrameInputs,
        async_phase: bool,
    ) -> Result<()> {
        if self.pending.is_some() {
            return Err(FogError::invalid(
                "record_compute",
                "the previous frame's record_apply was not called",
            ));
        }
        let serial = inputs.serial;
        serial.check(self.last_serial, self.frames_in_flight)?;
        check_scene(scene, &self.settings)?;
        inputs.check(self.output_size, |f| self.storable(f))?;
        inputs.check_shadows(scene, self.res.esm.as_ref().map(|e| e.desc))?;
        // What the frames the GPU has finished held is free again.
        self.sets_in_flight.release(serial.completed);
        self.res.retired.release(serial.completed);
        let shadows = inputs.shadows;
        self.pack_light_changes(scene, &shadows.lights, inputs.light_changes);
        let plan_inputs = self.plan_inputs(scene, inputs, async_phase);
        let plan = FramePlan::for_scene(scene, &scene.settings, &plan_inputs);
        let no_cascades = ShadowCascades::default();
        let esm_size = self.res.esm.as_ref().map(|e| [e.a.extent()[0], e.a.extent()[1]]).unwrap_or([1, 1]);
        let mut constants = FogConstants::new(
            scene,
            self.output_size,
            if plan_inputs.sun_cascades { &shadows.cascades } else { &no_cascades },
            esm_size,
            scene.lights.len() as u32,
        );
        if self.res.debug.is_some() {
            constants.set_flag(FLAG_DEBUG_OUTPUTS);
        }
        let (visible_volumes, all_volumes, grid) = self.prepare_media(scene, &plan)?;
        constants.set_media(visible_volumes, all_volumes, grid.as_ref());
        let temporal = plan.runs(Pass::Temporal);
        if temporal && std::mem::take(&mut self.poison_history) {
            constants.set_flag(crate::constants::FLAG_POISON_HISTORY);
        }
        if temporal {
            if self.res.history.is_none() {
                self.res.history =
                    Some(History::new(&self.device, self.settings.resolution, constants.camera_rows())?);
            }
            if let Some(h) = &self.res.history {
                // One node per cell per frame, still or moving. The first frame of a history
                // takes every cell's midpoint (a single centred sample, like AC4's); from
                // the second on, this frame's Halton point rotated per cell. Each cell
                // keeps a running mean while its history is young, then the set weight
                // (fog_temporal.cs).
                // Lights that changed let the cells they light start again; more than the
                // shader is told of, and every cell does.
                let fresh = h.frames == 0 || self.lights.changed_overflow;
                let weight = if fresh { 0.0 } else { scene.settings.temporal.unwrap_or(0.0) };
                // The checkerboard: half the columns a frame while the view and the lights
                // hold still and there is a history to keep the other half from. Each cell
                // takes a node every other frame, so the Halton index advances every other
                // frame (docs/temporal.md: under a moving view it cost up to 1.8x the
                // error, and a moving light's trail doubled).
                let still = h.camera == constants.camera_rows() && self.lights.changed.is_empty();
                let checker =
                    scene.settings.checkerboard && !fresh && still && self.settings.resolution[0] >= 2;
                let index = if checker { self.frame / 2 } else { self.frame };
                let offset = if h.frames == 0 { 0.5 } else { halton(index) };
                let changed = self.lights.changed.len() as u32;
                constants.set_temporal(weight, Some(offset), h.frames > 0, changed, &h.camera);
                if checker {
                    constants.set_checkerboard(self.frame % 2 == 1);
                }
            }
        } else if let Some(h) = &mut self.res.history {
            h.frames = 0; // off: the next frame that turns it on starts afresh
        }

        let slots = scene.lights.len();
        if plan.runs(Pass::LightPaths) && self.res.light_paths.as_ref().is_none_or(|(_, n)| *n < slots) {
            // Room for the slots rounded up to 4, so a growing light table remakes it rarely;
            // the old one waits for the frames that may still read it.
            let n = slots.max(1).next_multiple_of(4).min(crate::plan::LIGHT_PATH_SLOTS);
            let table = super::resources::light_paths(&self.device, n)?;
            if let Some((old, _)) = self.res.light_paths.replace((table, n)) {
                let last = self.last_serial.map_or(0, |l| l.frame);
                self.res.retired.push(last, Retired { images: Vec::new(), tables: vec![old] });
            }
        }
        if plan.runs(Pass::SunColumns) && self.res.sun_columns.is_none() {
            self.res.sun_columns =
                Some(super::resources::sun_columns(&self.device, self.settings.resolution)?);
        }
        let slot = self.free_slot(serial)?;
        self.prepare_during_record(plan.variant)?;
        // Everything that can fail is made before the first command: a failed record
        // records nothing.
        let sets = self.frame_sets(inputs, &plan, slot)?;
        let own = self.own_sets(&plan, slot, constants.view_moved())?;
        for &pass in plan.passes.iter().filter(|p| **p != Pass::FogConstants) {
            self.pipelines.get(pass, plan.variant)?;
        }

        self.walk_compute_passes(exec, inputs, &plan, &sets, &own, &constants, slot);
        self.slot_serials[slot] = serial.frame;
        let OwnSets { extinction, temporal: blend, scatter } = own;
        self.sets_in_flight
            .push(serial.frame, extinction.into_iter().chain(blend).chain([scatter]).collect());
        let advance_history = temporal.then(|| constants.camera_rows());
        self.pending = Some(Pending { slot, plan, sets, advance_history, march: self.ray_march, serial });
        Ok(())
    }

    /// A frame slot no frame the GPU may still be running uses; one more when every slot
    /// is in flight (several records a frame), up to [`MAX_FRAME_SLOTS`].
    fn free_slot(&mut self, serial: crate::FrameSerial) -> Result<usize> {
        let free = (0..self.slot_serials.len()).filter(|&i| self.slot_serials[i] <= serial.completed);
        if let Some(i) = free.min_by_key(|&i| self.slot_serials[i]) {
            return Ok(i);
        }
        if self.res.slots.len() >= MAX_FRAME_SLOTS {
            return Err(FogError::invalid(
                "inputs.serial",
                format!(
                    "all {MAX_FRAME_SLOTS} frame slots are held by frames the GPU has not finished \
                     (frame {}, completed {}): at most {MAX_FRAME_SLOTS} records among the frames in flight",
                    serial.frame, serial.completed
                ),
            ));
        }
        self.res.add_slot(&self.device, &self.pipelines)?;
        self.slot_serials.push(0);
        Ok(self.res.slots.len() - 1)
    }

    /// The sets of the passes that bind only the plugin's own resources and change per
    /// frame.
    fn own_sets(&self, plan: &FramePlan, slot: usize, view_moved: bool) -> Result<OwnSets> {
        let s = &self.res.slots[slot];
        let media = if plan.runs(Pass::ExtinctionVolume) {
            // Density noise only: the fog volumes' paths are closed forms (volume_paths).
            let m = &self.res.media;
            Some(self.pipelines.get(Pass::ExtinctionVolume, 0)?.set(&[
                ("fog_constants", Resource::Buffer(&s.constants)),
                ("out_sigma", Resource::Image(&m.grid.0, GENERAL)),
                ("out_sun_depth", Resource::Image(&m.grid.1, GENERAL)),
            ])?)
        } else {
            None
        };
        let temporal = if plan.runs(Pass::Temporal) {
            let Some(h) = &self.res.history else {
                return Err(FogError::invalid("plan", "temporal without a history"));
            };
            let (read, write) = (&h.volumes[h.read], h.written());
            let v = &self.res.volumes;
            Some(self.pipelines.get(Pass::Temporal, temporal_key(view_moved))?.set(&[
                ("fog_constants", Resource::Buffer(&s.constants)),
                ("this_source", Resource::Image(&v.source, GENERAL)),
                ("this_extinction", Resource::Image(&v.extinction, GENERAL)),
                ("history_source", Resource::Image(&read.0, GENERAL)),
                ("history_extinction", Resource::Image(&read.1, GENERAL)),
                ("linear_clamp", Resource::Sampler(&self.res.sampler)),
                ("next_source", Resource::Image(&write.0, GENERAL)),
                ("next_extinction", Resource::Image(&write.1, GENERAL)),
                ("changed_light_table", self.res.changed_lights.read()),
            ])?)
        } else {
            None
        };
        let (source, extinction) = self.blended_volumes(plan);
        let scatter = self.pipelines.get(Pass::Scatter, 0)?.set(&[
            ("fog_constants", Resource::Buffer(&s.constants)),
            ("in_source", Resource::Image(source, GENERAL)),
            ("in_extinction", Resource::Image(extinction, GENERAL)),
            ("out_q", Resource::Image(&s.q, GENERAL)),
            ("out_tau", Resource::Image(&s.tau, GENERAL)),
        ])?;
        Ok(OwnSets { extinction: media, temporal, scatter })
    }

    /// The (J, σt) volumes scatter and apply read: under temporal reprojection the history
    /// pair this frame writes (the blend), else density + lighting's own.
    pub(super) fn blended_volumes(&self, plan: &FramePlan) -> (&brume_vk::Image, &brume_vk::Image) {
        match (&self.res.history, plan.runs(Pass::Temporal)) {
            (Some(h), true) => (&h.written().0, &h.written().1),
            _ => (&self.res.volumes.source, &self.res.volumes.extinction),
        }
    }

    /// Where this frame's dispatch sizes come from.
    fn extents(&self) -> Extents {
        let esm = self.res.esm.as_ref().map(|e| [e.a.extent()[0], e.a.extent()[1]]).unwrap_or([1, 1]);
        let [gx, gy, _] = self.res.media.grid.0.extent();
        Extents {
            froxels: self.settings.resolution,
            clusters: cluster_count(self.settings.resolution),
            esm,
            extinction_grid: [gx, gy],
            pixels: self.output_size,
            // This frame's slots, as pack_light_changes left them.
            light_slots: self.lights.packed.len() as u32,
        }
    }

    /// One dispatch of `pass` (its pipeline for `variant`, its declared work groups) in
    /// the profiler scope `scope`. The pipeline was looked up before the frame's first
    /// command (`compute_phase`, `record_apply`); were it missing, the pass is skipped.
    fn dispatch(
        &self,
        exec: &mut Executor,
        pass: Pass,
        scope: &str,
        variant: u32,
        set: &DescriptorSet,
        push: &[u8],
    ) {
        self.dispatch_over(exec, pass, scope, variant, set, push, false);
    }

    /// [`Self::dispatch`], over the checkerboard's half of the froxel columns when `half`
    /// (density + lighting: its thread x takes the x-th computed column of its row).
    #[allow(clippy::too_many_arguments)]
    fn dispatch_over(
        &self,
        exec: &mut Executor,
        pass: Pass,
        scope: &str,
        variant: u32,
        set: &DescriptorSet,
        push: &[u8],
        half: bool,
    ) {
        let (Ok(d), Ok(p)) = (declaration(pass), self.pipelines.get(pass, variant)) else { return };
        let mut extents = self.extents();
        if half {
            extents.froxels[0] = extents.froxels[0].div_ceil(2);
        }
        let groups = d.groups.count(&extents);
        // Only a push of another size than PASSES declares fails, before recording
        // anything; every pass runs in the tests, so that is a bug caught there.
        let pushed = exec.pass(scope).compute(&p.pipeline, set).push(push).dispatch(groups);
        debug_assert!(pushed.is_ok(), "{pushed:?}");
    }

    /// The compute phase's passes in the plan's order. Every pipeline and set it binds was
    /// made before (compute_phase), so nothing here fails half-way through the frame.
    #[allow(clippy::too_many_arguments)]
    fn walk_compute_passes(
        &self,
        exec: &mut Executor,
        inputs: &FrameInputs,
        plan: &FramePlan,
        sets: &super::sets::FrameSets,
        own: &OwnSets,
        constants: &FogConstants,
        slot: usize,
    ) {
        let s = &self.res.slots[slot];
        for &pass in &plan.passes {
            let name = pass.name();
            let mut run = |scope: &str, variant: u32, set: Option<&DescriptorSet>, push: &[u8]| {
                if let Some(set) = set {
                    self.dispatch(exec, pass, scope, variant, set, push);
                }
            };
            match pass {
                Pass::FogConstants => self.record_uploads(exec, inputs, constants, slot),
                Pass::ShadowDownsample => run(name, 0, sets.downsample.as_ref(), &[]),
                Pass::ShadowBlurX | Pass::ShadowBlurY => {
                    if let (Some(e), Some((x, y))) = (self.res.esm.as_ref(), s.blur.as_ref()) {
                        let tile_width = e.a.extent()[0] / e.desc.tiles;
                        let (dx, dy, set) = if pass == Pass::ShadowBlurX { (1, 0, x) } else { (0, 1, y) };
                        run(name, 0, Some(set), &push_words([dx, dy, tile_width, 0]));
                    }
                }
                Pass::ExtinctionVolume => run(name, 0, own.extinction.as_ref(), &[]),
                Pass::DepthTiles => {
                    // Mode 0 reduces each column's depth, mode 1 takes its 3×3 maximum.
                    for (mode, scope) in pass.scopes().iter().enumerate() {
                        run(scope, 0, Some(&sets.tiles), &push_words([mode as u32, 0, 0, 0]));
                    }
                }
                Pass::LightBins => run(name, 0, Some(&s.bins_set), &[]),
                Pass::LightPaths => run(name, plan.variant, sets.light_paths.as_ref(), &[]),
                Pass::DensityLighting => {
                    let half = constants.checkerboard();
                    self.dispatch_over(exec, pass, name, plan.variant, &sets.inject, &[], half);
                }
                Pass::Temporal => run(name, temporal_key(constants.view_moved()), own.temporal.as_ref(), &[]),
                Pass::Scatter => run(name, 0, Some(&own.scatter), &[]),
                Pass::SunColumns => run(name, plan.variant, sets.sun_columns.as_ref(), &[]),
                // The apply phase: record_apply.
                Pass::Apply | Pass::RayMarch => {}
            }
        }
    }

    /// The apply's barriers and its dispatch, or the ray march's.
    fn record_last_pass(
        &self,
        exec: &mut Executor,
        inputs: &FrameInputs,
        p: &Pending,
        march_set: Option<&DescriptorSet>,
    ) {
        let device = self.device.clone();
        let (host_stage, host_access) = inputs.last_uses();
        // The host's depth, colour and target were last used by its own work, possibly in
        // another submission of this queue: order them before the apply (the compute
        // phase's writes arrive through the semaphore, or the executor's barrier inline).
        barrier::memory(
            &device,
            exec.cmd(),
            (
                host_stage | vk::PipelineStageFlags2::COMPUTE_SHADER,
                host_access | vk::AccessFlags2::SHADER_WRITE,
            ),
            (
                vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::SHADER_READ | vk::AccessFlags2::SHADER_WRITE,
            ),
        );
        match (p.march, march_set) {
            (Some(m), Some(set)) => {
                let push = push_words([m.steps, m.jitter as u32, 0, 0]);
                self.dispatch(exec, Pass::RayMarch, Pass::RayMarch.name(), 0, set, &push);
            }
            _ => self.dispatch(exec, Pass::Apply, Pass::Apply.name(), p.plan.variant, &p.sets.apply, &[]),
        }
        let next = inputs.target.next_use;
        barrier::memory(
            &device,
            exec.cmd(),
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            (next.0 | vk::PipelineStageFlags2::COPY, next.1 | vk::AccessFlags2::TRANSFER_READ),
        );
    }
}

/// Temporal's pipeline key: the moving view's resample and clamp only when the camera moved.
fn temporal_key(view_moved: bool) -> u32 {
    if view_moved {
        crate::plan::V_VIEW_MOVED
    } else {
        0
    }
}

/// The per-frame sets of the passes that bind only the plugin's own resources: the
/// extinction volume's and temporal's when the plan runs them, and scatter's.
struct OwnSets {
    extinction: Option<DescriptorSet>,
    temporal: Option<DescriptorSet>,
    scatter: DescriptorSet,
}

/// The node offset of frame `frame` in [0, 1): the base-2 Halton (van der Corput) point,
/// cycling over 16 frames.
fn halton(frame: u64) -> f32 {
    let (mut i, mut f, mut r) = (frame % 16 + 1, 1.0f32, 0.0f32);
    while i > 0 {
        f *= 0.5;
        r += f * (i % 2) as f32;
        i /= 2;
    }
    r
}
