//! What the host tells the plugin about its shadow maps each frame: the sun's cascades
//! and the faces of the local lights' shadow maps.

/// One sun cascade as the host rendered it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cascade {
    /// Rows of the affine map world → (u, v, light depth), each in [0, 1] inside the
    /// cascade (u across its tile, v down, depth 0 nearest the sun).
    pub rows: [[f32; 4]; 3],
    /// View depth (m) where this cascade stops being used.
    pub far: f32,
}

/// The host's sun cascades for this frame (up to 4; empty: no sun shadows).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowCascades {
    /// Nearest first.
    pub cascades: Vec<Cascade>,
}

/// Most light shadow-map faces per frame: 6 per shadowed point light, 1 per spot.
pub const MAX_LIGHT_SHADOW_FACES: usize = 96;

/// One face of a local light's shadow map: a reversed-Z, infinite-far perspective view
/// from the light (clip = rows · (p, 1), depth = near / distance along the face's axis)
/// rendered into a square tile of the host's light shadow atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightShadowFace {
    /// World → clip rows (x right, y down in the tile, z = near, w = distance along the axis).
    pub rows: [[f32; 4]; 4],
    /// Top-left texel of the tile in the atlas.
    pub tile_origin: [u32; 2],
    /// Tile side, texels.
    pub tile_size: u32,
    /// The projection's near distance, metres (the z row's constant).
    pub near: f32,
}

/// The host's local-light shadow maps for this frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightShadows {
    /// Every face, in the order the lights own them.
    pub faces: Vec<LightShadowFace>,
    /// Per light of the scene (same index as `FogScene::lights`): its first face, if it
    /// has a shadow map. A point light owns 6 faces (+x, −x, +y, −y, +z, −z), a spot 1.
    pub first_face: Vec<Option<u32>>,
}

/// All the shadow information of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameShadows {
    /// The sun's cascades.
    pub cascades: ShadowCascades,
    /// The local lights' shadow maps.
    pub lights: LightShadows,
}

impl LightShadowFace {
    /// The five float4s the shaders read (fog_light_shadow.hlsli).
    pub fn packed(&self) -> [[f32; 4]; 5] {
        let [r0, r1, r2, r3] = self.rows;
        [
            r0,
            r1,
            r2,
            r3,
            [self.tile_origin[0] as f32, self.tile_origin[1] as f32, self.tile_size as f32, self.near],
        ]
    }
}
