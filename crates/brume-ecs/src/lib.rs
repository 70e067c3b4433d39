//! brume-ecs: the ECS bridge. It gathers the lights flagged with [`AtmosphereLight`], the
//! sun, the [`FogCamera`] and every [`LocalFogVolume`] of a bevy_ecs or hecs world into
//! brume-data's `FogScene`, and needs no GPU.
//!
//! Data flow: components ([`PointLight`], [`SpotLight`], [`DirectionalLight`], or an
//! engine's own type through [`FogLightSource`]) → the bevy systems ([`BrumePlugin`],
//! change-detected: `Or<(Changed<L>, Changed<AtmosphereLight>)>`, removals through
//! `RemovedComponents`) or [`HecsBridge::gather`] (compared with the stored slot) →
//! [`GatheredScene`]: the scene with each light in a stable slot (a map from entity to slot
//! and a free list) and the dirty slot ranges → the renderer records the fog with
//! `LightChanges::Ranges(dirty_ranges())`, uploading only those slots, and calls
//! [`GatheredScene::mark_uploaded`]. An entity with invalid values is skipped with a
//! warning naming it; unflagged lights are never gathered.
//!
//! ```
//! use brume_ecs::{AtmosphereLight, GatheredScene, HecsBridge, PointLight};
//! let mut world = hecs::World::new();
//! let lamp = world.spawn((PointLight::default(), AtmosphereLight::default()));
//! world.spawn((PointLight::default(),)); // not flagged: never gathered
//! let mut bridge = HecsBridge::default();
//! bridge.gather(&world);
//! assert_eq!(bridge.gathered.light_count(), 1);
//! assert_eq!(bridge.gathered.dirty_ranges(), &[0..1]);
//! bridge.gathered.mark_uploaded();
//! world.despawn(lamp).unwrap();
//! bridge.gather(&world);
//! assert_eq!(bridge.gathered.dirty_ranges(), &[0..1]); // slot 0 emptied
//! ```

#![warn(missing_docs)]

mod components;
mod table;

#[cfg(feature = "bevy")]
mod bevy;
#[cfg(feature = "hecs")]
mod hecs;

#[cfg(feature = "bevy")]
pub use bevy::{
    add_systems, gather_fog_camera, gather_lights, gather_sun, gather_volumes, remove_lights, BrumeFog,
    BrumeLightPlugin, BrumePlugin, BrumeSystems,
};
pub use brume_data;
pub use components::{
    flagged_light, AtmosphereLight, DirectionalLight, FogCamera, FogLightSource, LocalFogVolume, PointLight,
    SpotLight,
};
#[cfg(feature = "hecs")]
pub use hecs::HecsBridge;
pub use table::{empty_slot, GatheredScene, SceneParts};

use brume_data::Sun;

/// Sets the sun when it changed and is valid; an invalid one is skipped with a warning
/// and the last good sun stays.
fn set_sun<K: Copy + Eq + std::hash::Hash + std::fmt::Debug>(g: &mut GatheredScene<K>, sun: Option<Sun>) {
    if g.scene().sun == sun {
        return;
    }
    if let Some(Err(e)) = sun.as_ref().map(Sun::validate) {
        log::warn!("brume-ecs: skipping the flagged directional light: {e}");
        return;
    }
    *g.scene_mut_except_lights().sun = sun;
}

/// Sets the camera, settings, medium and ambient from a [`FogCamera`] when they changed
/// and are valid; an invalid one is skipped with a warning naming the entity, and the last
/// good view stays.
fn set_camera<K: Copy + Eq + std::hash::Hash + std::fmt::Debug>(
    g: &mut GatheredScene<K>,
    entity: impl std::fmt::Debug,
    c: &FogCamera,
) {
    let s = g.scene();
    if s.camera == c.camera && s.settings == c.settings && s.medium == c.medium && s.ambient == c.ambient {
        return;
    }
    let old = FogCamera {
        camera: s.camera.clone(),
        settings: s.settings.clone(),
        medium: s.medium.clone(),
        ambient: s.ambient,
    };
    let write = |g: &mut GatheredScene<K>, c: &FogCamera| {
        let p = g.scene_mut_except_lights();
        p.camera.clone_from(&c.camera);
        p.settings.clone_from(&c.settings);
        p.medium.clone_from(&c.medium);
        *p.ambient = c.ambient;
    };
    write(g, c);
    g.set_has_camera(true);
    if let Err(e) = g.scene().validate_view() {
        log::warn!("brume-ecs: skipping the FogCamera of entity {entity:?}: {e}");
        write(g, &old);
    }
}
