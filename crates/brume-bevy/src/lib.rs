//! brume-bevy: Brume's froxel fog inside Bevy's own renderer.
//!
//! `app.add_plugins((BrumeFogPlugin, DefaultPlugins))` — before `DefaultPlugins`, because
//! the plugin asks wgpu for two Vulkan features when Bevy creates its device — and put a
//! [`FroxelFog`] on a `Camera3d` (with `Msaa::Off`). Data flow, once a frame:
//! - main world: Bevy's `PointLight`, `SpotLight` and `DirectionalLight` flagged with
//!   [`AtmosphereLight`], [`LocalFogVolume`]s, the camera's [`FroxelFog`] and `Exposure`;
//! - extract (extract.rs): gathered into brume-ecs's `GatheredScene` in the render world
//!   ([`FogExtract`]), changed lights only, positions from `GlobalTransform`;
//! - `Core3d`, between the opaque and the transparent pass (node.rs): Bevy's `VkDevice`
//!   is wrapped once through wgpu-hal (device.rs), the view's colour and depth are
//!   transitioned by wgpu, and `brume_fog::FogPlugin::record` writes `surface·T + S` into
//!   the view's HDR colour in a raw command buffer Bevy submits with its own; a timeline
//!   semaphore on wgpu's submit tells the fog which frames are done (frames.rs).
//!
//! Each pass's GPU time goes to Bevy's diagnostics as `brume/<pass>` (timings.rs).
//!
//! What it does not do yet, and the synchronisation rules: docs/bevy.md.

#![warn(missing_docs)]
// Bevy systems name their queries in their signatures, as Bevy's own code does.
#![allow(clippy::type_complexity)]

mod convert;
mod device;
mod extract;
mod frames;
pub mod headless;
mod light_shadows;
mod node;
pub mod scene;
mod settings;
mod shadows;
pub mod timings;

pub use brume_ecs::{AtmosphereLight, LocalFogVolume};
pub use extract::FogExtract;
pub use node::FogRenderer;
pub use settings::FroxelFog;

use bevy::core_pipeline::core_3d::main_opaque_pass_3d;
use bevy::core_pipeline::core_3d::main_transparent_pass_3d;
use bevy::core_pipeline::schedule::{Core3d, Core3dSystems};
use bevy::prelude::*;
use bevy::render::{ExtractSchedule, RenderApp};

/// The fog in Bevy's renderer. Add it before `DefaultPlugins`.
#[derive(Default)]
pub struct BrumeFogPlugin;

/// Set when [`BrumeFogPlugin`] was added after the render plugin (too late to ask for
/// the device's features).
#[derive(Resource)]
struct AddedTooLate;

impl Plugin for BrumeFogPlugin {
    fn build(&self, app: &mut App) {
        if !device::request_features(app) {
            app.insert_resource(AddedTooLate);
        }
        app.add_systems(PostUpdate, settings::prepare_fog_cameras);
        let timings = timings::FogTimings::default();
        app.insert_resource(timings.clone()).add_systems(Update, timings::publish);
        timings::register(app);
    }

    fn finish(&self, app: &mut App) {
        if app.world().contains_resource::<AddedTooLate>() {
            error!("brume-bevy: BrumeFogPlugin was added after DefaultPlugins; add it before them (the fog is off)");
        }
        let timings = app.world().resource::<timings::FogTimings>().clone();
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            warn!("brume-bevy: no render app; the fog is off");
            return;
        };
        render_app
            .insert_resource(timings)
            .init_resource::<FogExtract>()
            .init_resource::<FogRenderer>()
            .add_systems(
                ExtractSchedule,
                (
                    extract::extract_camera,
                    extract::extract_lights,
                    extract::extract_sun,
                    extract::extract_volumes,
                )
                    .chain(),
            )
            .add_systems(
                Core3d,
                node::fog_pass
                    .after(main_opaque_pass_3d)
                    .before(main_transparent_pass_3d)
                    .in_set(Core3dSystems::MainPass),
            );
    }
}
