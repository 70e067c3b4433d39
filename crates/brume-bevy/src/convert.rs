//! Bevy's types to Brume's: glam 0.32 (Bevy) to glam 0.30 (brume-data), Bevy's
//! photometric lights to the fog's linear units, Bevy's clip space to Vulkan's.
use bevy::light::{DirectionalLight, PointLight, SpotLight};
use bevy::math::{Mat4 as BMat4, Vec3 as BVec3};
use bevy::prelude::GlobalTransform;
use brume_data::glam::{Mat4, Quat, Vec3};
use brume_data::{LightKind, LocalLight, Sun};
use brume_ecs::AtmosphereLight;

pub(crate) fn vec3(v: BVec3) -> Vec3 {
    Vec3::from_array(v.to_array())
}

pub(crate) fn mat4(m: BMat4) -> Mat4 {
    Mat4::from_cols_array(&m.to_cols_array())
}

/// Linear RGB of a Bevy colour.
fn linear(c: bevy::color::Color) -> Vec3 {
    let l = c.to_linear();
    Vec3::new(l.red, l.green, l.blue)
}

/// What Bevy's point and spot lights share: (colour, lumens, range m, shadow map).
fn parts(color: bevy::color::Color, lumens: f32, range: f32, shadows: bool) -> (Vec3, f32, f32, bool) {
    (linear(color), lumens, range, shadows)
}

/// A local light from Bevy's parts: lm / 4π cd per channel (Bevy's shader does the same for
/// points and spots) times the linear colour and `exposure`. Bevy's range window
/// `saturate(1 − (d²/r²)²)²` is the one the fog uses for its `range`.
fn local(
    kind: LightKind,
    p: (Vec3, f32, f32, bool),
    t: &GlobalTransform,
    m: &AtmosphereLight,
    e: f32,
) -> LocalLight {
    let (color, lumens, range, shadows) = p;
    LocalLight {
        kind,
        position: vec3(t.translation()),
        intensity: color * (lumens / (4.0 * std::f32::consts::PI) * e),
        range: Some(range),
        volumetric_scale: m.volumetric_scale,
        atmosphere: true,
        shadows,
        dimmed_by_medium: true,
    }
}

/// A Bevy point light as the fog's.
pub(crate) fn point_light(
    l: &PointLight,
    t: &GlobalTransform,
    m: &AtmosphereLight,
    exposure: f32,
) -> LocalLight {
    local(LightKind::Point, parts(l.color, l.intensity, l.range, l.shadow_maps_enabled), t, m, exposure)
}

/// A Bevy spot light, pointing along the transform's forward, Bevy's half-angles in degrees.
pub(crate) fn spot_light(
    l: &SpotLight,
    t: &GlobalTransform,
    m: &AtmosphereLight,
    exposure: f32,
) -> LocalLight {
    let outer = l.outer_angle.clamp(0.0, std::f32::consts::FRAC_PI_2 - 1e-3);
    let inner = l.inner_angle.clamp(0.0, outer);
    let kind = LightKind::Spot {
        direction: vec3(t.forward().as_vec3()),
        inner_angle_deg: inner.to_degrees(),
        outer_angle_deg: outer.to_degrees(),
    };
    local(kind, parts(l.color, l.intensity, l.range, l.shadow_maps_enabled), t, m, exposure)
}

/// A Bevy directional light (illuminance in lux, shining along the transform's forward)
/// as the fog's sun.
pub(crate) fn sun(l: &DirectionalLight, t: &GlobalTransform, m: &AtmosphereLight, exposure: f32) -> Sun {
    Sun {
        direction_to_sun: vec3(t.back().as_vec3()),
        illuminance: linear(l.color) * (l.illuminance * exposure * m.volumetric_scale),
        shadows: l.shadow_maps_enabled,
        dimmed_by_medium: true,
    }
}

/// A fog volume placed by its entity's transform: `local`'s centre and orientation are
/// taken in the entity's frame, its half-extents scaled by the entity's scale.
pub(crate) fn volume(local: &brume_data::FogVolume, t: &GlobalTransform) -> brume_data::FogVolume {
    let (scale, rotation, translation) = t.to_scale_rotation_translation();
    let r = Quat::from_array(rotation.to_array());
    let s = vec3(scale);
    let mut v = local.clone();
    v.center = vec3(translation) + r * (s * local.center);
    v.rotation = r * local.rotation;
    v.half_extents = local.half_extents * s.abs();
    v
}

/// Bevy's projection (wgpu clip space: y up) in Vulkan's clip space (y down), which
/// `brume_data::Camera::from_matrices` takes; wgpu draws with a flipped viewport, so
/// row 0 of the image is the top in both.
pub(crate) fn vulkan_projection(clip_from_view: BMat4) -> Mat4 {
    Mat4::from_diagonal(brume_data::glam::Vec4::new(1.0, -1.0, 1.0, 1.0)) * mat4(clip_from_view)
}
