//! The fog plugin: what an engine creates, resizes and calls each frame.
//!
//! Lifetime rules an engine relies on: nothing here submits to a queue or waits (layout
//! transitions of the plugin's own images are recorded into the first frame's command
//! buffer); everything a `record` uses (its descriptor sets, its frame slot, what `resize`
//! replaces) is tagged with the frame's [`crate::FrameSerial`] and freed or reused only
//! once the engine says that frame has completed, so the host may hand different images
//! every frame and record any number of times a frame (a slot is added when every slot
//! is still in flight).
//!
//! Where things are: pipelines.rs declares every pass (shader, push constants, variant,
//! dispatch); resources.rs allocates; record.rs builds the frame's plan and walks it;
//! sets.rs binds this frame's images; uploads.rs packs lights, media and constants; the
//! checks on what the host hands in are in inputs.rs.
mod pipelines;
mod record;
mod resources;
mod sets;
mod uploads;

pub use resources::MAX_LIGHTS;

use crate::plan::{FramePlan, PlanInputs, V_LIGHTS, V_NEAR_LIGHTS};
use crate::serial::InFlight;
use crate::{FogError, FogMemory, FogScene, FogSettings, FrameSerial, Pass, Result};
use brume_vk::{vk, DescriptorSet, Device, Image, Sampler};
use pipelines::Pipelines;
use resources::{debug_images, Resources, ResourcesDesc, Retired};
use sets::FrameSets;
use std::collections::HashMap;
use std::sync::Arc;

/// The sun-cascade atlas the plugin is made for: its size is fixed for the plugin's life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SunAtlasDesc {
    /// Atlas size in texels: `tiles` square cascades side by side, each of even size.
    pub size: [u32; 2],
    /// Cascades in the atlas, 1 to 4.
    pub tiles: u32,
}

/// A pipeline a frame had to build while it was recorded: the stall
/// [`FogPlugin::prepare_for`] (or a scene in [`FogPluginDesc`]) avoids.
#[derive(Clone, Debug, PartialEq)]
pub struct Hitch {
    /// The shader (`shaders_hlsl/<shader>.hlsl`).
    pub shader: &'static str,
    /// Its variant key (the plan's variant bits it is specialised by).
    pub variant: u32,
    /// How long the build took, milliseconds (CPU time of the `record` call).
    pub ms: f64,
    /// Which recorded frame (0-based count of frames the plugin recorded).
    pub frame: u64,
}

/// How to create a [`FogPlugin`].
pub struct FogPluginDesc<'a> {
    /// The device (Brume's own, or the engine's wrapped by `Device::from_raw`).
    pub device: &'a Arc<Device>,
    /// Volume settings (the resolution is fixed for the plugin's lifetime).
    pub settings: &'a FogSettings,
    /// The scene the first frames will show, if known: its shader variant is built at
    /// creation instead of on the first frame (see [`FogPlugin::prepare_for`] for every
    /// variant a level can need). `None`: built on the first frame, a [`Hitch`].
    pub scene: Option<&'a FogScene>,
    /// Output size in pixels ([`FogPlugin::resize`] changes it).
    pub output_size: [u32; 2],
    /// How many engine frames the host keeps in flight (1 to 8): frame k is recorded only
    /// after the GPU finished frame k − `frames_in_flight` (checked against
    /// [`crate::FrameInputs::serial`]). Several `record` calls a frame count as one frame.
    pub frames_in_flight: u32,
    /// The sun cascades' atlas, if the host renders one.
    pub sun_atlas: Option<SunAtlasDesc>,
    /// Also write S and T into images of the plugin's own ([`FogPlugin::debug_outputs`]),
    /// for tools and tests. Off in an engine: 2 × 16 bytes a pixel.
    pub debug_outputs: bool,
}

/// The per-pixel ray march that [`FogPlugin::set_ray_march`] switches to: the peer the
/// froxel path is measured against (fog_raymarch.cs.hlsl).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RayMarchSettings {
    /// Samples per pixel, 1 to 4096.
    pub steps: u32,
    /// One random offset per pixel shared by its steps (interleaved gradient noise), as
    /// Bevy's volumetric fog; false: each step sampled at its midpoint (stratified).
    pub jitter: bool,
}

