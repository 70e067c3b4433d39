//! A Brume scene file as Bevy entities: its boxes and meshes as one Bevy mesh, its
//! lights as Bevy's own `PointLight`/`SpotLight`/`DirectionalLight` flagged with
//! [`AtmosphereLight`], its fog volumes as [`LocalFogVolume`], its camera as a `Camera3d`
//! with [`FroxelFog`]. The units go back through Bevy's (lumens, lux, the exposure), so
//! the fog Bevy renders is the fog `brume render` renders of the same file.
use crate::{AtmosphereLight, FroxelFog, LocalFogVolume};
use bevy::asset::RenderAssetUsages;
use bevy::camera::{Exposure, RenderTarget};
use bevy::light::{CascadeShadowConfigBuilder, DirectionalLight, PointLight, SpotLight};
use bevy::math::Vec3 as BVec3;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::view::Msaa;
use brume_data::LightKind;

/// Bevy's `Exposure` whose multiplier is 1: the fog's numbers come out unscaled.
pub const UNIT_EXPOSURE: Exposure = Exposure { ev100: -0.263_034_4 };

fn bvec(v: brume_data::glam::Vec3) -> BVec3 {
    BVec3::from_array(v.to_array())
}

/// (linear colour with max channel 1, that max) of a per-channel quantity.
fn split(v: brume_data::glam::Vec3) -> (Color, f32) {
    let m = v.max_element();
    if m <= 0.0 {
        return (Color::BLACK, 0.0);
    }
    (Color::linear_rgb(v.x / m, v.y / m, v.z / m), m)
}

/// What [`spawn`] makes of the file.
pub struct SpawnOptions {
    /// Where the camera renders.
    pub target: Option<RenderTarget>,
    /// The camera's exposure (Bevy's; lights are scaled so the fog is the file's).
    pub exposure: Exposure,
    /// Surfaces black and unlit: the composite is then the fog's S alone.
    pub black_surfaces: bool,
    /// The camera's tone mapping (`None` keeps the linear composite).
    pub tonemapping: bevy::core_pipeline::tonemapping::Tonemapping,
    /// Put [`FroxelFog`] on the camera (false: Bevy alone, for comparison).
    pub fog: bool,
}

/// Spawns the scene; returns the camera entity.
pub fn spawn(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    scene: &brume_scene::Scene,
    opts: SpawnOptions,
) -> Entity {
    let fog = &scene.fog;
    let e = opts.exposure.exposure();
    // Geometry: every triangle (boxes included) in one flat-shaded mesh, albedo as colour.
    let mut tris = scene.geometry.triangles.clone();
    for b in &scene.geometry.boxes {
        tris.extend(b.triangles());
    }
    let (mut pos, mut nrm, mut col) = (Vec::new(), Vec::new(), Vec::new());
    for t in &tris {
        let n = t.normal();
        for v in t.v {
            pos.push(v.to_array());
            nrm.push(n.to_array());
            col.push([t.albedo.x, t.albedo.y, t.albedo.z, 1.0]);
        }
    }
    let count = pos.len() as u32;
    let mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD)
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, nrm)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, col)
        .with_inserted_indices(Indices::U32((0..count).collect()));
    let material = if opts.black_surfaces {
        StandardMaterial { base_color: Color::BLACK, unlit: true, ..default() }
    } else {
        StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.9,
            reflectance: 0.1,
            ..default()
        }
    };
    if count > 0 {
        commands.spawn((
            Mesh3d(meshes.add(mesh)),
            MeshMaterial3d(materials.add(material)),
            Transform::IDENTITY,
        ));
    }
    if let Some(sun) = &fog.sun {
        let (color, lux) = split(sun.illuminance / e);
        let to_sun = bvec(sun.direction_to_sun);
        commands.spawn((
            DirectionalLight { color, illuminance: lux, shadow_maps_enabled: sun.shadows, ..default() },
            Transform::from_translation(to_sun).looking_at(BVec3::ZERO, BVec3::Y),
            CascadeShadowConfigBuilder { maximum_distance: fog.settings.far, ..default() }.build(),
            AtmosphereLight::default(),
        ));
    }
    for l in &fog.lights {
        if !l.atmosphere {
            continue;
        }
        let (color, cd) = split(l.intensity / e);
        let lumens = cd * 4.0 * std::f32::consts::PI;
        let range = l.range.unwrap_or(1000.0);
        let marker = AtmosphereLight { volumetric_scale: l.volumetric_scale };
        let at = bvec(l.position);
        match l.kind {
            LightKind::Point => {
                commands.spawn((
                    PointLight {
                        color,
                        intensity: lumens,
                        range,
                        shadow_maps_enabled: l.shadows,
                        ..default()
                    },
                    Transform::from_translation(at),
                    marker,
                ));
            }
            LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } => {
                commands.spawn((
                    SpotLight {
                        color,
                        intensity: lumens,
                        range,
                        inner_angle: inner_angle_deg.to_radians(),
                        outer_angle: outer_angle_deg.to_radians(),
                        shadow_maps_enabled: l.shadows,
                        ..default()
                    },
                    Transform::from_translation(at).looking_to(bvec(direction), BVec3::Y),
                    marker,
                ));
            }
        }
    }
    for v in &fog.volumes {
        commands.spawn((LocalFogVolume(v.clone()), Transform::IDENTITY));
    }
    let c = &fog.camera;
    let mut camera = commands.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: c.fov_y_deg.to_radians(),
            near: c.near,
            ..default()
        }),
        Transform::from_translation(bvec(c.position)).looking_at(bvec(c.look_at), bvec(c.up)),
        Msaa::Off,
        opts.exposure,
        opts.tonemapping,
    ));
    if opts.fog {
        camera.insert(FroxelFog {
            settings: fog.settings.clone(),
            medium: fog.medium.clone(),
            ambient: fog.ambient / e,
        });
    }
    let (color, brightness) = split(fog.ambient / e);
    camera.insert(bevy::light::AmbientLight { color, brightness, ..default() });
    if let Some(t) = opts.target {
        camera.insert(t);
    }
    camera.id()
}
