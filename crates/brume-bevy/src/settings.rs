//! The component a Bevy camera carries to get the fog.
use bevy::camera::Hdr;
use bevy::prelude::{Component, Entity, Query};
use brume_data::{glam::Vec3, FogSettings, Medium};

/// Froxel fog for this `Camera3d`. The camera also needs `Msaa::Off` (the fog reads one
/// depth sample a pixel) and HDR (the fog writes the linear colour target; `Hdr` is
/// required, so it is added). Light comes from Bevy's own lights flagged with
/// [`crate::AtmosphereLight`]; Bevy's exposure is applied to the fog as to surfaces.
#[derive(Component, Clone, Debug, Default)]
#[require(Hdr)]
pub struct FroxelFog {
    /// Froxel resolution, range, integration, temporal and the rest (brume_data's
    /// `FogSettings`, every field with its unit and default). The resolution is fixed
    /// while the camera lives; changing it rebuilds the plugin.
    pub settings: FogSettings,
    /// The global medium: σs, σa (1/m), g, height falloff. Default vacuum.
    pub medium: Medium,
    /// Uniform sky radiance in Bevy's photometric units, cd/m² (before exposure). Default 0.
    pub ambient: Vec3,
}

/// Gives a camera that just got [`FroxelFog`] the image usages the fog needs: its depth
/// sampled, its HDR colour written as a storage image. Warns when it has MSAA on.
pub(crate) fn prepare_fog_cameras(
    mut cameras: Query<
        (
            Entity,
            &mut bevy::camera::Camera3d,
            &mut bevy::camera::CameraMainTextureUsages,
            Option<&bevy::render::view::Msaa>,
        ),
        bevy::prelude::Added<FroxelFog>,
    >,
) {
    use bevy::render::render_resource::TextureUsages;
    for (entity, mut camera, mut usages, msaa) in &mut cameras {
        let depth = TextureUsages::from(camera.depth_texture_usages) | TextureUsages::TEXTURE_BINDING;
        camera.depth_texture_usages = depth.into();
        usages.0 |= TextureUsages::STORAGE_BINDING;
        if msaa.is_some_and(|m| *m != bevy::render::view::Msaa::Off) {
            bevy::log::warn!(
                "brume-bevy: camera {entity} has MSAA on; the fog needs Msaa::Off and stays off for it"
            );
        }
    }
}