/// The light table's upload state: which slots the buffer holds and this frame's packing.
struct LightUploads {
    /// Whether the buffer holds every slot of the last recorded frame (false before the
    /// first frame and after a failed `record`: the next one uploads them all).
    current: bool,
    /// The shadow faces the uploaded slots were packed with.
    faces_packed: Vec<Option<u32>>,
    /// Scratch for this frame's packed slots and the (first slot, slots) of each upload.
    bytes: Vec<u8>,
    uploads: Vec<(usize, usize)>,
    /// Every slot as last packed, to tell which changed.
    packed: Vec<crate::GpuLight>,
    /// This frame's changed slots as (old, new), for temporal reprojection, and whether
    /// more changed than it is told of.
    changed: Vec<(crate::GpuLight, crate::GpuLight)>,
    changed_overflow: bool,
}

/// A compute phase recorded and waiting for its apply.
struct Pending {
    slot: usize,
    plan: FramePlan,
    sets: FrameSets,
    /// The temporal history to flip once the apply is recorded: this frame's camera rows.
    advance_history: Option<[[f32; 4]; 4]>,
    /// The ray march's settings when this frame marches instead of applying the froxels.
    march: Option<RayMarchSettings>,
    /// The frame's serial.
    serial: FrameSerial,
}

/// The fog plugin. Create it from the host's device, then call [`FogPlugin::record`]
/// every frame with that frame's [`crate::FrameInputs`].
pub struct FogPlugin {
    device: Arc<Device>,
    settings: FogSettings,
    output_size: [u32; 2],
    frames_in_flight: u32,
    pipelines: Pipelines,
    res: Resources,
    lights: LightUploads,
    /// The compute phase recorded by `record_compute`, waiting for `record_apply`.
    pending: Option<Pending>,
    /// Plugin images not yet moved out of UNDEFINED (done in the next recorded frame):
    /// all of them before the first frame, the debug S/T after a resize.
    uninitialised: bool,
    debug_uninitialised: bool,
    /// The descriptor sets of frames the GPU may still be running, by serial.
    sets_in_flight: InFlight<Vec<DescriptorSet>>,
    /// Per frame slot, the serial of the last frame that used it (0: none).
    slot_serials: Vec<u64>,
    /// The slot of the last recorded frame.
    last_slot: usize,
    /// The serial of the last recorded frame.
    last_serial: Option<FrameSerial>,
    /// Frames recorded (the temporal node sequence's index).
    frame: u64,
    /// The plan of the last recorded frame.
    last_plan: Option<FramePlan>,
    /// Record every pass and path whatever the scene needs (tests, comparisons).
    full_plan: bool,
    /// The lights' near field per pixel (on unless [`FogPlugin::set_near_lights`] said off).
    near_lights: bool,
    /// The sun edges in the apply (on unless [`FogPlugin::set_sun_edges`] said off).
    sun_edges: bool,
    /// The light paths' table (on unless [`FogPlugin::set_light_paths`] said off).
    light_paths: bool,
    /// Whether the device can store to a format, asked once per format.
    storable: std::sync::Mutex<HashMap<vk::Format, bool>>,
    /// The per-pixel ray march instead of the froxel passes (`brume report`'s peer).
    ray_march: Option<RayMarchSettings>,
    /// Test hook: the next temporal frame stores NaN into half its history texels.
    poison_history: bool,
    /// Pipelines built while recording.
    hitches: Vec<Hitch>,
}

impl FogPlugin {
    /// Creates pipelines and volumes from the built-in shaders. Records and submits nothing.
    pub fn new(desc: &FogPluginDesc) -> Result<FogPlugin> {
        FogPlugin::with_shaders(desc, brume_shaders::ShaderSet::default())
    }

