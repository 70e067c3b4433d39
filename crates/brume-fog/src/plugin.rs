//! The fog plugin: its resources, pipelines and the frame it records.
//!
//! Lifetime rules an engine relies on: nothing here submits to a queue or waits (layout
//! transitions of the plugin's own images are recorded into the first frame's command
//! buffer); per-frame descriptor sets live in a ring of `frames_in_flight` slots and are
//! freed when their slot comes round again, so the host may hand different images every
//! frame; anything `resize` replaces is kept until no frame in flight can use it.
use crate::constants::FLAG_DEBUG_OUTPUTS;
use crate::media::GpuVolume;
use crate::plan::{FramePlan, PlanInputs, V_APPLY_FOG};
use crate::{
    Executor, FogConstants, FogError, FogMemory, FogScene, FogSettings, FrameInputs, FrameShadows, GpuLight,
    LightChanges, LightShadows, Result, ShadowCascades, MAX_LIGHT_SHADOW_FACES,
};
use brume_vk::{
    barrier, vk, Binding, BindingKind as K, Buffer, BufferDesc, ComputePipeline, ComputePipelineDesc,
    DescriptorSet, Device, Image, ImageDesc, MemoryLocation, Resource, Sampler, SamplerDesc,
};
use std::collections::HashMap;
use std::sync::Arc;

/// Most slots in `FogScene::lights` (the light buffer, 64 bytes a slot, is 1 MiB).
pub const MAX_LIGHTS: usize = 16384;

/// Slots per vkCmdUpdateBuffer, which takes at most 64 KiB.
const LIGHTS_PER_UPDATE: usize = 65536 / std::mem::size_of::<GpuLight>();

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

/// Binding 0 of every fog pass: the frame constants, read as a storage buffer
/// (FOG_CONSTANTS_STORAGE in fog_common.hlsli says why: lavapipe's uniform folding leaks).
const CONSTANTS: Binding = Binding::new(0, K::StorageBuffer);
const DOWNSAMPLE: &[Binding] =
    &[CONSTANTS, Binding::new(1, K::SampledImage), Binding::new(2, K::StorageImage)];
const BLUR: &[Binding] = DOWNSAMPLE;
const INJECT: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::StorageBuffer),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::Sampler),
    Binding::new(4, K::StorageImage),
    Binding::new(5, K::StorageImage),
    Binding::new(6, K::StorageBuffer),
    Binding::new(7, K::SampledImage),
    Binding::new(8, K::SampledImage),
    Binding::new(9, K::StorageBuffer),
    Binding::new(10, K::StorageBuffer),
    Binding::new(11, K::SampledImage),
    Binding::new(17, K::StorageBuffer),
    Binding::new(18, K::StorageBuffer),
    Binding::new(19, K::SampledImage),
    Binding::new(20, K::SampledImage),
];
const EXTINCTION: &[Binding] = &[
    CONSTANTS,
    Binding::new(17, K::StorageBuffer),
    Binding::new(18, K::StorageBuffer),
    Binding::new(21, K::StorageImage),
    Binding::new(22, K::StorageImage),
];
const TILES: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::SampledImage),
    Binding::new(2, K::StorageImage),
    Binding::new(3, K::StorageImage),
];
const BINS: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::StorageBuffer),
    Binding::new(2, K::StorageBuffer),
    Binding::new(3, K::StorageBuffer),
];
/// Froxels per cluster along x, y, z and lights per cluster (fog_common.hlsli BIN_SIZE,
/// BIN_CAPACITY).
const BIN_SIZE: [u32; 3] = [8, 8, 4];
const BIN_CAPACITY: u64 = 128;
const SCATTER: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::SampledImage),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::StorageImage),
    Binding::new(4, K::StorageImage),
];
const TEMPORAL: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::StorageImage),
    Binding::new(2, K::StorageImage),
    Binding::new(3, K::SampledImage),
    Binding::new(4, K::SampledImage),
    Binding::new(5, K::Sampler),
    Binding::new(6, K::StorageImage),
    Binding::new(7, K::StorageImage),
];
const APPLY: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::SampledImage),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::Sampler),
    Binding::new(4, K::SampledImage),
    Binding::new(5, K::SampledImage),
    Binding::new(6, K::StorageImage),
    Binding::new(7, K::StorageImage),
    Binding::new(8, K::StorageImage),
];

fn pipeline(
    device: &Arc<Device>,
    shader: &'static str,
    bindings: &[Binding],
    push: u32,
    any_storage_format: bool,
) -> Result<ComputePipeline> {
    variant_pipeline(device, shader, bindings, push, any_storage_format, None)
}

/// A pipeline with the frame plan's variant as specialization constant 0 (`VARIANT`).
fn variant_pipeline(
    device: &Arc<Device>,
    shader: &'static str,
    bindings: &[Binding],
    push: u32,
    any_storage_format: bool,
    variant: Option<u32>,
) -> Result<ComputePipeline> {
    let mut spirv = brume_shaders::spirv(shader).ok_or(FogError::MissingShader(shader))?;
    if any_storage_format {
        spirv = brume_vk::spirv::storage_images_without_format(&spirv)?;
    }
    Ok(ComputePipeline::new(
        device,
        &ComputePipelineDesc {
            name: shader,
            spirv: &spirv,
            bindings,
            push_constant_bytes: push,
            specialization: &variant.map(|v| vec![(0, v)]).unwrap_or_default(),
        },
    )?)
}

struct Pipelines {
    tiles: ComputePipeline,
    bins: ComputePipeline,
    downsample: ComputePipeline,
    blur: ComputePipeline,
    scatter: ComputePipeline,
    temporal: ComputePipeline,
    extinction: ComputePipeline,
    /// density + lighting and apply, one per variant key, built on first use.
    inject: HashMap<u32, ComputePipeline>,
    apply: HashMap<u32, ComputePipeline>,
}

impl Pipelines {
    /// Builds the (inject, apply) pipelines of `variant` if they are not cached yet.
    fn variant(&mut self, device: &Arc<Device>, variant: u32) -> Result<()> {
        let (ki, ka) = (variant & !V_APPLY_FOG, variant & V_APPLY_FOG);
        if let std::collections::hash_map::Entry::Vacant(e) = self.inject.entry(ki) {
            e.insert(variant_pipeline(device, "fog_inject.cs", INJECT, 0, false, Some(ki))?);
        }
        if let std::collections::hash_map::Entry::Vacant(e) = self.apply.entry(ka) {
            e.insert(variant_pipeline(device, "fog_apply.cs", APPLY, 0, true, Some(ka))?);
        }
        Ok(())
    }
}

/// The froxel volumes only the compute phase touches.
struct Volumes {
    source: Image,
    extinction: Image,
}

