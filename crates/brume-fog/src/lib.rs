//! brume-fog: the froxel volumetric fog plugin (AC4's technique, physically based).
//!
//! Data flow: the host fills a plain-data [`FogScene`] (camera, medium, sun, lights,
//! [`FogSettings`]), a [`HostInputs`] (its depth, colour and shadow-atlas views) and each
//! frame's [`FrameShadows`] (sun cascades, light shadow faces) →
//! [`FogPlugin::record`] writes the frame constants into the command stream and records,
//! through the [`Executor`] (debug label + profiler scope per pass):
//! 1. `shadow_downsample` + `shadow_blur` (ESM filter only): cascades → exponential shadow map;
//! 2. `density_lighting`: per froxel, extinction σt and in-scattered source J averaged over
//!    the froxel's depth segment (sun and lights shadowed and dimmed by the medium);
//! 3. `scatter`: front-to-back march per froxel column (energy-conserving integral);
//! 4. `apply`: per pixel, `out = surface·T + S` at the pixel's depth.
//!
//! The scatter volume ([`FogPlugin::scatter_volume`]) is what forward-shaded transparents
//! read through `shaders_hlsl/include/fog_apply.hlsli`.
//!
//! ```no_run
//! # fn demo(device: std::sync::Arc<brume_vk::Device>, scene: brume_fog::FogScene,
//! #         inputs: brume_fog::HostInputs, cmd: brume_vk::vk::CommandBuffer,
//! #         profiler: &mut brume_profiler::GpuProfiler) -> brume_fog::Result<()> {
//! use brume_fog::{Executor, FogPlugin, FogPluginDesc};
//! let mut fog = FogPlugin::new(&FogPluginDesc { device: &device, settings: &scene.settings, output_size: [1280, 720] })?;
//! fog.set_host_inputs(&inputs)?;               // once, and again when the host's views change
//! // every frame, inside the host's command buffer, after its shadow and depth passes:
//! let mut exec = Executor::new(&device, cmd, Some(profiler), "graphics");
//! # let shadows = brume_fog::FrameShadows::default();
//! fog.record(&mut exec, &scene, &shadows)?;     // the host's cascades and light shadow faces
//! let (q, tau) = fog.scatter_volume();          // for the host's transparents
//! # let _ = (q, tau); Ok(()) }
//! ```

#![warn(missing_docs)]

mod constants;
mod error;
mod executor;
mod plugin;
mod scene;
mod settings;
mod shadows;

pub use constants::{FogConstants, GpuLight};
pub use error::{FogError, Result};
pub use executor::Executor;
pub use plugin::{FogPlugin, FogPluginDesc, HostInputs, MAX_LIGHTS};
pub use scene::{Aabb, Camera, FogScene, LightKind, LocalLight, Medium, Sun};
pub use settings::{check_output_size, slice_boundary_depth, FogSettings, SunShadowFilter, MAX_OUTPUT_SIZE};
pub use shadows::{
    Cascade, FrameShadows, LightShadowFace, LightShadows, ShadowCascades, MAX_LIGHT_SHADOW_FACES,
};
