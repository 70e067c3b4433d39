//! The fog plugin: what an engine creates, resizes and calls each frame.
//!
//! Lifetime rules an engine relies on: nothing here submits to a queue or waits (layout
//! transitions of the plugin's own images are recorded into the first frame's command
//! buffer); per-frame descriptor sets live in a ring of `frames_in_flight` slots and are
//! freed when their slot comes round again, so the host may hand different images every
//! frame; anything `resize` replaces is kept until no frame in flight can use it.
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

use crate::plan::FramePlan;
use crate::{FogError, FogMemory, FogSettings, Pass, Result};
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

/// How to create a [`FogPlugin`].
pub struct FogPluginDesc<'a> {
    /// The device (Brume's own, or the engine's wrapped by `Device::from_raw`).
    pub device: &'a Arc<Device>,
    /// Volume settings (the resolution is fixed for the plugin's lifetime).
    pub settings: &'a FogSettings,
    /// Output size in pixels ([`FogPlugin::resize`] changes it).
    pub output_size: [u32; 2],
    /// How many frames the host keeps in flight (1 to 8): frame k is recorded only after
    /// the GPU finished frame k − `frames_in_flight`.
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
    /// Per frame slot, the descriptor sets its last frame used.
    ring: Vec<Vec<DescriptorSet>>,
    frame: u64,
    /// The plan of the last recorded frame.
    last_plan: Option<FramePlan>,
    /// Record every pass and path whatever the scene needs (tests, comparisons).
    full_plan: bool,
    /// Whether the device can store to a format, asked once per format.
    storable: std::sync::Mutex<HashMap<vk::Format, bool>>,
    /// The per-pixel ray march instead of the froxel passes (`brume report`'s peer).
    ray_march: Option<RayMarchSettings>,
    /// Test hook: the next temporal frame stores NaN into half its history texels.
    poison_history: bool,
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
        Ok(FogPlugin {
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
            ring: (0..desc.frames_in_flight).map(|_| Vec::new()).collect(),
            frame: 0,
            last_plan: None,
            full_plan: false,
            storable: std::sync::Mutex::new(HashMap::new()),
            ray_march: None,
            poison_history: false,
        })
    }

    /// Changes the output size: only the debug S and T images depend on it (the volumes
    /// and pipelines do not). Records and waits for nothing; the old images are freed once
    /// no frame in flight can use them.
    pub fn resize(&mut self, output_size: [u32; 2]) -> Result<()> {
        crate::check_output_size(output_size)?;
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
                self.res.retired.push(Retired { frame: self.frame, images: vec![s, t], buffers: Vec::new() });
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
    /// (they are otherwise built on the first frame that needs them): a host that makes a
    /// plugin again (live shader reload) learns of a failure before it drops the old one.
    pub fn prepare_variant(&mut self, variant: u32) -> Result<()> {
        self.pipelines.prepare_variant(variant)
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

    /// Test hook for the stability suite: the next frame with temporal reprojection stores
    /// NaN into every other texel of the history it writes, as corrupted memory would, so
    /// a test can check that the frames after it stay finite and converge
    /// (fog_temporal.cs drops non-finite history). Not for engines.
    #[doc(hidden)]
    pub fn poison_next_history(&mut self) {
        self.poison_history = true;
    }

    /// What the plugin holds in device memory now, by what it is for (docs/memory.md).
    pub fn device_memory(&self) -> FogMemory {
        self.res.memory(self.ring.iter().map(|r| r.len() as u64).sum())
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
            None => ((self.frame + self.res.slots.len() as u64 - 1) % self.res.slots.len() as u64) as usize,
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