/// The heterogeneous medium's GPU state (noise needs none: it is constants).
struct Media {
    /// This frame's fog volumes (`GpuVolume`), visible ones first.
    volumes: Buffer,
    /// Every uploaded volume's density texels, one after another.
    texels: Buffer,
    /// f32s `texels` holds.
    texel_capacity: usize,
    /// The textures in `texels`, in upload order: held, so that an `Arc` the host drops
    /// cannot come back at the same address with other texels.
    textures: Vec<Arc<brume_data::DensityTexture>>,
    /// Whether a recorded frame holds `textures`' upload (false until a record succeeds).
    textures_current: bool,
    /// The extinction volume: (extra σt, its optical depth toward the sun).
    grid: (Image, Image),
    /// Scratch: this frame's packed volumes and texels to upload.
    volume_bytes: Vec<u8>,
    texel_bytes: Vec<u8>,
}

/// What one frame in flight owns: its constants, its scatter volume (q, tau: what apply
/// and the host's transparents read) and the fixed descriptor sets that bind them.
struct FrameSlot {
    constants: Buffer,
    q: Image,
    tau: Image,
    scatter_set: DescriptorSet,
    bins_set: DescriptorSet,
    /// The ESM blur's (x, y) sets.
    blur: Option<(DescriptorSet, DescriptorSet)>,
}

/// Temporal reprojection's state: two (J, σt) volume pairs read and written in turn.
struct History {
    volumes: [(Image, Image); 2],
    /// The pair the next frame reads.
    read: usize,
    /// Frames accumulated in it (0: none yet, or reset).
    frames: u32,
    /// The camera rows of the frame that wrote it.
    camera: [[f32; 4]; 4],
    /// Still in UNDEFINED.
    uninitialised: bool,
}

/// A compute phase recorded and waiting for its apply.
struct Pending {
    slot: usize,
    plan: FramePlan,
    sets: FrameSets,
    use_esm: bool,
    /// The temporal history to flip once the apply is recorded: this frame's camera rows.
    advance_history: Option<[[f32; 4]; 4]>,
}

/// The ESM atlas pair.
struct Esm {
    a: Image,
    b: Image,
    desc: SunAtlasDesc,
}

/// Something replaced by `resize`, kept until no frame in flight can use it.
struct Retired {
    frame: u64,
    _images: Vec<Image>,
    _buffers: Vec<Buffer>,
}

/// The fog plugin. Create it from the host's device, then call [`FogPlugin::record`]
/// every frame with that frame's [`FrameInputs`].
pub struct FogPlugin {
    device: Arc<Device>,
    settings: FogSettings,
    output_size: [u32; 2],
    frames_in_flight: u32,
    pipelines: Pipelines,
    /// Per frame in flight: the constants and the scatter volume, so a frame's compute
    /// phase (async compute) can run while the previous frame's apply reads its own.
    slots: Vec<FrameSlot>,
    /// The compute phase recorded by `record_compute`, waiting for `record_apply`.
    pending: Option<Pending>,
    /// Temporal reprojection's history, made on the first frame that asks for it.
    history: Option<History>,
    /// The light table, slot for slot as `FogScene::lights` (see [`crate::LightChanges`]).
    lights: Buffer,
    /// Whether `lights` holds every slot of the last recorded frame (false before the
    /// first frame and after a failed `record`: the next one uploads them all).
    lights_current: bool,
    /// The shadow faces the uploaded slots were packed with.
    light_faces_packed: Vec<Option<u32>>,
    /// Scratch for this frame's packed slots and the (first slot, slots) of each upload.
    light_bytes: Vec<u8>,
    light_uploads: Vec<(usize, usize)>,
    light_faces: Buffer,
    sampler: Sampler,
    volumes: Volumes,
    media: Media,
    esm: Option<Esm>,
    /// Per-cluster light lists: (counts, indices).
    bins: (Buffer, Buffer),
    /// Early out: each column's farthest opaque depth, then its 3x3 maximum.
    tile_depth: (Image, Image),
    /// (S, T) when asked for.
    debug: Option<(Image, Image)>,
    /// 1×1 stand-in bound where an optional image is absent.
    stand_in: Image,
    /// Plugin images not yet moved out of UNDEFINED (done in the next recorded frame):
    /// all of them before the first frame, the debug S/T after a resize.
    uninitialised: bool,
    debug_uninitialised: bool,
    /// Per frame slot, the descriptor sets its last frame used.
    ring: Vec<Vec<DescriptorSet>>,
    frame: u64,
    retired: Vec<Retired>,
    /// The plan of the last recorded frame.
    last_plan: Option<FramePlan>,
    /// Record every pass and path whatever the scene needs (tests, comparisons).
    full_plan: bool,
    /// Whether the device can store to a format, asked once per format.
    storable: std::sync::Mutex<HashMap<vk::Format, bool>>,
    /// The per-pixel ray march instead of the froxel passes (`brume report`'s peer).
    ray_march: Option<(RayMarchSettings, ComputePipeline)>,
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

const MARCH: &[Binding] = &[
    CONSTANTS,
    Binding::new(1, K::StorageBuffer),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::Sampler),
    Binding::new(6, K::StorageBuffer),
    Binding::new(7, K::SampledImage),
    Binding::new(8, K::SampledImage),
    Binding::new(12, K::SampledImage),
    Binding::new(13, K::SampledImage),
    Binding::new(14, K::StorageImage),
    Binding::new(15, K::StorageImage),
    Binding::new(16, K::StorageImage),
    Binding::new(17, K::StorageBuffer),
    Binding::new(18, K::StorageBuffer),
    Binding::new(19, K::SampledImage),
    Binding::new(20, K::SampledImage),
];

fn storage_image(device: &Arc<Device>, name: &str, extent: [u32; 3], format: vk::Format) -> Result<Image> {
    let usage =
        vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    Ok(Image::new(device, &ImageDesc { name, extent, is_3d: false, format, usage })?)
}

/// A froxel volume: always a 3D image, even with one slice.
fn volume(device: &Arc<Device>, name: &str, extent: [u32; 3]) -> Result<Image> {
    let usage =
        vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    Ok(Image::new(device, &ImageDesc::d3(name, extent, F32X4, usage))?)
}

/// Light clusters of a volume of `resolution` froxels.
fn cluster_count(resolution: [u32; 3]) -> u32 {
    resolution.iter().zip(BIN_SIZE).map(|(&n, b)| n.div_ceil(b)).product()
}

fn check_sun_atlas(a: &SunAtlasDesc) -> Result<()> {
    let ([aw, ah], tiles) = (a.size, a.tiles);
    // Even tile sizes: a 2x2 downsample block must never straddle two cascades.
    if !(1..=4).contains(&tiles)
        || aw < 2 * tiles
        || ah < 2
        || !aw.is_multiple_of(tiles)
        || !(aw / tiles).is_multiple_of(2)
        || !ah.is_multiple_of(2)
    {
        return Err(FogError::invalid(
            "sun_atlas",
            format!("{aw}x{ah} does not hold {tiles} tiles of even size (1 to 4 tiles)"),
        ));
    }
    Ok(())
}

const F32X4: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
const GENERAL: vk::ImageLayout = vk::ImageLayout::GENERAL;

