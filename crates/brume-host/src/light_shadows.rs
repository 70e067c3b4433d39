//! Shadow-map faces for the scene's shadowed point and spot lights: six 90° cube faces
//! per point light, one perspective face per spot (its outer cone), each a reversed-Z,
//! infinite-far view from the light into its own square tile of one depth atlas.
use brume_fog::{FogScene, LightKind, LightShadowFace, LightShadows, MAX_LIGHT_SHADOW_FACES};
use glam::Vec3;

/// Tiles per row of the light shadow atlas.
pub const TILES_PER_ROW: u32 = 8;
/// Near distance of every face, metres: occluders closer to the light than this cast no shadow.
pub const NEAR: f32 = 0.05;

/// Whether `light` gets a shadow map: it lights the fog and casts shadows.
fn shadowed(light: &brume_fog::LocalLight) -> bool {
    light.shadows && light.atmosphere && light.volumetric_scale > 0.0 && light.intensity.max_element() > 0.0
}

/// How many faces the scene's shadowed lights need.
pub fn face_count(scene: &FogScene) -> u32 {
    scene
        .lights
        .iter()
        .filter(|l| shadowed(l))
        .map(|l| if matches!(l.kind, LightKind::Point) { 6 } else { 1 })
        .sum()
}

/// Rows of a reversed-Z, infinite-far view from `eye` along `fwd` with half-angle tangent `t`.
fn view_rows(eye: Vec3, fwd: Vec3, t: f32) -> [[f32; 4]; 4] {
    let helper = if fwd.y.abs() < 0.99 { Vec3::Y } else { Vec3::Z };
    let right = fwd.cross(helper).normalize();
    let up = right.cross(fwd);
    [
        (right / t).extend(-eye.dot(right) / t).to_array(),
        (-up / t).extend(eye.dot(up) / t).to_array(),
        [0.0, 0.0, 0.0, NEAR],
        fwd.extend(-eye.dot(fwd)).to_array(),
    ]
}

/// The faces of every shadowed light, tiles of `tile` texels laid out [`TILES_PER_ROW`]
/// to a row; `first_face` follows `scene.lights`.
pub fn faces(scene: &FogScene, tile: u32) -> LightShadows {
    let mut out = LightShadows::default();
    for light in &scene.lights {
        if !shadowed(light) || out.faces.len() >= MAX_LIGHT_SHADOW_FACES {
            out.first_face.push(None);
            continue;
        }
        let axes: Vec<(Vec3, f32)> = match &light.kind {
            LightKind::Point => {
                [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z].map(|a| (a, 1.0)).to_vec()
            }
            LightKind::Spot { direction, outer_angle_deg, .. } => {
                vec![(direction.normalize(), outer_angle_deg.to_radians().tan())]
            }
        };
        if out.faces.len() + axes.len() > MAX_LIGHT_SHADOW_FACES {
            out.first_face.push(None);
            continue;
        }
        out.first_face.push(Some(out.faces.len() as u32));
        for (fwd, t) in axes {
            let k = out.faces.len() as u32;
            out.faces.push(LightShadowFace {
                rows: view_rows(light.position, fwd, t),
                tile_origin: [(k % TILES_PER_ROW) * tile, (k / TILES_PER_ROW) * tile],
                tile_size: tile,
                near: NEAR,
            });
        }
    }
    out
}

/// Atlas size for `faces` tiles of `tile` texels.
pub fn atlas_size(faces: u32, tile: u32) -> [u32; 2] {
    [faces.clamp(1, TILES_PER_ROW) * tile, faces.div_ceil(TILES_PER_ROW).max(1) * tile]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    #[test]
    fn every_direction_lands_inside_the_face_its_major_axis_picks() {
        let rows = |a: Vec3| view_rows(Vec3::new(1.0, 2.0, 3.0), a, 1.0);
        let faces = [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z].map(rows);
        for v in [Vec3::new(3.0, 1.0, -2.0), Vec3::new(-0.2, 5.0, 4.9), Vec3::new(0.1, -0.3, -0.9)] {
            let m = v.abs();
            let f = if m.x >= m.y && m.x >= m.z {
                if v.x > 0.0 {
                    0
                } else {
                    1
                }
            } else if m.y >= m.z {
                if v.y > 0.0 {
                    2
                } else {
                    3
                }
            } else if v.z > 0.0 {
                4
            } else {
                5
            };
            let p = (Vec3::new(1.0, 2.0, 3.0) + v).extend(1.0);
            let r = faces[f];
            let clip = Vec4::new(
                Vec4::from(r[0]).dot(p),
                Vec4::from(r[1]).dot(p),
                Vec4::from(r[2]).dot(p),
                Vec4::from(r[3]).dot(p),
            );
            assert!((clip.w - m.max_element()).abs() < 1e-5, "{v:?}: w {}", clip.w);
            assert!(clip.x.abs() <= clip.w * 1.0001 && clip.y.abs() <= clip.w * 1.0001, "{v:?}: {clip:?}");
        }
    }
}
