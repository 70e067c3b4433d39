//! The gather, in Bevy's extract stage: Bevy's own lights flagged with
//! [`AtmosphereLight`], the first flagged `DirectionalLight` as the sun, every
//! [`LocalFogVolume`] placed by its `GlobalTransform`, and the camera with a
//! [`FroxelFog`] → [`FogExtract`] in the render world: brume-ecs's `GatheredScene` (stable
//! light slots, dirty ranges), so only changed lights are uploaded. Positions come from
//! `GlobalTransform`, and the camera's exposure is folded into every light.
use crate::convert;
use crate::FroxelFog;
use bevy::camera::{Camera, Exposure};
use bevy::light::{DirectionalLight, PointLight, SpotLight};
use bevy::prelude::*;
use bevy::render::sync_world::RenderEntity;
use bevy::render::Extract;
use brume_data::LocalLight;
use brume_ecs::{AtmosphereLight, GatheredScene, LocalFogVolume};

/// What the render world knows of the fog this frame.
#[derive(Resource, Default)]
pub struct FogExtract {
    /// The scene (lights in stable slots keyed by main-world entity).
    pub gathered: GatheredScene<Entity>,
    /// The render-world entity of the camera with the fog (the first active one).
    pub view: Option<Entity>,
    /// That camera's fog component.
    pub fog: FroxelFog,
    /// The main-world entity of the sun (the first flagged directional light).
    pub sun_entity: Option<Entity>,
    /// The exposure the lights were scaled by.
    exposure: f32,
}

impl FogExtract {
    /// The camera's exposure (Bevy's `Exposure::exposure()`), folded into every light.
    pub fn exposure(&self) -> f32 {
        self.exposure
    }
}

/// Changed flagged lights of type `L`.
type ChangedLights<'w, 's, L> = Extract<
    'w,
    's,
    Query<
        'static,
        'static,
        Entity,
        (With<AtmosphereLight>, Or<(Changed<L>, Changed<GlobalTransform>, Changed<AtmosphereLight>)>),
    >,
>;
/// All flagged lights of type `L`.
type AllLights<'w, 's, L> = Extract<
    'w,
    's,
    Query<'static, 'static, (Entity, &'static L, &'static GlobalTransform, &'static AtmosphereLight)>,
>;

/// The fog camera: the first active camera with [`FroxelFog`].
pub(crate) fn extract_camera(
    cameras: Extract<Query<(&Camera, &RenderEntity, &FroxelFog, Option<&Exposure>)>>,
    mut fog: ResMut<FogExtract>,
) {
    let found = cameras.iter().find(|(c, ..)| c.is_active);
    fog.view = found.map(|(_, r, ..)| r.id());
    if let Some((_, _, settings, exposure)) = found {
        fog.fog.clone_from(settings);
        let e = exposure.copied().unwrap_or_default().exposure();
        if e != fog.exposure {
            // Every light is scaled by it: gather them all again.
            fog.exposure = e;
            fog.gathered = GatheredScene::default();
        }
    }
}

fn gather<L: Component>(
    fog: &mut FogExtract,
    changed: &ChangedLights<L>,
    all: &AllLights<L>,
    to_light: impl Fn(&L, &GlobalTransform, &AtmosphereLight, f32) -> LocalLight,
) {
    let e = fog.exposure;
    let set = |fog: &mut FogExtract, entity: Entity| {
        if let Ok((_, l, t, m)) = all.get(entity) {
            fog.gathered.set_light(entity, &to_light(l, t, m, e));
        }
    };
    if fog.gathered.light_count() == 0 {
        for (entity, ..) in all.iter() {
            set(fog, entity);
        }
    } else {
        for entity in changed.iter() {
            set(fog, entity);
        }
    }
}

/// Flagged point and spot lights; lights that lost their flag, their light or their
/// entity give their slots back.
#[allow(clippy::too_many_arguments)]
pub(crate) fn extract_lights(
    changed_points: ChangedLights<PointLight>,
    points: AllLights<PointLight>,
    changed_spots: ChangedLights<SpotLight>,
    spots: AllLights<SpotLight>,
    mut lost_point: Extract<RemovedComponents<PointLight>>,
    mut lost_spot: Extract<RemovedComponents<SpotLight>>,
    mut lost_flag: Extract<RemovedComponents<AtmosphereLight>>,
    mut fog: ResMut<FogExtract>,
) {
    let fog = &mut *fog;
    for entity in lost_point.read().chain(lost_spot.read()).chain(lost_flag.read()) {
        fog.gathered.remove_light(entity);
    }
    gather(fog, &changed_points, &points, convert::point_light);
    gather(fog, &changed_spots, &spots, convert::spot_light);
}

/// The first flagged directional light is the sun; none flagged, no sun.
pub(crate) fn extract_sun(
    suns: Extract<Query<(Entity, &DirectionalLight, &GlobalTransform, &AtmosphereLight)>>,
    mut fog: ResMut<FogExtract>,
) {
    let e = fog.exposure;
    fog.sun_entity = suns.iter().next().map(|(entity, ..)| entity);
    let sun = suns.iter().next().map(|(_, l, t, m)| convert::sun(l, t, m, e));
    if let Some(Err(err)) = sun.as_ref().map(brume_data::Sun::validate) {
        warn_once!("brume-bevy: skipping the flagged directional light: {err}");
        return;
    }
    let parts = fog.gathered.scene_mut_except_lights();
    if *parts.sun != sun {
        *parts.sun = sun;
    }
}

/// Every fog volume, when any was added, moved, changed or removed.
pub(crate) fn extract_volumes(
    all: Extract<Query<(Entity, &LocalFogVolume, &GlobalTransform)>>,
    changed: Extract<
        Query<(), (With<LocalFogVolume>, Or<(Changed<LocalFogVolume>, Changed<GlobalTransform>)>)>,
    >,
    mut removed: Extract<RemovedComponents<LocalFogVolume>>,
    mut fog: ResMut<FogExtract>,
) {
    let gone = removed.read().count() > 0;
    if changed.is_empty() && !gone && !fog.gathered.scene().volumes.is_empty() {
        return;
    }
    let mut list: Vec<(Entity, brume_data::FogVolume)> =
        all.iter().map(|(e, v, t)| (e, convert::volume(&v.0, t))).collect();
    list.sort_by_key(|(e, _)| *e);
    fog.gathered.set_volumes(list.iter().map(|(e, v)| (*e, v)));
}