impl FogPlugin {
    /// Creates pipelines and volumes. Records and submits nothing.
    pub fn new(desc: &FogPluginDesc) -> Result<FogPlugin> {
        desc.settings.validate()?;
        crate::check_output_size(desc.output_size)?;
        if !(1..=8).contains(&desc.frames_in_flight) {
            return Err(FogError::invalid(
                "frames_in_flight",
                format!("{} is not in 1..=8", desc.frames_in_flight),
            ));
        }
        if let Some(a) = &desc.sun_atlas {
            check_sun_atlas(a)?;
        }
        let device = desc.device;
        let pipelines = Pipelines {
            tiles: pipeline(device, "fog_depth_tiles.cs", TILES, 16, false)?,
            bins: pipeline(device, "fog_light_bins.cs", BINS, 0, false)?,
            downsample: pipeline(device, "fog_shadow_downsample.cs", DOWNSAMPLE, 0, false)?,
            blur: pipeline(device, "fog_shadow_blur.cs", BLUR, 16, false)?,
            scatter: pipeline(device, "fog_scatter.cs", SCATTER, 0, false)?,
            temporal: pipeline(device, "fog_temporal.cs", TEMPORAL, 0, false)?,
            extinction: pipeline(device, "fog_extinction.cs", EXTINCTION, 0, false)?,
            inject: HashMap::new(),
            apply: HashMap::new(),
        };
        let storage = |name, size: usize| {
            Buffer::new(
                device,
                &BufferDesc {
                    name,
                    size: size as u64,
                    usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                    location: MemoryLocation::GpuOnly,
                },
            )
        };
        let lights = storage("fog lights", MAX_LIGHTS * std::mem::size_of::<GpuLight>())?;
        let light_faces = storage("fog light shadow faces", MAX_LIGHT_SHADOW_FACES * 80)?;
        let sampler = Sampler::new(
            device,
            &SamplerDesc {
                name: "fog linear clamp",
                linear: true,
                address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            },
        )?;
        let r = desc.settings.resolution;
        let volumes = Volumes {
            source: volume(device, "fog source J", r)?,
            extinction: volume(device, "fog extinction", r)?,
        };
        let media = Media {
            volumes: storage("fog volumes", brume_data::MAX_FOG_VOLUMES * std::mem::size_of::<GpuVolume>())?,
            texels: storage("fog density texels", 16)?,
            texel_capacity: 4,
            textures: Vec::new(),
            textures_current: false,
            grid: (
                volume(device, "fog extinction volume sigma_t", desc.settings.extinction_volume)?,
                volume(device, "fog extinction volume sun depth", desc.settings.extinction_volume)?,
            ),
            volume_bytes: Vec::new(),
            texel_bytes: Vec::new(),
        };
        let esm = match desc.sun_atlas {
            Some(a) => {
                let extent = [a.size[0] / 2, a.size[1] / 2, 1];
                let ea = storage_image(device, "fog ESM atlas", extent, vk::Format::R32_SFLOAT)?;
                let eb = storage_image(device, "fog ESM blur temp", extent, vk::Format::R32_SFLOAT)?;
                Some(Esm { a: ea, b: eb, desc: a })
            }
            None => None,
        };
        let clusters = cluster_count(r) as u64;
        let bin_counts = storage("fog light bin counts", (clusters * 4) as usize)?;
        let bin_lights = storage("fog light bins", (clusters * BIN_CAPACITY * 4) as usize)?;
        let mut slots = Vec::new();
        for i in 0..desc.frames_in_flight {
            let constants = FogConstants::create_buffer(device, &format!("fog constants {i}"))?;
            let q = volume(device, &format!("fog scatter q {i}"), r)?;
            let tau = volume(device, &format!("fog scatter tau {i}"), r)?;
            let bins_set = pipelines.bins.descriptor_set(&[
                (0, Resource::Buffer(&constants)),
                (1, Resource::Buffer(&lights)),
                (2, Resource::Buffer(&bin_counts)),
                (3, Resource::Buffer(&bin_lights)),
            ])?;
            let scatter_set = pipelines.scatter.descriptor_set(&[
                (0, Resource::Buffer(&constants)),
                (1, Resource::Image(&volumes.source, GENERAL)),
                (2, Resource::Image(&volumes.extinction, GENERAL)),
                (3, Resource::Image(&q, GENERAL)),
                (4, Resource::Image(&tau, GENERAL)),
            ])?;
            let blur = match &esm {
                Some(e) => Some((
                    pipelines.blur.descriptor_set(&[
                        (0, Resource::Buffer(&constants)),
                        (1, Resource::Image(&e.a, GENERAL)),
                        (2, Resource::Image(&e.b, GENERAL)),
                    ])?,
                    pipelines.blur.descriptor_set(&[
                        (0, Resource::Buffer(&constants)),
                        (1, Resource::Image(&e.b, GENERAL)),
                        (2, Resource::Image(&e.a, GENERAL)),
                    ])?,
                )),
                None => None,
            };
            slots.push(FrameSlot { constants, q, tau, scatter_set, bins_set, blur });
        }
        let tile_depth = (
            storage_image(device, "fog column depth", [r[0], r[1], 1], vk::Format::R32_SFLOAT)?,
            storage_image(device, "fog tile depth", [r[0], r[1], 1], vk::Format::R32_SFLOAT)?,
        );
        let debug =
            if desc.debug_outputs { Some(Self::debug_images(device, desc.output_size)?) } else { None };
        let stand_in = storage_image(device, "fog stand-in", [1, 1, 1], vk::Format::R32_SFLOAT)?;
        Ok(FogPlugin {
            device: device.clone(),
            settings: desc.settings.clone(),
            output_size: desc.output_size,
            frames_in_flight: desc.frames_in_flight,
            pipelines,
            slots,
            pending: None,
            history: None,
            lights,
            lights_current: false,
            light_faces_packed: Vec::new(),
            light_bytes: Vec::new(),
            light_uploads: Vec::new(),
            light_faces,
            sampler,
            volumes,
            media,
            esm,
            bins: (bin_counts, bin_lights),
            tile_depth,
            debug,
            stand_in,
            uninitialised: true,
            debug_uninitialised: true,
            ring: (0..desc.frames_in_flight).map(|_| Vec::new()).collect(),
            frame: 0,
            retired: Vec::new(),
            last_plan: None,
            full_plan: false,
            storable: std::sync::Mutex::new(HashMap::new()),
            ray_march: None,
        })
    }

