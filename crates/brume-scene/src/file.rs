//! The file as serde sees it: every key optional unless the format requires it, unknown
//! keys rejected.
use serde::Deserialize;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub format: u32,
    pub camera: CameraFile,
    #[serde(default)]
    pub fog: FogFile,
    #[serde(default)]
    pub medium: MediumFile,
    pub sun: Option<SunFile>,
    #[serde(default)]
    pub ambient: AmbientFile,
    #[serde(default)]
    pub light: Vec<LightFile>,
    #[serde(default, rename = "box")]
    pub boxes: Vec<BoxFile>,
    #[serde(default)]
    pub mesh: Vec<MeshFile>,
    #[serde(default)]
    pub volume: Vec<VolumeFile>,
    /// Seconds: what the noise's wind moves with (FogScene::time).
    #[serde(default)]
    pub time: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    pub position: [f32; 3],
    pub look_at: [f32; 3],
    #[serde(default = "up")]
    pub up: [f32; 3],
    #[serde(default = "fov")]
    pub fov_y_deg: f32,
    #[serde(default = "near")]
    pub near: f32,
    #[serde(default = "width")]
    pub width: u32,
    #[serde(default = "height")]
    pub height: u32,
    pub motion: Option<CameraMotionFile>,
}

/// `camera.motion`: per frame.
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct CameraMotionFile {
    #[serde(default)]
    pub translate: [f32; 3],
    #[serde(default)]
    pub forward: f32,
    #[serde(default)]
    pub yaw_deg: f32,
}

/// `light[i].motion`: per frame.
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct LightMotionFile {
    #[serde(default)]
    pub translate: [f32; 3],
}
fn up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn fov() -> f32 {
    60.0
}
fn near() -> f32 {
    0.05
}
fn width() -> u32 {
    320
}
fn height() -> u32 {
    180
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct FogFile {
    /// `"ac4"`: AC4's choices as defaults (FogSettings::ac4); explicit keys override.
    pub preset: Option<String>,
    pub resolution: Option<[u32; 3]>,
    pub far: Option<f32>,
    pub depth_concentration: Option<f32>,
    pub esm_sharpness: Option<f32>,
    pub sun_shadow_filter: Option<String>,
    pub integration: Option<String>,
    pub lod_distance: Option<f32>,
    /// `false`, `true` (weight 0.9) or the largest history weight; absent: on, 0.9.
    pub temporal: Option<TemporalFile>,
    /// Half the froxel columns a frame under temporal reprojection; absent: on.
    pub checkerboard: Option<bool>,
    pub extinction_volume: Option<[u32; 3]>,
}

/// `fog.temporal`: on or off, or the history weight.
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(untagged)]
pub enum TemporalFile {
    On(bool),
    Weight(f32),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct BoundsFile {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct NoiseFile {
    #[serde(default)]
    pub amplitude: f32,
    pub frequency: Option<f32>,
    pub octaves: Option<u32>,
    #[serde(default)]
    pub wind: [f32; 3],
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct VolumeFile {
    /// "box", "sphere" or "ellipsoid".
    pub shape: String,
    pub center: [f32; 3],
    /// Box and ellipsoid.
    pub half_extents: Option<[f32; 3]>,
    /// Sphere.
    pub radius: Option<f32>,
    /// Euler angles about x, then y, then z, degrees.
    pub rotation_deg: Option<[f32; 3]>,
    pub scattering: Option<[f32; 3]>,
    pub absorption: Option<[f32; 3]>,
    pub anisotropy: Option<f32>,
    pub emission: Option<[f32; 3]>,
    pub edge_fade: Option<f32>,
    /// Raw little-endian f32 texels, x fastest, relative to the scene file.
    pub density_texture: Option<String>,
    pub density_size: Option<[u32; 3]>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct MediumFile {
    #[serde(default)]
    pub scattering: [f32; 3],
    #[serde(default)]
    pub absorption: [f32; 3],
    #[serde(default)]
    pub anisotropy: f32,
    pub bounds: Option<BoundsFile>,
    #[serde(default)]
    pub height_falloff: f32,
    #[serde(default)]
    pub base_height: f32,
    pub noise: Option<NoiseFile>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct SunFile {
    pub direction_to_sun: [f32; 3],
    pub illuminance: [f32; 3],
    // Flags left out take brume-fog's documented defaults (Sun::default()).
    pub shadows: Option<bool>,
    pub dimmed_by_medium: Option<bool>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct AmbientFile {
    #[serde(default)]
    pub radiance: [f32; 3],
    /// Sky radiance as 9 real SH coefficients (RGB each), FogScene::sky_sh's order.
    #[serde(default)]
    pub sh: Option<Vec<[f32; 3]>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    pub kind: String,
    pub position: [f32; 3],
    pub intensity: [f32; 3],
    pub range: Option<f32>,
    // Left out: brume-fog's LocalLight::default().
    pub atmosphere: Option<bool>,
    pub shadows: Option<bool>,
    pub dimmed_by_medium: Option<bool>,
    pub volumetric_scale: Option<f32>,
    pub direction: Option<[f32; 3]>,
    pub inner_angle_deg: Option<f32>,
    pub outer_angle_deg: Option<f32>,
    pub motion: Option<LightMotionFile>,
    pub follow_camera: Option<bool>,
    pub off_from_frame: Option<u32>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct BoxFile {
    pub min: [f32; 3],
    pub max: [f32; 3],
    #[serde(default = "grey")]
    pub albedo: [f32; 3],
}
fn grey() -> [f32; 3] {
    [0.5, 0.5, 0.5]
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    pub path: String,
    /// glTF: the file's first perspective camera is the view (overrides the [camera]'s
    /// position, look_at, up, fov_y_deg and near).
    #[serde(default)]
    pub camera: bool,
    #[serde(default = "grey")]
    pub albedo: [f32; 3],
}
