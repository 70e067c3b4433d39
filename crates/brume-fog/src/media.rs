//! The heterogeneous medium on the CPU side of a frame: which fog volumes reach the GPU
//! (those in the frustum, then those that can shade it from the sun), their records
//! camera-relative in f64, the noise lattice origin per octave, and the extinction volume's
//! placement (a grid aligned with the sun over the froxel frustum).
use crate::{FogScene, FogVolume, VolumeShape};
use glam::{DVec3, Mat3, Vec3};

/// `FogVolume` of fog_media.hlsli: eight float4s.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuVolume {
    /// The float4s in declaration order.
    pub data: [[f32; 4]; 8],
}

impl GpuVolume {
    /// Packs `v` relative to the camera at `eye` (f64, so a far-away scene keeps its
    /// digits); `first_texel` is where its density texture starts in the texel buffer.
    pub fn pack(v: &FogVolume, eye: DVec3, first_texel: Option<u32>) -> GpuVolume {
        let c = (v.center.as_dvec3() - eye).as_vec3();
        let r = Mat3::from_quat(v.rotation.normalize());
        // u_k = (R^T o)_k / h_k: row k is R's column k over h_k.
        let row = |k: usize| r.col(k) / v.half_extents[k];
        let shape = if v.shape == VolumeShape::Box { 0.0 } else { 1.0 };
        let n = v.density.as_ref().map(|t| t.size).unwrap_or([0; 3]);
        let first = first_texel.map(|f| f as f32).unwrap_or(-1.0);
        let v4 = |a: Vec3, w: f32| [a.x, a.y, a.z, w];
        GpuVolume {
            data: [
                v4(c, shape),
                v4(row(0), v.edge_fade),
                v4(row(1), v.anisotropy),
                v4(row(2), v.bounding_radius()),
                v4(v.scattering, first),
                v4(v.extinction(), n[0] as f32),
                v4(v.emission, n[1] as f32),
                [n[2] as f32, 0.0, 0.0, 0.0],
            ],
        }
    }
}

/// Where the extinction volume sits this frame (camera-relative).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtinctionGrid {
    /// The corner of texel (0, 0, 0), m.
    pub origin: Vec3,
    /// One texel along each axis, m; axis 2 points toward the sun.
    pub steps: [Vec3; 3],
    /// Texels along each axis.
    pub size: [u32; 3],
}

impl ExtinctionGrid {
    /// Rows taking a camera-relative position to a texture coordinate in [0, 1]³.
    pub fn rows(&self) -> [[f32; 4]; 3] {
        [0, 1, 2].map(|k| {
            let s = self.steps[k];
            let axis = s / (s.length_squared() * self.size[k] as f32);
            [axis.x, axis.y, axis.z, -self.origin.dot(axis)]
        })
    }
}

/// This frame's volumes on the GPU: indices into `FogScene::volumes`, those the camera sees
/// first (`visible` of them), then those that only shade the view from the sun.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VolumeSelection {
    /// Indices, visible ones first.
    pub indices: Vec<usize>,
    /// How many of `indices` are in the frustum.
    pub visible: usize,
}

/// Eye, (right, up, forward), (tan_x, tan_y), frustum offset.
type CameraFrame = (Vec3, (Vec3, Vec3, Vec3), (f32, f32), [f32; 2]);

fn camera_frame(scene: &FogScene) -> CameraFrame {
    let c = &scene.camera;
    (c.position, c.basis(), c.tan_half_fov(), c.offset)
}

/// Camera-relative corners of the froxel frustum: the eye and the four far corners.
fn frustum_points(scene: &FogScene) -> [Vec3; 5] {
    let (_, (right, up, fwd), (tx, ty), o) = camera_frame(scene);
    let far = scene.settings.far;
    let corner = |sx: f32, sy: f32| (fwd + right * (sx * tx + o[0]) + up * (sy * ty + o[1])) * far;
    [Vec3::ZERO, corner(-1.0, -1.0), corner(1.0, -1.0), corner(-1.0, 1.0), corner(1.0, 1.0)]
}

/// The sun-aligned basis (u, v, toward the sun) the extinction volume uses.
fn grid_basis(scene: &FogScene) -> [Vec3; 3] {
    let w = scene.sun.as_ref().map(|s| s.direction_to_sun.normalize()).unwrap_or(Vec3::Y);
    let helper = if w.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
    let u = w.cross(helper).normalize();
    let v = w.cross(u);
    [u, v, w]
}