    fn debug_images(device: &Arc<Device>, [w, h]: [u32; 2]) -> Result<(Image, Image)> {
        Ok((
            storage_image(device, "fog inscatter S", [w, h, 1], F32X4)?,
            storage_image(device, "fog transmittance T", [w, h, 1], F32X4)?,
        ))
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
        if self.debug.is_some() {
            let new = Self::debug_images(&self.device, output_size)?;
            if let Some((s, t)) = self.debug.replace(new) {
                self.retired.push(Retired { frame: self.frame, _images: vec![s, t], _buffers: Vec::new() });
            }
            self.debug_uninitialised = true;
        }
        self.output_size = output_size;
        Ok(())
    }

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
        inputs.check(self.output_size, |f| self.storable(f))?;
        if self.ray_march.is_none() && !self.pipelines.apply.contains_key(&(p.plan.variant & V_APPLY_FOG)) {
            return Err(FogError::invalid("variant", "pipelines not built"));
        }
        let march_set = match &self.ray_march {
            Some((_, pipeline)) => Some(self.march_set(pipeline, inputs, p.use_esm, p.slot)?),
            None => None,
        };
        let Some(p) = self.pending.take() else {
            return Err(FogError::invalid("record_apply", "no compute phase was recorded for this frame"));
        };
        let recorded = self.record_apply_passes(exec, inputs, &p, march_set.as_ref());
        let Pending { slot, plan, sets, advance_history, .. } = p;
        self.ring[slot].extend([sets.inject, sets.apply, sets.tiles]);
        self.ring[slot].extend(sets.downsample);
        self.ring[slot].extend(march_set);
        recorded?;
        self.uninitialised = false;
        self.debug_uninitialised = false;
        self.lights_current = true;
        self.media.textures_current = true;
        if let (Some(camera), Some(h)) = (advance_history, self.history.as_mut()) {
            h.read = 1 - h.read;
            h.frames = h.frames.saturating_add(1);
            h.camera = camera;
            h.uninitialised = false;
        }
        self.frame += 1;
        self.last_plan = Some(plan);
        Ok(())
    }

    /// The apply's barriers and dispatch (or the ray march's).
    fn record_apply_passes(
        &self,
        exec: &mut Executor,
        inputs: &FrameInputs,
        p: &Pending,
        march_set: Option<&DescriptorSet>,
    ) -> Result<()> {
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
        let groups = |n: u32, g: u32| n.div_ceil(g);
        let [w, h] = self.output_size;
        match (&self.ray_march, march_set) {
            (Some((m, pipeline)), Some(set)) => {
                let push: Vec<u8> =
                    [m.steps, m.jitter as u32, 0, 0].iter().flat_map(|v| v.to_le_bytes()).collect();
                exec.pass("ray_march").compute(pipeline, set).push(&push).dispatch([
                    groups(w, 8),
                    groups(h, 8),
                    1,
                ])?;
            }
            _ => {
                let Some(apply) = self.pipelines.apply.get(&(p.plan.variant & V_APPLY_FOG)) else {
                    return Err(FogError::invalid("variant", "pipelines not built"));
                };
                exec.pass("apply").compute(apply, &p.sets.apply).dispatch([groups(w, 8), groups(h, 8), 1])?;
            }
        }
        let next = inputs.target.next_use;
        barrier::memory(
            &device,
            exec.cmd(),
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            (next.0 | vk::PipelineStageFlags2::COPY, next.1 | vk::AccessFlags2::TRANSFER_READ),
        );
        Ok(())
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
        scene.validate()?;
        if scene.settings.extinction_volume != self.settings.extinction_volume {
            return Err(FogError::invalid(
                "settings.extinction_volume",
                "differs from the plugin's; create a new plugin",
            ));
        }
        if scene.settings.resolution != self.settings.resolution {
            return Err(FogError::invalid(
                "settings.resolution",
                "differs from the plugin's; create a new plugin",
            ));
        }
        inputs.check(self.output_size, |f| self.storable(f))?;
        let shadows = inputs.shadows;
        self.check_shadows(scene, inputs)?;
        if scene.lights.len() > MAX_LIGHTS {
            return Err(FogError::invalid(
                "lights",
                format!("{} light slots, at most {MAX_LIGHTS}", scene.lights.len()),
            ));
        }
        let light_slots = scene.lights.len();
        self.pack_light_changes(scene, &shadows.lights, inputs.light_changes);
        let cascades = &shadows.cascades;
        // A shadow-casting sun over a scene with nothing to cast shadows has no cascades:
        // it is simply unshadowed.
        let use_shadows = inputs.sun_atlas.is_some()
            && !cascades.cascades.is_empty()
            && scene.sun.as_ref().map(|s| s.shadows).unwrap_or(false);
        let plan = if self.full_plan {
            FramePlan::full(&scene.settings)
        } else {
            let faces = !shadows.lights.faces.is_empty() && inputs.light_atlas.is_some();
            FramePlan::for_scene(
                scene,
                &scene.settings,
                &PlanInputs { sun_cascades: use_shadows, light_shadow_faces: faces },
            )
        };
        let plan = match &self.ray_march {
            // The march reads the same constants, lights and shadow maps (the ESM passes
            // too, for an ESM sun) and replaces everything else.
            Some(_) => {
                let mut p = FramePlan::full(&scene.settings);
                p.passes.retain(|q| {
                    [
                        "fog_constants",
                        "shadow_downsample",
                        "shadow_blur_x",
                        "shadow_blur_y",
                        "extinction_volume",
                    ]
                    .contains(q)
                });
                p.passes.push("ray_march");
                p
            }
            None => plan,
        };
        let mut plan = plan;
        if async_phase && plan.passes.contains(&"depth_tiles") {
            // The compute phase starts before the host's depth of this frame exists.
            plan.passes.retain(|p| *p != "depth_tiles");
            plan.variant &= !crate::plan::V_EARLY_OUT;
            plan.omitted.push(crate::Omission {
                what: "early_out",
                why: "async compute: this frame's depth is not ready when the compute phase starts".into(),
            });
        }
        let runs = |pass: &str| plan.passes.contains(&pass);
        let use_esm = use_shadows && runs("shadow_downsample");
        let no_cascades = ShadowCascades::default();
        let esm_size = self.esm.as_ref().map(|e| [e.a.extent()[0], e.a.extent()[1]]).unwrap_or([1, 1]);
        let mut constants = FogConstants::new(
            scene,
            self.output_size,
            if use_shadows { cascades } else { &no_cascades },
            esm_size,
            light_slots as u32,
        );
        if self.debug.is_some() {
            constants.set_flag(FLAG_DEBUG_OUTPUTS);
        }
        let (visible_volumes, all_volumes, grid) = self.prepare_media(scene, &plan)?;
        constants.set_media(visible_volumes, all_volumes, grid.as_ref());
        let temporal = runs("temporal");
        if temporal {
            if self.history.is_none() {
                let r = self.settings.resolution;
                let pair = |i: usize| -> Result<(Image, Image)> {
                    Ok((
                        volume(&self.device, &format!("fog history J {i}"), r)?,
                        volume(&self.device, &format!("fog history sigma_t {i}"), r)?,
                    ))
                };
                self.history = Some(History {
                    volumes: [pair(0)?, pair(1)?],
                    read: 0,
                    frames: 0,
                    camera: constants.camera_rows(),
                    uninitialised: true,
                });
            }
            if let Some(h) = &self.history {
                if h.frames == 0 {
                    plan.omitted.push(crate::Omission {
                        what: "reprojection",
                        why: "no valid history yet: this frame starts it".into(),
                    });
                }
                // A running mean while the history is young, then the set weight.
                let n = h.frames as f32;
                let weight = scene.settings.temporal.unwrap_or(0.0).min(n / (n + 1.0));
                // Stratified, moving nodes only while the view holds still: in motion the
                // history is trusted less (the shader scales its weight down by the cells it
                // moved), and one frame of Gauss nodes is the better estimate to blend in.
                let still = h.camera == constants.camera_rows();
                constants.set_temporal(weight, still.then(|| halton(self.frame)), &h.camera);
            }
        } else if let Some(h) = &mut self.history {
            h.frames = 0; // off: the next frame that turns it on starts afresh
        }
        let faces: Vec<u8> = shadows
            .lights
            .faces
            .iter()
            .flat_map(|f| f.packed())
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();

        // This frame's slot: its sets from frames_in_flight frames ago are done with.
        let slot = (self.frame % self.frames_in_flight as u64) as usize;
        self.ring[slot].clear();
        let done = self.frame.saturating_sub(self.frames_in_flight as u64);
        self.retired.retain(|r| r.frame > done);
        self.pipelines.variant(&self.device, plan.variant)?;
        let sets = self.frame_sets(inputs, use_esm, plan.variant, slot)?;

        let device = self.device.clone();
        let (cbuf, lbuf, fbuf) =
            (self.slots[slot].constants.raw(), self.lights.raw(), self.light_faces.raw());
        let (light_bytes, light_uploads) = (&self.light_bytes, &self.light_uploads);
        let (vbuf, tbuf) = (self.media.volumes.raw(), self.media.texels.raw());
        let (volume_bytes, texel_bytes) = (&self.media.volume_bytes, &self.media.texel_bytes);
        let slot_bytes = std::mem::size_of::<GpuLight>();
        let (host_stage, host_access) = if exec.compute_only() {
            // On the compute queue the host's last uses are graphics stages this queue does
            // not have; the semaphore the submission waits on orders them.
            (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE)
        } else {
            inputs.last_uses()
        };
        let later = exec.later_stages();
        // Images still in UNDEFINED: everything before the first frame, the new debug
        // S/T after a resize (the rest keep their contents and layout).
        let mut own_images: Vec<&Image> = Vec::new();
        if self.uninitialised {
            own_images.extend([
                &self.tile_depth.0,
                &self.tile_depth.1,
                &self.volumes.source,
                &self.volumes.extinction,
                &self.stand_in,
                &self.media.grid.0,
                &self.media.grid.1,
            ]);
            own_images.extend(self.slots.iter().flat_map(|s| [&s.q, &s.tau]));
            own_images.extend(self.esm.iter().flat_map(|e| [&e.a, &e.b]));
        }
        if self.uninitialised || self.debug_uninitialised {
            own_images.extend(self.debug.iter().flat_map(|(s, t)| [s, t]));
        }
        if let Some(h) = self.history.as_ref().filter(|h| h.uninitialised) {
            own_images.extend(h.volumes.iter().flat_map(|(j, e)| [j, e]));
        }
        // vkCmdUpdateBuffer runs in the CLEAR stage.
        let fog_work = (
            vk::PipelineStageFlags2::COMPUTE_SHADER
                | vk::PipelineStageFlags2::COPY
                | vk::PipelineStageFlags2::CLEAR,
            vk::AccessFlags2::SHADER_READ
                | vk::AccessFlags2::SHADER_WRITE
                | vk::AccessFlags2::TRANSFER_WRITE
                | vk::AccessFlags2::TRANSFER_READ,
        );
        exec.scoped("fog_constants", |cmd| {
            // Leading barrier: the host's last uses of what it hands in, and the previous
            // frame's fog work (and the host's reads of its debug outputs), before this
            // frame's compute and constant writes.
            barrier::memory(
                &device,
                cmd,
                (host_stage | fog_work.0, host_access | fog_work.1),
                (fog_work.0, fog_work.1 | vk::AccessFlags2::UNIFORM_READ),
            );
            for image in &own_images {
                barrier::image(
                    &device,
                    cmd,
                    image,
                    (vk::ImageLayout::UNDEFINED, GENERAL),
                    fog_work,
                    fog_work,
                );
            }
            // SAFETY: recording; sizes are multiples of 4 and below 64 KiB. Writing in the
            // command stream orders the update after the previous frame's reads.
            unsafe {
                device.raw().cmd_update_buffer(cmd, cbuf, 0, &constants.bytes());
                let mut at = 0;
                for &(first, count) in light_uploads {
                    let bytes = &light_bytes[at..at + count * slot_bytes];
                    device.raw().cmd_update_buffer(cmd, lbuf, (first * slot_bytes) as u64, bytes);
                    at += bytes.len();
                }
                if !faces.is_empty() {
                    device.raw().cmd_update_buffer(cmd, fbuf, 0, &faces);
                }
                if !volume_bytes.is_empty() {
                    device.raw().cmd_update_buffer(cmd, vbuf, 0, volume_bytes);
                }
                for (i, chunk) in texel_bytes.chunks(65536).enumerate() {
                    device.raw().cmd_update_buffer(cmd, tbuf, (i * 65536) as u64, chunk);
                }
            }
            barrier::memory(
                &device,
                cmd,
                (
                    vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::CLEAR,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                // Compute, and (on a graphics queue) the host's transparents reading the constants.
                (later, vk::AccessFlags2::UNIFORM_READ | vk::AccessFlags2::SHADER_STORAGE_READ),
            );
            Ok(())
        })?;
        let groups = |n: u32, g: u32| n.div_ceil(g);
        if let (true, Some(e), Some(down), Some((blur_x, blur_y))) =
            (use_esm, self.esm.as_ref(), sets.downsample.as_ref(), self.slots[slot].blur.as_ref())
        {
            let [ew, eh, _] = e.a.extent();
            let g = [groups(ew, 8), groups(eh, 8), 1];
            let tile_width = ew / e.desc.tiles;
            let blur = |dx: i32, dy: i32| -> Vec<u8> {
                [dx.to_le_bytes(), dy.to_le_bytes(), tile_width.to_le_bytes(), 0u32.to_le_bytes()].concat()
            };
            exec.pass("shadow_downsample").compute(&self.pipelines.downsample, down).dispatch(g)?;
            exec.pass("shadow_blur_x").compute(&self.pipelines.blur, blur_x).push(&blur(1, 0)).dispatch(g)?;
            exec.pass("shadow_blur_y").compute(&self.pipelines.blur, blur_y).push(&blur(0, 1)).dispatch(g)?;
        }
        let mut extra = Vec::new();
        if runs("extinction_volume") {
            self.record_extinction(exec, slot, &mut extra)?;
        }
        if self.ray_march.is_none() {
            self.record_froxels(exec, &plan, &sets, slot, &mut extra)?;
        }
        self.ring[slot].extend(extra);
        let advance_history = (temporal && self.ray_march.is_none()).then(|| constants.camera_rows());
        self.pending = Some(Pending { slot, plan, sets, use_esm, advance_history });
        Ok(())
    }

    /// Builds the density + lighting and apply pipelines of plan variant `variant` now
    /// (they are otherwise built on the first frame that needs them): a host that makes a
    /// plugin again (live shader reload) learns of a failure before it drops the old one.
    pub fn prepare_variant(&mut self, variant: u32) -> Result<()> {
        self.pipelines.variant(&self.device, variant)
    }

    /// Switches to the per-pixel ray march (`Some`) or back to the froxel passes.
    pub fn set_ray_march(&mut self, march: Option<RayMarchSettings>) -> Result<()> {
        self.ray_march = match march {
            None => None,
            Some(m) if !(1..=4096).contains(&m.steps) => {
                return Err(FogError::invalid("ray_march.steps", format!("{} is not in 1..=4096", m.steps)))
            }
            Some(m) => {
                let pipeline = match self.ray_march.take() {
                    Some((_, p)) => p,
                    None => pipeline(&self.device, "fog_raymarch.cs", MARCH, 16, true)?,
                };
                Some((m, pipeline))
            }
        };
        Ok(())
    }

    /// The ray march's descriptor set for this frame's host images.
    fn march_set(
        &self,
        pipeline: &ComputePipeline,
        inputs: &FrameInputs,
        use_esm: bool,
        slot: usize,
    ) -> Result<DescriptorSet> {
        let stand_in = Resource::Image(&self.stand_in, GENERAL);
        let view = |i: &crate::HostImage| Resource::View(i.view, i.layout);
        let esm = match (use_esm, &self.esm) {
            (true, Some(e)) => Resource::Image(&e.a, GENERAL),
            _ => stand_in,
        };
        let (s, t) = match &self.debug {
            Some((s, t)) => (Resource::Image(s, GENERAL), Resource::Image(t, GENERAL)),
            None => (stand_in, stand_in),
        };
        Ok(pipeline.descriptor_set(&[
            (0, Resource::Buffer(&self.slots[slot].constants)),
            (1, Resource::Buffer(&self.lights)),
            (2, esm),
            (3, Resource::Sampler(&self.sampler)),
            (6, Resource::Buffer(&self.light_faces)),
            (7, inputs.light_atlas.as_ref().map(view).unwrap_or(stand_in)),
            (8, inputs.sun_atlas.as_ref().map(view).unwrap_or(stand_in)),
            (12, view(&inputs.depth)),
            (13, view(&inputs.color)),
            (14, view(&inputs.target.image)),
            (15, s),
            (16, t),
            (17, Resource::Buffer(&self.media.volumes)),
            (18, Resource::Buffer(&self.media.texels)),
            (19, Resource::Image(&self.media.grid.0, GENERAL)),
            (20, Resource::Image(&self.media.grid.1, GENERAL)),
        ])?)
    }

    /// The extinction volume pass (noise and fog volumes for the sun and the lights).
    fn record_extinction(
        &self,
        exec: &mut Executor,
        slot: usize,
        sets_out: &mut Vec<DescriptorSet>,
    ) -> Result<()> {
        let groups = |n: u32, g: u32| n.div_ceil(g);
        let g = &self.media.grid;
        let set = self.pipelines.extinction.descriptor_set(&[
            (0, Resource::Buffer(&self.slots[slot].constants)),
            (17, Resource::Buffer(&self.media.volumes)),
            (18, Resource::Buffer(&self.media.texels)),
            (21, Resource::Image(&g.0, GENERAL)),
            (22, Resource::Image(&g.1, GENERAL)),
        ])?;
        let [gx, gy, _] = g.0.extent();
        exec.pass("extinction_volume").compute(&self.pipelines.extinction, &set).dispatch([
            groups(gx, 8),
            groups(gy, 8),
            1,
        ])?;
        sets_out.push(set);
        Ok(())
    }

    /// The froxel passes after the ESM filter: early-out tiles, light bins, density +
    /// lighting, temporal reprojection, scatter. Sets made here go into `sets_out`.
    fn record_froxels(
        &self,
        exec: &mut Executor,
        plan: &FramePlan,
        sets: &FrameSets,
        slot: usize,
        sets_out: &mut Vec<DescriptorSet>,
    ) -> Result<()> {
        let runs = |pass: &str| plan.passes.contains(&pass);
        let groups = |n: u32, g: u32| n.div_ceil(g);
        let [x, y, z] = self.settings.resolution;
        let Some(inject) = self.pipelines.inject.get(&(plan.variant & !V_APPLY_FOG)) else {
            return Err(FogError::invalid("variant", "pipelines not built"));
        };
        if runs("depth_tiles") {
            let g = [groups(x, 8), groups(y, 8), 1];
            let mode = |m: u32| -> Vec<u8> { [m, 0, 0, 0].iter().flat_map(|v| v.to_le_bytes()).collect() };
            exec.pass("depth_tiles")
                .compute(&self.pipelines.tiles, &sets.tiles)
                .push(&mode(0))
                .dispatch(g)?;
            exec.pass("depth_tiles_dilate")
                .compute(&self.pipelines.tiles, &sets.tiles)
                .push(&mode(1))
                .dispatch(g)?;
        }
        if runs("light_bins") {
            let clusters = cluster_count(self.settings.resolution);
            exec.pass("light_bins").compute(&self.pipelines.bins, &self.slots[slot].bins_set).dispatch([
                groups(clusters, 64),
                1,
                1,
            ])?;
        }
        if runs("density_lighting") {
            exec.pass("density_lighting").compute(inject, &sets.inject).dispatch([
                groups(x, 8),
                groups(y, 8),
                z,
            ])?;
        }
        if let (true, Some(h)) = (runs("temporal"), &self.history) {
            let (read, write) = (&h.volumes[h.read], &h.volumes[1 - h.read]);
            let set = self.pipelines.temporal.descriptor_set(&[
                (0, Resource::Buffer(&self.slots[slot].constants)),
                (1, Resource::Image(&self.volumes.source, GENERAL)),
                (2, Resource::Image(&self.volumes.extinction, GENERAL)),
                (3, Resource::Image(&read.0, GENERAL)),
                (4, Resource::Image(&read.1, GENERAL)),
                (5, Resource::Sampler(&self.sampler)),
                (6, Resource::Image(&write.0, GENERAL)),
                (7, Resource::Image(&write.1, GENERAL)),
            ])?;
            exec.pass("temporal").compute(&self.pipelines.temporal, &set).dispatch([
                groups(x, 8),
                groups(y, 8),
                z,
            ])?;
            sets_out.push(set);
        }
        if runs("scatter") {
            exec.pass("scatter")
                .compute(&self.pipelines.scatter, &self.slots[slot].scatter_set)
                .dispatch([groups(x, 8), groups(y, 8), 1])?;
        }
        Ok(())
    }

    /// This frame's fog volumes and density textures, packed for upload into
    /// `media.volume_bytes` and (only when the set of textures changed) `media.texel_bytes`,
    /// and the extinction volume's placement. Returns (volumes in view, volumes uploaded,
    /// the grid if the plan builds it).
    fn prepare_media(
        &mut self,
        scene: &FogScene,
        plan: &FramePlan,
    ) -> Result<(u32, u32, Option<crate::media::ExtinctionGrid>)> {
        use crate::plan::{V_MEDIA_GRID, V_VOLUMES};
        let media = &mut self.media;
        media.volume_bytes.clear();
        media.texel_bytes.clear();
        let need_grid = plan.variant & V_MEDIA_GRID != 0 || plan.full;
        if plan.variant & (V_VOLUMES | V_MEDIA_GRID) == 0 || scene.volumes.is_empty() {
            let grid = need_grid.then(|| crate::media::select(scene, true).1).flatten();
            return Ok((0, 0, grid));
        }
        let (sel, grid) = crate::media::select(scene, need_grid);
        if sel.indices.len() > brume_data::MAX_FOG_VOLUMES {
            return Err(FogError::invalid(
                "volumes",
                format!(
                    "{} fog volumes reach the view (in it or shading it), at most {}",
                    sel.indices.len(),
                    brume_data::MAX_FOG_VOLUMES
                ),
            ));
        }
        // Each distinct texture (by Arc) once; uploaded again only when the list changes.
        let mut textures: Vec<&Arc<brume_data::DensityTexture>> = Vec::new();
        let mut key_first: Vec<u32> = Vec::new();
        let mut firsts = Vec::with_capacity(sel.indices.len());
        let mut total = 0usize;
        for &i in &sel.indices {
            let first = scene.volumes[i].density.as_ref().map(|t| {
                match textures.iter().position(|k| Arc::ptr_eq(k, t)) {
                    Some(pos) => key_first[pos],
                    None => {
                        let first = total as u32;
                        textures.push(t);
                        key_first.push(first);
                        total += t.texels.len();
                        first
                    }
                }
            });
            firsts.push(first);
        }
        if total > brume_data::MAX_DENSITY_TEXELS {
            return Err(FogError::invalid(
                "volumes.density",
                format!("{total} density texels reach the view, at most {}", brume_data::MAX_DENSITY_TEXELS),
            ));
        }
        let same = media.textures_current
            && textures.len() == media.textures.len()
            && textures.iter().zip(&media.textures).all(|(a, b)| Arc::ptr_eq(a, b));
        if !same {
            if total > media.texel_capacity {
                let capacity = total.next_power_of_two();
                let texels = Buffer::new(
                    &self.device,
                    &BufferDesc {
                        name: "fog density texels",
                        size: (capacity * 4) as u64,
                        usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                        location: MemoryLocation::GpuOnly,
                    },
                )?;
                let old = std::mem::replace(&mut media.texels, texels);
                self.retired.push(Retired { frame: self.frame, _images: Vec::new(), _buffers: vec![old] });
                media.texel_capacity = capacity;
            }
            for t in &textures {
                media.texel_bytes.extend(t.texels.iter().flat_map(|v| v.to_le_bytes()));
            }
            media.textures = textures.into_iter().cloned().collect();
            media.textures_current = false;
        }
        let eye = scene.camera.position.as_dvec3();
        for (&i, first) in sel.indices.iter().zip(&firsts) {
            let packed = GpuVolume::pack(&scene.volumes[i], eye, *first);
            media.volume_bytes.extend(packed.data.iter().flatten().flat_map(|f| f.to_le_bytes()));
        }
        Ok((sel.visible as u32, sel.indices.len() as u32, grid))
    }

    /// Packs the light slots this frame uploads into `light_bytes`, split into
    /// `light_uploads` of at most 64 KiB: all of them unless the host named the changed
    /// ranges and the buffer holds every other slot (same shadow faces, last record good).
    fn pack_light_changes(&mut self, scene: &FogScene, shadows: &LightShadows, changes: LightChanges) {
        let n = scene.lights.len();
        let faces_moved = self.light_faces_packed != shadows.first_face;
        if faces_moved {
            self.light_faces_packed.clone_from(&shadows.first_face);
        }
        let all = 0..n as u32;
        let everything = std::slice::from_ref(&all);
        let ranges = match changes {
            LightChanges::Ranges(r) if self.lights_current && !faces_moved => r,
            _ => everything,
        };
        // Until this frame is recorded, the buffer may miss what it uploads.
        self.lights_current = false;
        self.light_bytes.clear();
        self.light_uploads.clear();
        for r in ranges {
            let (mut first, end) = ((r.start as usize).min(n), (r.end as usize).min(n));
            while first < end {
                let count = (end - first).min(LIGHTS_PER_UPDATE);
                GpuLight::pack_slots(&scene.lights, shadows, first..first + count, &mut self.light_bytes);
                self.light_uploads.push((first, count));
                first += count;
            }
        }
    }

    /// Drops the temporal history (a camera cut, a teleport): the next frame starts a new
    /// one instead of blending with what is no longer there.
    pub fn reset_history(&mut self) {
        if let Some(h) = &mut self.history {
            h.frames = 0;
        }
    }

    /// What the plugin holds in device memory now, by what it is for (docs/memory.md).
    pub fn device_memory(&self) -> FogMemory {
        let images = |list: &[&Image]| list.iter().map(|i| i.memory_bytes()).sum::<u64>();
        let buffers = |list: &[&Buffer]| list.iter().map(|b| b.memory_bytes()).sum::<u64>();
        let esm = self.esm.as_ref().map_or(0, |e| images(&[&e.a, &e.b]));
        FogMemory {
            volumes: images(&[
                &self.volumes.source,
                &self.volumes.extinction,
                &self.tile_depth.0,
                &self.tile_depth.1,
                &self.media.grid.0,
                &self.media.grid.1,
                &self.stand_in,
            ]) + esm,
            history: self
                .history
                .as_ref()
                .map_or(0, |h| h.volumes.iter().map(|(j, sigma)| images(&[j, sigma])).sum()),
            per_frame: self.slots.iter().map(|s| buffers(&[&s.constants]) + images(&[&s.q, &s.tau])).sum(),
            buffers: buffers(&[
                &self.lights,
                &self.light_faces,
                &self.bins.0,
                &self.bins.1,
                &self.media.volumes,
                &self.media.texels,
            ]),
            debug: self.debug.as_ref().map_or(0, |(s, t)| images(&[s, t])),
            retired: self
                .retired
                .iter()
                .map(|r| {
                    r._images.iter().map(Image::memory_bytes).sum::<u64>()
                        + r._buffers.iter().map(Buffer::memory_bytes).sum::<u64>()
                })
                .sum(),
            descriptor_sets: self.ring.iter().map(|r| r.len() as u64).sum::<u64>()
                + self.slots.iter().map(|s| 2 + 2 * s.blur.is_some() as u64).sum::<u64>(),
        }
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

    /// The descriptor sets that bind this frame's host images.
    fn frame_sets(
        &self,
        inputs: &FrameInputs,
        use_esm: bool,
        variant: u32,
        slot: usize,
    ) -> Result<FrameSets> {
        let constants = &self.slots[slot].constants;
        let inject_pipeline = self.pipelines.inject.get(&(variant & !V_APPLY_FOG));
        let apply_pipeline = self.pipelines.apply.get(&(variant & V_APPLY_FOG));
        let (Some(inject_pipeline), Some(apply_pipeline)) = (inject_pipeline, apply_pipeline) else {
            return Err(FogError::invalid("variant", "pipelines not built"));
        };
        let stand_in = Resource::Image(&self.stand_in, GENERAL);
        let view = |i: &crate::HostImage| Resource::View(i.view, i.layout);
        let sun_raw = inputs.sun_atlas.as_ref().map(view).unwrap_or(stand_in);
        let light_atlas = inputs.light_atlas.as_ref().map(view).unwrap_or(stand_in);
        let esm = self.esm.as_ref().map(|e| Resource::Image(&e.a, GENERAL)).unwrap_or(stand_in);
        let downsample = match (use_esm, self.esm.as_ref()) {
            (true, Some(e)) => Some(self.pipelines.downsample.descriptor_set(&[
                (0, Resource::Buffer(constants)),
                (1, sun_raw),
                (2, Resource::Image(&e.a, GENERAL)),
            ])?),
            _ => None,
        };
        let v = &self.volumes;
        let inject = inject_pipeline.descriptor_set(&[
            (0, Resource::Buffer(constants)),
            (1, Resource::Buffer(&self.lights)),
            (2, esm),
            (3, Resource::Sampler(&self.sampler)),
            (4, Resource::Image(&v.source, GENERAL)),
            (5, Resource::Image(&v.extinction, GENERAL)),
            (6, Resource::Buffer(&self.light_faces)),
            (7, light_atlas),
            (8, sun_raw),
            (9, Resource::Buffer(&self.bins.0)),
            (10, Resource::Buffer(&self.bins.1)),
            (11, Resource::Image(&self.tile_depth.1, GENERAL)),
            (17, Resource::Buffer(&self.media.volumes)),
            (18, Resource::Buffer(&self.media.texels)),
            (19, Resource::Image(&self.media.grid.0, GENERAL)),
            (20, Resource::Image(&self.media.grid.1, GENERAL)),
        ])?;
        let tiles = self.pipelines.tiles.descriptor_set(&[
            (0, Resource::Buffer(constants)),
            (1, view(&inputs.depth)),
            (2, Resource::Image(&self.tile_depth.0, GENERAL)),
            (3, Resource::Image(&self.tile_depth.1, GENERAL)),
        ])?;
        let (s, t) = match &self.debug {
            Some((s, t)) => (Resource::Image(s, GENERAL), Resource::Image(t, GENERAL)),
            None => (stand_in, stand_in),
        };
        let apply = apply_pipeline.descriptor_set(&[
            (0, Resource::Buffer(constants)),
            (1, Resource::Image(&self.slots[slot].q, GENERAL)),
            (2, Resource::Image(&self.slots[slot].tau, GENERAL)),
            (3, Resource::Sampler(&self.sampler)),
            (4, view(&inputs.depth)),
            (5, view(&inputs.color)),
            (6, view(&inputs.target.image)),
            (7, s),
            (8, t),
        ])?;
        Ok(FrameSets { downsample, inject, apply, tiles })
    }

    /// Rejects cascades and light shadow faces that do not fit what was handed in.
    fn check_shadows(&self, scene: &FogScene, inputs: &FrameInputs) -> Result<()> {
        let shadows: &FrameShadows = inputs.shadows;
        match (&inputs.sun_atlas, &self.esm) {
            (Some(a), _) if !shadows.cascades.cascades.is_empty() => {
                let want = self.esm.as_ref().map(|e| e.desc);
                let Some(desc) = want else {
                    return Err(FogError::invalid(
                        "inputs.sun_atlas",
                        "the plugin was created without sun_atlas",
                    ));
                };
                if a.extent != desc.size {
                    return Err(FogError::invalid(
                        "inputs.sun_atlas",
                        format!("is {:?}, the plugin was created for {:?}", a.extent, desc.size),
                    ));
                }
                if shadows.cascades.cascades.len() as u32 != desc.tiles {
                    return Err(FogError::invalid(
                        "cascades",
                        format!(
                            "{} cascades for an atlas of {} tiles",
                            shadows.cascades.cascades.len(),
                            desc.tiles
                        ),
                    ));
                }
            }
            _ => {}
        }
        let ls = &shadows.lights;
        if ls.faces.len() > MAX_LIGHT_SHADOW_FACES {
            return Err(FogError::invalid(
                "light shadows",
                format!("{} faces, at most {MAX_LIGHT_SHADOW_FACES}", ls.faces.len()),
            ));
        }
        if !ls.faces.is_empty() && inputs.light_atlas.is_none() {
            return Err(FogError::invalid(
                "inputs.light_atlas",
                "light shadow faces were given without an atlas",
            ));
        }
        let [aw, ah] = inputs.light_atlas.map(|a| a.extent).unwrap_or([0, 0]);
        for (i, f) in ls.faces.iter().enumerate() {
            let [x, y] = f.tile_origin;
            if f.tile_size == 0
                || x + f.tile_size > aw
                || y + f.tile_size > ah
                || !f.near.is_finite()
                || f.near <= 0.0
            {
                return Err(FogError::invalid(
                    format!("light shadows.faces[{i}]"),
                    format!("tile {x},{y} of {} texels is outside the {aw}x{ah} atlas", f.tile_size),
                ));
            }
        }
        for (i, first) in ls.first_face.iter().enumerate() {
            let (Some(first), Some(light)) = (first, scene.lights.get(i)) else { continue };
            let n = if matches!(light.kind, crate::LightKind::Point) { 6 } else { 1 };
            if *first as usize + n > ls.faces.len() {
                return Err(FogError::invalid(
                    format!("light shadows.first_face[{i}]"),
                    format!("faces {first}..{} of {}", *first as usize + n, ls.faces.len()),
                ));
            }
        }
        Ok(())
    }

    /// The scatter volume for the host's transparents: (q, tau), both RGBA32F 3D in
    /// GENERAL layout; see `shaders_hlsl/include/fog_apply.hlsli`, with
    /// [`FogPlugin::constants`] at binding 0 and [`FogPlugin::sampler`].
    pub fn scatter_volume(&self) -> (&Image, &Image) {
        let s = &self.slots[self.last_slot()];
        (&s.q, &s.tau)
    }

    /// The frame constants buffer (uniform) the fog shaders and `fog_apply.hlsli` read.
    pub fn constants(&self) -> &Buffer {
        &self.slots[self.last_slot()].constants
    }

    /// The frame slot of the last recorded frame (of the frame being recorded between
    /// `record_compute` and `record_apply`).
    fn last_slot(&self) -> usize {
        match &self.pending {
            Some(p) => p.slot,
            None => ((self.frame + self.slots.len() as u64 - 1) % self.slots.len() as u64) as usize,
        }
    }

    /// The linear clamp sampler for the scatter volume.
    pub fn sampler(&self) -> &Sampler {
        &self.sampler
    }

    /// (S, T) when created with `debug_outputs`: RGBA32F 2D in GENERAL layout, written by
    /// the last recorded frame's apply pass.
    pub fn debug_outputs(&self) -> Option<(&Image, &Image)> {
        self.debug.as_ref().map(|(s, t)| (s, t))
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

struct FrameSets {
    tiles: DescriptorSet,
    downsample: Option<DescriptorSet>,
    inject: DescriptorSet,
    apply: DescriptorSet,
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
