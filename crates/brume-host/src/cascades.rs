//! Sun cascades fitted to the fog range: split view depth practically (between uniform and
//! logarithmic), bound each slice of the frustum with a sphere, and project orthographically
//! along the sun with a depth range that covers the sphere and every occluder.
use brume_fog::{Camera, Cascade, ShadowCascades};
use glam::{Vec3, Vec4};

/// How many cascades the host renders.
pub const COUNT: usize = 4;

/// The cascades for `camera` over view depths [0, `far`], sun toward `to_sun`, geometry
/// within `scene_bounds`.
pub fn fit(camera: &Camera, far: f32, to_sun: Vec3, scene_bounds: (Vec3, Vec3)) -> ShadowCascades {
    let (right, up, fwd) = camera.basis();
    let (tx, ty) = camera.tan_half_fov();
    let near = camera.near.max(0.1).min(far * 0.5);
    let lambda = 0.75;
    let split = |i: usize| -> f32 {
        let s = i as f32 / COUNT as f32;
        lambda * near * (far / near).powf(s) + (1.0 - lambda) * (near + (far - near) * s)
    };
    let w = -to_sun.normalize();
    let helper = if w.y.abs() < 0.99 { Vec3::Y } else { Vec3::X };
    let u_axis = helper.cross(w).normalize();
    let v_axis = w.cross(u_axis);
    let (lo, hi) = scene_bounds;
    let box_corners: Vec<Vec3> = (0..8)
        .map(|k| {
            Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let mut cascades = Vec::new();
    for i in 0..COUNT {
        let z0 = if i == 0 { 0.0 } else { split(i) };
        let z1 = if i + 1 == COUNT { far } else { split(i + 1) };
        let corners: Vec<Vec3> = [z0, z1]
            .iter()
            .flat_map(|&z| {
                [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
                    .map(|(sx, sy)| camera.position + (fwd + right * (sx * tx) + up * (sy * ty)) * z)
            })
            .collect();
        let centre = corners.iter().copied().sum::<Vec3>() / corners.len() as f32;
        let radius = corners.iter().map(|c| c.distance(centre)).fold(0.0f32, f32::max).max(1e-3) * 1.02;
        let mut dmin = centre.dot(w) - radius;
        let mut dmax = centre.dot(w) + radius;
        for c in &box_corners {
            dmin = dmin.min(c.dot(w));
            dmax = dmax.max(c.dot(w));
        }
        let (dmin, dmax) = (dmin - 1.0, dmax + 1.0);
        let s = 0.5 / radius;
        let row =
            |axis: Vec3| Vec4::new(axis.x * s, axis.y * s, axis.z * s, 0.5 - centre.dot(axis) * s).to_array();
        let depth = 1.0 / (dmax - dmin);
        cascades.push(Cascade {
            rows: [
                row(u_axis),
                row(v_axis),
                Vec4::new(w.x * depth, w.y * depth, w.z * depth, -dmin * depth).to_array(),
            ],
            far: z1,
        });
    }
    ShadowCascades { cascades }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(c: &Cascade, p: Vec3) -> Vec3 {
        let p4 = p.extend(1.0);
        Vec3::new(Vec4::from(c.rows[0]).dot(p4), Vec4::from(c.rows[1]).dot(p4), Vec4::from(c.rows[2]).dot(p4))
    }

    #[test]
    fn every_fog_point_lands_inside_its_cascade_and_occluders_are_nearer_the_sun() {
        let cam = Camera {
            position: Vec3::new(0.0, 2.0, 0.0),
            look_at: Vec3::new(0.0, 2.0, -10.0),
            up: Vec3::Y,
            fov_y_deg: 60.0,
            near: 0.05,
            aspect: 16.0 / 9.0,
            ..Default::default()
        };
        let to_sun = Vec3::new(0.3, 0.8, -0.5).normalize();
        let cs = fit(&cam, 100.0, to_sun, (Vec3::new(-50.0, 0.0, -80.0), Vec3::new(50.0, 20.0, 0.0)));
        assert_eq!(cs.cascades.len(), COUNT);
        assert!(cs.cascades.windows(2).all(|w| w[0].far < w[1].far));
        let ray = cam.pixel_ray(3, 5, 32, 18);
        for z in [0.5f32, 5.0, 20.0, 60.0, 99.0] {
            let p = cam.position + ray * z;
            let c = cs.cascades.iter().find(|c| z <= c.far).unwrap();
            let s = apply(c, p);
            assert!(
                (0.0..=1.0).contains(&s.x) && (0.0..=1.0).contains(&s.y) && (0.0..=1.0).contains(&s.z),
                "{z}: {s:?}"
            );
            // A point between p and the sun is nearer the sun: smaller depth.
            assert!(apply(c, p + to_sun * 2.0).z < s.z);
        }
    }
}