    /// As [`FogPlugin::new`], with `shaders` in place of the built-in modules of the same
    /// names (live shader reload); the variants built later use them too.
    pub fn with_shaders(desc: &FogPluginDesc, shaders: brume_shaders::ShaderSet) -> Result<FogPlugin> {
        desc.settings.validate()?;
        crate::check_output_size(desc.output_size)?;
        if !(1..=8).contains(&desc.frames_in_flight) {
            return Err(FogError::invalid(
                "frames_in_flight",
                format!("{} is not in 1..=8", desc.frames_in_flight),
            ));
        }
        if let Some(a) = &desc.sun_atlas {
            crate::inputs::check_sun_atlas(a)?;
        }
        check_device_limits(desc.device, desc.output_size, desc.debug_outputs)?;
        let device = desc.device;
        let pipelines = Pipelines::new(device, shaders)?;
        let res = Resources::new(
            device,
            &pipelines,
            &ResourcesDesc {
                settings: desc.settings,
                output_size: desc.output_size,
                frames_in_flight: desc.frames_in_flight,
                sun_atlas: desc.sun_atlas,
                debug_outputs: desc.debug_outputs,
            },
        )?;
        let mut plugin = FogPlugin {
            device: device.clone(),
            settings: desc.settings.clone(),
            output_size: desc.output_size,
            frames_in_flight: desc.frames_in_flight,
            pipelines,
            res,
            lights: LightUploads {
                current: false,
                faces_packed: Vec::new(),
                packed: Vec::new(),
                changed: Vec::new(),
                changed_overflow: false,
                bytes: Vec::new(),
                uploads: Vec::new(),
            },
            pending: None,
            uninitialised: true,
            debug_uninitialised: true,
            sets_in_flight: InFlight::default(),
            slot_serials: vec![0; desc.frames_in_flight as usize],
            last_slot: 0,
            last_serial: None,
            frame: 0,
            last_plan: None,
            full_plan: false,
            near_lights: true,
            sun_edges: true,
            light_paths: true,
            storable: std::sync::Mutex::new(HashMap::new()),
            ray_march: None,
            poison_history: false,
            hitches: Vec::new(),
        };
        if let Some(scene) = desc.scene {
            // The plan of a first inline frame and of those after it (temporal).
            let sun_cascades = scene.sun.as_ref().is_some_and(|s| s.shadows);
            let light_shadow_faces = scene.lights.iter().any(|l| l.shadows);
            for history_frames in [0, 1] {
                let inputs =
                    PlanInputs { sun_cascades, light_shadow_faces, history_frames, ..Default::default() };
                plugin.prepare_variant(FramePlan::for_scene(scene, &scene.settings, &inputs).variant)?;
            }
        }
        Ok(plugin)
    }

    /// Changes the output size: only the debug S and T images depend on it (the volumes
    /// and pipelines do not). Records and waits for nothing; the old images are freed once
    /// no frame in flight can use them.
    pub fn resize(&mut self, output_size: [u32; 2]) -> Result<()> {
        crate::check_output_size(output_size)?;
        check_device_limits(&self.device, output_size, self.res.debug.is_some())?;
        if self.pending.is_some() {
            return Err(FogError::invalid(
                "resize",
                "between record_compute and record_apply; resize after the apply",
            ));
        }
        if output_size == self.output_size {
            return Ok(());
        }
        if self.res.debug.is_some() {
            let new = debug_images(&self.device, output_size)?;
            if let Some((s, t)) = self.res.debug.replace(new) {
                let serial = self.last_serial.map_or(0, |l| l.frame);
                self.res.retired.push(serial, Retired { images: vec![s, t], tables: Vec::new() });
            }
            self.debug_uninitialised = true;
        }
        self.output_size = output_size;
        Ok(())
    }

    /// Whether the device can store to `format` (asked once per format).
    fn storable(&self, format: vk::Format) -> bool {
        if let Ok(cache) = self.storable.lock() {
            if let Some(&known) = cache.get(&format) {
                return known;
            }
        }
        let instance = self.device.instance().raw();
        // SAFETY: valid physical device.
        let props = unsafe { instance.get_physical_device_format_properties(self.device.physical(), format) };
        let ok = props.optimal_tiling_features.contains(vk::FormatFeatureFlags::STORAGE_IMAGE);
        if let Ok(mut cache) = self.storable.lock() {
            cache.insert(format, ok);
        }
        ok
    }

    /// Builds the density + lighting and apply pipelines of plan variant `variant` now
    /// (they are otherwise built on the first frame that needs them, a [`Hitch`]): a host
    /// that makes a plugin again (live shader reload) learns of a failure before it drops
    /// the old one.
    pub fn prepare_variant(&mut self, variant: u32) -> Result<()> {
        self.pipelines.prepare_variant(variant).map(|_| ())
    }

