//! brume-fog: the froxel volumetric fog plugin (AC4's technique, physically based).
//!
//! Data flow: the host fills a plain-data [`FogScene`] (camera — a look-at or the engine's
//! own matrices through [`Camera::from_matrices`] —, medium, sun, lights, [`FogSettings`])
//! and, each frame, [`FrameInputs`] (its depth, colour, the target for the composite and
//! its shadow atlases, each with extent, format, usage, layout and last use, plus that
//! frame's [`FrameShadows`] and [`FrameSerial`]) → [`FogPlugin::record`] checks them all
//! before it records anything (a failed record records nothing), then records through the
//! [`Executor`] (debug label + profiler scope per pass) into the host's command buffer:
//! 0. the [`FramePlan`] (which passes, which shader variant, why the rest is left out),
//!    a leading barrier from the host's declared last uses, the frame constants;
//!    `depth_tiles` (early out) and `light_bins` (per-cluster light lists, and each
//!    column's lights whose near field can touch it) when planned;
//! 1. `shadow_downsample` + `shadow_blur` (ESM filter only): cascades → exponential shadow map;
//!    `extinction_volume` (density noise, something dimmed): what the noise adds to σt on a
//!    sun-aligned world grid and its optical depth toward the sun ([`media`]); fog volumes
//!    dim the sun and the lights through their chords in closed form instead;
//!    `light_paths` (fog volumes and dimmed lights): each light's optical depth through the
//!    volumes by direction and distance, which density + lighting reads per segment;
//! 2. `density_lighting`: per froxel, extinction σt and in-scattered source J averaged over
//!    the froxel's depth segment (sun, sky SH and lights shadowed and dimmed by the medium,
//!    with near lights planned only each light's far field;
//!    with noise or volumes, the medium sampled at four nodes of the segment);
//!    `temporal` (when on) blends them with the reprojected history; with a still view
//!    and still lights, density + lighting computes half the columns a frame (the
//!    checkerboard) and `temporal` keeps the other half's history;
//! 3. `scatter`: front-to-back march per froxel column (energy-conserving integral);
//!    `sun_columns` (with the sun edges): the sun's visibility along each column's ray;
//! 4. `apply`: per pixel, `target = surface·T + S` at the pixel's depth, S with each
//!    listed light's near field along the pixel's own ray (docs/light-cores.md); a
//!    trailing barrier to the target's declared next use.
//!
//! Steps 0–3 are the compute phase and 4 the apply: [`FogPlugin::record_compute`] and
//! [`FogPlugin::record_apply`] record them into separate command buffers for the async
//! compute queue (docs/async-compute.md); [`FogPlugin::set_ray_march`] swaps the froxels for
//! the per-pixel ray march `brume report` measures against. The light buffer mirrors
//! `FogScene::lights` slot for slot; [`LightChanges`] says which slots to upload.
//!
//! The plain data (`FogScene`, `FogSettings`, shadow descriptions) lives in brume-data,
//! which needs no Vulkan, and is re-exported here. Nothing here submits or waits; what a
//! frame uses (descriptor sets, its slot of constants and scatter volume) is freed or
//! reused once its [`FrameSerial`] has completed. The scatter volume ([`FogPlugin::scatter_volume`]) is what forward-shaded
//! transparents read through `shaders_hlsl/include/fog_apply.hlsli`.
//! [`FogPlugin::device_memory`] says what the plugin holds in device memory ([`FogMemory`]);
//! nothing is allocated per frame (docs/memory.md).
//!
//! Adding a pass: give it a [`Pass`] id (pass.rs), declare its shader, push constants,
//! variant and work groups once in `plugin/pipelines.rs`, place it in
//! [`FramePlan::for_scene`] (with the reason whenever it is left out), and record it in
//! the recorder's walk (`plugin/record.rs`), naming what it binds by the shader's variable
//! names. A pass touches only what its descriptor set names; the executor adds the barrier.
//!
//! ```no_run
//! # fn demo(device: std::sync::Arc<brume_vk::Device>, scene: brume_fog::FogScene,
//! #         inputs: brume_fog::FrameInputs, cmd: brume_vk::vk::CommandBuffer,
//! #         profiler: &mut dyn brume_fog::PassScopes) -> brume_fog::Result<()> {
//! use brume_fog::{Executor, FogPlugin, FogPluginDesc};
//! let mut fog = FogPlugin::new(&FogPluginDesc {
//!     device: &device,
//!     settings: &scene.settings,
//!     scene: Some(&scene),        // its shader variant is built now, not on frame 1
//!     output_size: [1280, 720],
//!     frames_in_flight: 2,
//!     sun_atlas: None,
//!     debug_outputs: false,
//! })?;
//! // every frame, inside the host's command buffer, after its shadow and depth passes;
//! // `inputs.serial` says which engine frame this is and which the GPU has finished:
//! let mut exec = Executor::new(&device, cmd, Some(profiler), "graphics");
//! fog.record(&mut exec, &scene, &inputs)?;
//! let (q, tau) = fog.scatter_volume();          // for the host's transparents
//! # let _ = (q, tau); Ok(()) }
//! ```

#![warn(missing_docs)]

#[cfg(feature = "profiler")]
mod budget;
mod constants;
mod error;
mod executor;
mod inputs;
pub mod media;
mod memory;
mod pass;
mod plan;
mod plugin;
mod serial;

pub use brume_data::glam;
pub use brume_shaders::ShaderSet;
#[cfg(feature = "profiler")]
pub use budget::check_budgets;
pub use constants::{FogConstants, GpuLight};
pub use error::{FogError, Result};
pub use executor::{Executor, OpenScope, PassScopes};
pub use inputs::{FrameInputs, HostImage, HostTarget, LightChanges};
pub use memory::FogMemory;
pub use pass::Pass;
pub use plan::{FramePlan, Omission, PlanInputs, ViewVolume};
/// The variant bits of a [`FramePlan`].
pub mod variant {
    pub use crate::plan::{
        LIGHT_PATH_SLOTS, VARIANT_NAMES, V_ALL, V_AMBIENT, V_APPLY_FOG, V_BOUNDED, V_CHROMATIC, V_EARLY_OUT,
        V_FALLOFF, V_LIGHTS, V_LIGHT_BINS, V_LIGHT_DIMMING, V_LIGHT_PATHS, V_LIGHT_SHADOWS, V_MEDIA_GRID,
        V_NOISE, V_SKY_SH, V_SPOT_LIGHTS, V_SUN, V_SUN_DIMMED, V_SUN_ESM, V_SUN_PCF, V_SUN_SHADOWS,
        V_VOLUMES, V_VOLUME_PATHS,
    };
}
pub use brume_data::{
    check_output_size, slice_boundary_depth, FogSettings, Integration, SunShadowFilter,
    DEFAULT_TEMPORAL_WEIGHT, MAX_OUTPUT_SIZE,
};
pub use brume_data::{
    sh_basis, Aabb, Camera, DensityTexture, DepthEncoding, FogScene, FogVolume, InputError, LightKind,
    LocalLight, Medium, Noise, Sun, VolumeShape, MAX_DENSITY_TEXELS, MAX_FOG_VOLUMES,
};
pub use brume_data::{
    Cascade, FrameShadows, LightShadowFace, LightShadows, ShadowCascades, MAX_LIGHT_SHADOW_FACES,
};
pub use brume_vk::vk;
pub use plugin::{FogPlugin, FogPluginDesc, Hitch, RayMarchSettings, SunAtlasDesc, MAX_LIGHTS};
pub use serial::FrameSerial;