/// Picks the volumes this frame needs and places the extinction volume.
pub fn select(scene: &FogScene, need_grid: bool) -> (VolumeSelection, Option<ExtinctionGrid>) {
    let (eye, basis, tan, offset) = camera_frame(scene);
    let visible = brume_data::visible_volumes(&scene.volumes, eye, basis, tan, offset, scene.settings.far);
    let mut sel = VolumeSelection { visible: visible.len(), indices: visible };
    if !need_grid {
        return (sel, None);
    }
    let axes = grid_basis(scene);
    let proj = |p: Vec3| Vec3::new(p.dot(axes[0]), p.dot(axes[1]), p.dot(axes[2]));
    let pts = frustum_points(scene).map(proj);
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    // Toward the sun: volumes whose bounding sphere lies over the frustum's footprint, and
    // the noise up to the top of a bounded medium (or one fog range above the frustum).
    let mut top = hi.z;
    for (i, v) in scene.volumes.iter().enumerate() {
        let c = proj(v.center - eye);
        let r = v.bounding_radius();
        let over =
            c.x + r >= lo.x && c.x - r <= hi.x && c.y + r >= lo.y && c.y - r <= hi.y && c.z + r >= lo.z;
        if over {
            top = top.max(c.z + r);
            if !sel.indices.contains(&i) {
                sel.indices.push(i);
            }
        }
    }
    if scene.medium.noise.is_on() {
        top = match scene.medium.bounds {
            Some(b) => {
                let corners = (0..8).map(|k| {
                    Vec3::new(
                        if k & 1 == 0 { b.min.x } else { b.max.x },
                        if k & 2 == 0 { b.min.y } else { b.max.y },
                        if k & 4 == 0 { b.min.z } else { b.max.z },
                    )
                });
                corners.map(|p| proj(p - eye).z).fold(top, f32::max)
            }
            None => top.max(hi.z + scene.settings.far),
        };
    }
    // At most four fog ranges deep, so one far volume cannot stretch the texels.
    let top = top.min(lo.z + 4.0 * scene.settings.far.max(hi.z - lo.z));
    let size = scene.settings.extinction_volume;
    let ext = Vec3::new(hi.x - lo.x, hi.y - lo.y, top - lo.z).max(Vec3::splat(1e-3));
    let steps = [0, 1, 2].map(|k| axes[k] * (ext[k] / size[k] as f32));
    let origin = axes[0] * lo.x + axes[1] * lo.y + axes[2] * lo.z;
    (sel, Some(ExtinctionGrid { origin, steps, size }))
}

/// Octave `o`'s lattice cell and fraction at the camera (see [`crate::Noise::lattice_origin`]).
pub fn noise_rows(scene: &FogScene) -> ([[u32; 4]; 8], [[f32; 4]; 8]) {
    let n = &scene.medium.noise;
    let mut cells = [[0u32; 4]; 8];
    let mut fracs = [[0.0f32; 4]; 8];
    if n.is_on() {
        for o in 0..n.octaves.min(8) {
            let (c, f) = n.lattice_origin(o, scene.camera.position, scene.time);
            cells[o as usize] = [c[0], c[1], c[2], 0];
            fracs[o as usize] = [f[0], f[1], f[2], 0.0];
        }
    }
    (cells, fracs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Medium, Noise, Sun};

    #[test]
    fn the_grid_covers_the_frustum_and_its_rows_invert_the_steps() {
        let scene = FogScene {
            medium: Medium { noise: Noise { amplitude: 0.5, ..Default::default() }, ..Default::default() },
            sun: Some(Sun { direction_to_sun: Vec3::new(0.3, 0.8, 0.2).normalize(), ..Default::default() }),
            ..Default::default()
        };
        let (_, grid) = select(&scene, true);
        let g = grid.unwrap();
        let rows = g.rows();
        let coord = |p: Vec3| {
            Vec3::from_array([0, 1, 2].map(|k| Vec3::from_slice(&rows[k][..3]).dot(p) + rows[k][3]))
        };
        for p in frustum_points(&scene) {
            let c = coord(p);
            assert!(c.cmpge(Vec3::splat(-1e-4)).all() && c.cmple(Vec3::splat(1.0 + 1e-4)).all(), "{c:?}");
        }
        let far = g.origin + g.steps[0] * 64.0 + g.steps[1] * 64.0 + g.steps[2] * 64.0;
        assert!((coord(far) - Vec3::ONE).length() < 1e-4);
        assert!(g.steps[2].normalize().dot(scene.sun.unwrap().direction_to_sun) > 0.999);
    }

    #[test]
    fn volumes_behind_the_camera_are_culled_but_sun_casters_kept() {
        // Behind the camera on the eye's ray toward the sun, and in front of it.
        let v = |y: f32, z: f32| FogVolume { center: Vec3::new(0.0, y, z), ..Default::default() };
        let scene = FogScene {
            volumes: vec![v(12.0, 16.0), v(5.0, -20.0)],
            sun: Some(Sun { direction_to_sun: Vec3::new(0.0, 0.6, 0.8), ..Default::default() }),
            ..Default::default()
        };
        let (sel, _) = select(&scene, false);
        assert_eq!(sel, VolumeSelection { indices: vec![1], visible: 1 });
        let (sel, _) = select(&scene, true);
        assert_eq!(sel.visible, 1);
        assert_eq!(sel.indices, vec![1, 0], "the volume behind, toward the sun, shades the view");
    }
}