    /// Builds now every shader variant `scene` can need, so no frame of it stalls on a
    /// pipeline build: with and without the sun's cascades and the lights' shadow faces
    /// (a frame may come without them), inline and async compute, a fresh and a running
    /// temporal history, and inline with and without the lights' near field (it follows
    /// whether a light's near sphere is in view). Call it when a level loads; what it would build on lavapipe
    /// takes 65–185 ms a variant. Returns the variants it built.
    ///
    /// Frames that still build one record it as a [`Hitch`] ([`FogPlugin::hitches`]).
    pub fn prepare_for(&mut self, scene: &FogScene) -> Result<Vec<u32>> {
        let sun_shadows = scene.sun.as_ref().is_some_and(|s| s.shadows);
        let light_shadows = scene.lights.iter().any(|l| l.shadows);
        let mut variants = Vec::new();
        for bits in 0..16u32 {
            let inputs = PlanInputs {
                sun_cascades: bits & 1 != 0,
                light_shadow_faces: bits & 2 != 0,
                async_compute: bits & 4 != 0,
                history_frames: (bits >> 3) & 1,
                ray_march: false,
                full: self.full_plan,
                no_near_lights: !self.near_lights,
                no_sun_edges: !self.sun_edges,
                no_light_paths: !self.light_paths,
            };
            if (inputs.sun_cascades && !sun_shadows) || (inputs.light_shadow_faces && !light_shadows) {
                continue;
            }
            let v = FramePlan::for_scene(scene, &scene.settings, &inputs).variant;
            // A light's near field enters and leaves the view as the camera moves: both.
            let near_both = v & V_LIGHTS != 0 && !inputs.async_compute && self.near_lights;
            let both = if near_both { [v | V_NEAR_LIGHTS, v & !V_NEAR_LIGHTS] } else { [v, v] };
            for v in both {
                if !variants.contains(&v) {
                    variants.push(v);
                }
            }
        }
        let mut built = Vec::new();
        for &v in &variants {
            if !self.pipelines.prepare_variant(v)?.is_empty() {
                built.push(v);
            }
        }
        Ok(built)
    }

    /// The pipelines built while recording frames (none once warm): what the frame
    /// waited for and how long.
    pub fn hitches(&self) -> &[Hitch] {
        &self.hitches
    }

    /// Builds `variant`'s pipelines if a frame being recorded needs them, as hitches.
    fn prepare_during_record(&mut self, variant: u32) -> Result<()> {
        for (shader, key, ms) in self.pipelines.prepare_variant(variant)? {
            self.hitches.push(Hitch { shader, variant: key, ms, frame: self.frame });
        }
        Ok(())
    }

    /// Switches to the per-pixel ray march (`Some`) or back to the froxel passes.
    pub fn set_ray_march(&mut self, march: Option<RayMarchSettings>) -> Result<()> {
        if let Some(m) = march {
            if !(1..=4096).contains(&m.steps) {
                return Err(FogError::invalid("ray_march.steps", format!("{} is not in 1..=4096", m.steps)));
            }
            self.pipelines.prepare(Pass::RayMarch, 0)?;
        }
        self.ray_march = march;
        Ok(())
    }

    /// Drops the temporal history (a camera cut, a teleport): the next frame starts a new
    /// one instead of blending with what is no longer there.
    pub fn reset_history(&mut self) {
        if let Some(h) = &mut self.res.history {
            h.frames = 0;
        }
    }

    /// Test hook for the stability suite: in the next frame with temporal reprojection
    /// every history fetch meets NaN, as one from a history with NaN in every other texel
    /// does through the trilinear filter, so a test can check that the frames stay finite
    /// and converge (fog_temporal.cs drops non-finite history). Not for engines.
    #[doc(hidden)]
    pub fn poison_next_history(&mut self) {
        self.poison_history = true;
    }

    /// What the plugin holds in device memory now, by what it is for (docs/memory.md).
    pub fn device_memory(&self) -> FogMemory {
        self.res.memory(self.sets_in_flight.iter().map(|r| r.len() as u64).sum())
    }

    /// The plan of the last recorded frame: passes, variant, omissions with reasons.
    pub fn last_plan(&self) -> Option<&FramePlan> {
        self.last_plan.as_ref()
    }

    /// Record every pass and shader path from now on, whatever the scene needs (the
    /// reference the reduced plans are tested against).
    pub fn force_full_plan(&mut self, on: bool) {
        self.full_plan = on;
    }

