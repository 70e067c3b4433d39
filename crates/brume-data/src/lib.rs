//! brume-data: the plain data a frame of fog is described by, with no Vulkan in it.
//!
//! Data flow: a game's simulation, the ECS bridge or the scene loader fills a [`FogScene`]
//! (camera, medium with its noise, sun, lights, local [`FogVolume`]s, [`FogSettings`]) → [`FogScene::validate`] names any field
//! that cannot be rendered ([`InputError`]) → brume-fog renders it (and re-exports every
//! type here), brume-reference integrates it on the CPU. [`FrameShadows`] describes the
//! shadow maps a host rendered for a frame.

#![warn(missing_docs)]

mod error;
mod media;
mod scene;
mod settings;
mod shadows;

pub use error::{InputError, Result};
pub use glam;
pub use media::{
    visible_volumes, DensityTexture, FogVolume, Noise, VolumeShape, MAX_DENSITY_TEXELS, MAX_FOG_VOLUMES,
    MAX_NOISE_OCTAVES,
};
pub use scene::{sh_basis, Aabb, Camera, DepthEncoding, FogScene, LightKind, LocalLight, Medium, Sun};
pub use settings::{
    check_output_size, slice_boundary_depth, FogSettings, Integration, SunShadowFilter,
    DEFAULT_TEMPORAL_WEIGHT, MAX_OUTPUT_SIZE,
};
pub use shadows::{
    Cascade, FrameShadows, LightShadowFace, LightShadows, ShadowCascades, MAX_LIGHT_SHADOW_FACES,
};
