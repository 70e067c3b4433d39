//! The components the bridge reads. They are plain data, usable in bevy_ecs (feature
//! `bevy`: they derive `Component`) and in hecs (any `Send + Sync` type is a component).
//! Positions and directions are in world space, metres; an engine copies its transforms
//! into them, or implements [`FogLightSource`] for its own light type.
use brume_data::glam::Vec3;
use brume_data::{Camera, FogSettings, LightKind, LocalLight, Medium, Sun};

#[cfg(feature = "bevy")]
use bevy_ecs::component::Component;

/// Marks a light that lights the atmosphere. Lights without it are never gathered.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct AtmosphereLight {
    /// Scale on the light's contribution to the fog only (not to surfaces). Default 1.
    pub volumetric_scale: f32,
}

impl Default for AtmosphereLight {
    fn default() -> Self {
        AtmosphereLight { volumetric_scale: 1.0 }
    }
}

/// A point light.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct PointLight {
    /// World position, metres. Default the origin.
    pub position: Vec3,
    /// Radiant intensity, W/sr per channel. Default 1.
    pub intensity: Vec3,
    /// Cut-off distance, metres (smooth window to 0 at the range). `None`: unlimited.
    /// Default 10 m: limited lights are what binning and culling can skip.
    pub range: Option<f32>,
    /// The host renders a shadow map for it. Default false.
    pub shadows: bool,
    /// Its light is extinguished by the medium on the way to each lit point. Default true.
    pub dimmed_by_medium: bool,
}

impl Default for PointLight {
    fn default() -> Self {
        PointLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
            range: Some(10.0),
            shadows: false,
            dimmed_by_medium: true,
        }
    }
}

/// A spot light.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct SpotLight {
    /// World position, metres. Default the origin.
    pub position: Vec3,
    /// Unit direction it points in, world space. Default −Y.
    pub direction: Vec3,
    /// Radiant intensity on the axis, W/sr per channel. Default 1.
    pub intensity: Vec3,
    /// Cut-off distance, metres. `None`: unlimited. Default 10 m.
    pub range: Option<f32>,
    /// Full intensity inside this half-angle, degrees. Default 20.
    pub inner_angle_deg: f32,
    /// Zero beyond this half-angle, degrees (below 90). Default 30.
    pub outer_angle_deg: f32,
    /// The host renders a shadow map for it. Default false.
    pub shadows: bool,
    /// Its light is extinguished by the medium on the way. Default true.
    pub dimmed_by_medium: bool,
}

impl Default for SpotLight {
    fn default() -> Self {
        SpotLight {
            position: Vec3::ZERO,
            direction: Vec3::NEG_Y,
            intensity: Vec3::ONE,
            range: Some(10.0),
            inner_angle_deg: 20.0,
            outer_angle_deg: 30.0,
            shadows: false,
            dimmed_by_medium: true,
        }
    }
}

/// The sun: a directional light. With [`AtmosphereLight`] it becomes the scene's sun (the
/// first one gathered, if there are several; the others are ignored with a warning).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct DirectionalLight {
    /// Unit vector from the scene toward the sun. Default +Y.
    pub direction_to_sun: Vec3,
    /// Illuminance on a plane facing the sun before any medium, W/m² per channel. Default 1.
    pub illuminance: Vec3,
    /// Shadowed by opaque geometry (the host renders cascades). Default true.
    pub shadows: bool,
    /// Extinguished by the medium on its way in. Default true.
    pub dimmed_by_medium: bool,
}

impl Default for DirectionalLight {
    fn default() -> Self {
        let s = Sun::default();
        DirectionalLight {
            direction_to_sun: s.direction_to_sun,
            illuminance: s.illuminance,
            shadows: s.shadows,
            dimmed_by_medium: s.dimmed_by_medium,
        }
    }
}

impl DirectionalLight {
    /// The sun it describes, with the marker's volumetric scale on its illuminance.
    pub fn sun(&self, marker: &AtmosphereLight) -> Sun {
        Sun {
            direction_to_sun: self.direction_to_sun,
            illuminance: self.illuminance * marker.volumetric_scale,
            shadows: self.shadows,
            dimmed_by_medium: self.dimmed_by_medium,
        }
    }
}

/// A local fog volume on an entity (box, sphere or ellipsoid with its own medium; see
/// `brume_data::FogVolume` for every field, in world space). Every entity with one is
/// gathered (bevy: sorted by `Entity`; hecs: in query order); a volume with invalid values
/// is skipped with a warning.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct LocalFogVolume(pub brume_data::FogVolume);

/// The camera the fog is rendered for, with its fog: put it on the camera entity. The
/// first one gathered is used.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "bevy", derive(Component))]
pub struct FogCamera {
    /// The view (a look-at, or the engine's matrices through `Camera::from_matrices`).
    pub camera: Camera,
    /// Froxel volume resolution, range, integration and the rest; see `FogSettings`.
    pub settings: FogSettings,
    /// The global medium (σs, σa, g, bounds, height falloff). Default vacuum.
    pub medium: Medium,
    /// Uniform sky radiance, W/(m² sr). Default 0.
    pub ambient: Vec3,
}

/// A light type the bridge can gather: the engine's own light components implement it
/// (with their world transform folded in) and are registered with
/// `BrumePlugin::with_light::<T>()` or gathered with `HecsBridge::gather_lights::<T>`.
pub trait FogLightSource {
    /// The light in world space. `atmosphere` and `volumetric_scale` are set by the
    /// bridge from the [`AtmosphereLight`] marker.
    fn local_light(&self) -> LocalLight;
}

impl FogLightSource for PointLight {
    fn local_light(&self) -> LocalLight {
        LocalLight {
            kind: LightKind::Point,
            position: self.position,
            intensity: self.intensity,
            range: self.range,
            volumetric_scale: 1.0,
            atmosphere: true,
            shadows: self.shadows,
            dimmed_by_medium: self.dimmed_by_medium,
        }
    }
}

impl FogLightSource for SpotLight {
    fn local_light(&self) -> LocalLight {
        LocalLight {
            kind: LightKind::Spot {
                direction: self.direction,
                inner_angle_deg: self.inner_angle_deg,
                outer_angle_deg: self.outer_angle_deg,
            },
            position: self.position,
            intensity: self.intensity,
            range: self.range,
            volumetric_scale: 1.0,
            atmosphere: true,
            shadows: self.shadows,
            dimmed_by_medium: self.dimmed_by_medium,
        }
    }
}

/// The light a source and its marker put in a slot.
pub fn flagged_light<L: FogLightSource + ?Sized>(source: &L, marker: &AtmosphereLight) -> LocalLight {
    let mut l = source.local_light();
    l.atmosphere = true;
    l.volumetric_scale = marker.volumetric_scale;
    l
}