    /// The lights' near field per pixel (on by default): the in-scatter within a few froxel
    /// widths of each light along each pixel's own ray, where the froxels alone are up to
    /// 12% dark (docs/light-cores.md). Off, the froxels take every light whole and the
    /// apply is a plain composite; the async path is always without it.
    pub fn set_near_lights(&mut self, on: bool) {
        self.near_lights = on;
    }

    /// The sun edges (on by default): where the four froxel columns the apply blends differ,
    /// each pixel looks up the sun's shadow along its own ray and re-weighs them, so a
    /// shadow narrower than a column stays sharp (docs/sun-edges.md). Off, the apply blends
    /// the columns as they are; the async path is always without it.
    pub fn set_sun_edges(&mut self, on: bool) {
        self.sun_edges = on;
    }

    /// The light paths' table (on by default): each light's optical depth through the fog
    /// volumes by direction and distance, built once a frame, which density + lighting
    /// reads once per light and segment (docs/frame-plan.md, "The light paths' table").
    /// Off, each segment takes the volumes' chords in closed form.
    pub fn set_light_paths(&mut self, on: bool) {
        self.light_paths = on;
    }

    /// The scatter volume for the host's transparents: (q, tau), both RGBA32F 3D in
    /// GENERAL layout; see `shaders_hlsl/include/fog_apply.hlsli`, with
    /// [`FogPlugin::constants`] at binding 0 and [`FogPlugin::sampler`].
    pub fn scatter_volume(&self) -> (&Image, &Image) {
        let s = &self.res.slots[self.last_slot()];
        (&s.q, &s.tau)
    }

    /// The frame constants buffer the fog shaders and `fog_apply.hlsli` read (a storage
    /// buffer for the fog's passes, a uniform buffer for the host's transparents).
    pub fn constants(&self) -> &brume_vk::Buffer {
        &self.res.slots[self.last_slot()].constants
    }

    /// The frame slot of the last recorded frame (of the frame being recorded between
    /// `record_compute` and `record_apply`).
    fn last_slot(&self) -> usize {
        match &self.pending {
            Some(p) => p.slot,
            None => self.last_slot,
        }
    }

    /// The linear clamp sampler for the scatter volume.
    pub fn sampler(&self) -> &Sampler {
        &self.res.sampler
    }

    /// (S, T) when created with `debug_outputs`: RGBA32F 2D in GENERAL layout, written by
    /// the last recorded frame's apply pass.
    pub fn debug_outputs(&self) -> Option<(&Image, &Image)> {
        self.res.debug.as_ref().map(|(s, t)| (s, t))
    }

    /// The volume settings the plugin was made for.
    pub fn settings(&self) -> &FogSettings {
        &self.settings
    }

    /// The output size.
    pub fn output_size(&self) -> [u32; 2] {
        self.output_size
    }
}

/// Refuses an output the device cannot hold: wider or taller than maxImageDimension2D,
/// or (with debug outputs) S and T images larger than one allocation or half the
/// largest device-local heap may be. Checked when asked, not at the next record.
fn check_device_limits(device: &Device, [w, h]: [u32; 2], debug_outputs: bool) -> Result<()> {
    let max = device.limits().max_image_dimension2_d;
    if w > max || h > max {
        return Err(FogError::invalid(
            "output_size",
            format!("{w}x{h}: the device's maxImageDimension2D is {max}"),
        ));
    }
    if debug_outputs {
        let instance = device.instance().raw();
        let mut m3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut m3);
        // SAFETY: valid physical device; the chained struct outlives the call.
        unsafe { instance.get_physical_device_properties2(device.physical(), &mut props) };
        let per_allocation = m3.max_memory_allocation_size;
        // SAFETY: valid physical device.
        let memory = unsafe { instance.get_physical_device_memory_properties(device.physical()) };
        let heap = memory.memory_heaps[..memory.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0);
        let image = w as u64 * h as u64 * 16;
        if image > per_allocation || 2 * image > heap / 2 {
            return Err(FogError::invalid(
                "output_size",
                format!(
                    "{w}x{h} with debug outputs: S and T are {} MiB each; the device allows {} MiB an \
                     allocation and has a {} MiB device-local heap (at most half of it for them)",
                    image >> 20,
                    per_allocation >> 20,
                    heap >> 20
                ),
            ));
        }
    }
    Ok(())
}
