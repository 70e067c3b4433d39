//! bevy_ecs: the [`BrumeFog`] resource, the gather systems and [`BrumePlugin`] for
//! bevy_app (no dependency on Bevy's renderer).
use crate::{flagged_light, AtmosphereLight, DirectionalLight, FogCamera, FogLightSource, GatheredScene};
use crate::{LocalFogVolume, PointLight, SpotLight};
use bevy_app::{App, Plugin, PostUpdate};
use bevy_ecs::prelude::*;
use std::marker::PhantomData;

/// The gathered scene, keyed by entity: what the renderer hands to `FogPlugin::record`
/// (`gathered.scene()`, with `LightChanges::Ranges(gathered.dirty_ranges())`), then
/// calls `gathered.mark_uploaded()`.
#[derive(Resource, Debug, Default)]
pub struct BrumeFog {
    /// The scene and its light slots.
    pub gathered: GatheredScene<Entity>,
}

/// The bridge's system sets in `PostUpdate`: removals, then gathers.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BrumeSystems {
    /// Unflagged, despawned or no-longer-a-light entities give their slots back.
    Removals,
    /// Changed flagged lights, the sun and the fog camera are written into the scene.
    Gather,
}

/// The bridge for bevy_app: `app.add_plugins(BrumePlugin)`. Gathers [`PointLight`] and
/// [`SpotLight`]; add `BrumeLightPlugin::<T>::default()` for an engine's own light type.
#[derive(Default)]
pub struct BrumePlugin;

impl Plugin for BrumePlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<BrumeFog>()
            .configure_sets(PostUpdate, (BrumeSystems::Removals, BrumeSystems::Gather).chain())
            .add_systems(
                PostUpdate,
                (gather_fog_camera, gather_sun, gather_volumes).in_set(BrumeSystems::Gather),
            )
            .add_plugins((
                BrumeLightPlugin::<PointLight>::default(),
                BrumeLightPlugin::<SpotLight>::default(),
            ));
    }
}

/// Gathers lights of type `L` (flagged with [`AtmosphereLight`]) into their slots.
pub struct BrumeLightPlugin<L>(PhantomData<fn() -> L>);

impl<L> Default for BrumeLightPlugin<L> {
    fn default() -> Self {
        BrumeLightPlugin(PhantomData)
    }
}

impl<L: FogLightSource + Component> Plugin for BrumeLightPlugin<L> {
    fn build(&self, app: &mut App) {
        app.add_systems(PostUpdate, remove_lights::<L>.in_set(BrumeSystems::Removals))
            .add_systems(PostUpdate, gather_lights::<L>.in_set(BrumeSystems::Gather));
    }
}

/// The same systems for a bare bevy_ecs `Schedule` (no bevy_app): removals, then gathers,
/// for [`PointLight`] and [`SpotLight`]. Insert [`BrumeFog`] into the world first.
pub fn add_systems(schedule: &mut Schedule) {
    schedule.add_systems(
        (
            (remove_lights::<PointLight>, remove_lights::<SpotLight>),
            (
                gather_fog_camera,
                gather_sun,
                gather_volumes,
                gather_lights::<PointLight>,
                gather_lights::<SpotLight>,
            ),
        )
            .chain(),
    );
}

/// Lights of type `L` whose light or flag was added or changed since the last run.
type ChangedFlagged<'w, 's, L> =
    Query<'w, 's, (Entity, &'static L, &'static AtmosphereLight), Or<(Changed<L>, Changed<AtmosphereLight>)>>;

/// Flagged lights of type `L` that were added, changed or flagged since the last run.
pub fn gather_lights<L: FogLightSource + Component>(lights: ChangedFlagged<L>, mut fog: ResMut<BrumeFog>) {
    for (entity, light, marker) in &lights {
        fog.gathered.set_light(entity, &flagged_light(light, marker));
    }
}

/// Entities that lost `L` or the flag (despawned ones included) leave their slots.
pub fn remove_lights<L: Component>(
    mut lost_light: RemovedComponents<L>,
    mut lost_flag: RemovedComponents<AtmosphereLight>,
    mut fog: ResMut<BrumeFog>,
) {
    for entity in lost_light.read().chain(lost_flag.read()) {
        fog.gathered.remove_light(entity);
    }
}

/// When any [`LocalFogVolume`] was added, changed or removed, the scene's volumes are
/// gathered again, sorted by `Entity` (volumes are few; lights are the many).
pub fn gather_volumes(
    all: Query<(Entity, &LocalFogVolume)>,
    changed: Query<(), Changed<LocalFogVolume>>,
    mut removed: RemovedComponents<LocalFogVolume>,
    mut fog: ResMut<BrumeFog>,
) {
    let gone = removed.read().count() > 0;
    if changed.is_empty() && !gone {
        return;
    }
    let mut list: Vec<(Entity, &LocalFogVolume)> = all.iter().collect();
    list.sort_by_key(|(e, _)| *e);
    fog.gathered.set_volumes(list.iter().map(|(e, v)| (*e, &v.0)));
}

/// The first flagged directional light is the sun; none flagged, no sun.
pub fn gather_sun(suns: Query<(Entity, &DirectionalLight, &AtmosphereLight)>, mut fog: ResMut<BrumeFog>) {
    let sun = suns.iter().next().map(|(_, d, m)| d.sun(m));
    if suns.iter().nth(1).is_some() && fog.gathered.scene().sun.is_none() {
        log::warn!("brume-ecs: several flagged directional lights; the first is the sun");
    }
    crate::set_sun(&mut fog.gathered, sun);
}

/// A changed [`FogCamera`] replaces the scene's camera, settings, medium and ambient.
pub fn gather_fog_camera(
    cameras: Query<(Entity, &FogCamera), Changed<FogCamera>>,
    mut fog: ResMut<BrumeFog>,
) {
    if let Some((entity, camera)) = cameras.iter().next() {
        crate::set_camera(&mut fog.gathered, entity, camera);
    }
}
