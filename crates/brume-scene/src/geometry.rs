//! Opaque geometry: boxes (kept exact for the reference's ray tests) and triangles.
use glam::Vec3;

/// An opaque axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxShape {
    /// Minimum corner, metres.
    pub min: Vec3,
    /// Maximum corner, metres.
    pub max: Vec3,
    /// Diffuse albedo, linear RGB in [0, 1].
    pub albedo: Vec3,
}

/// An opaque triangle (counter-clockwise seen from its front).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Corners, metres.
    pub v: [Vec3; 3],
    /// Diffuse albedo.
    pub albedo: Vec3,
}

impl Triangle {
    /// Unit geometric normal (zero for a degenerate triangle).
    pub fn normal(&self) -> Vec3 {
        (self.v[1] - self.v[0]).cross(self.v[2] - self.v[0]).normalize_or_zero()
    }
}

/// All opaque geometry of a scene.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// Boxes.
    pub boxes: Vec<BoxShape>,
    /// Triangles from meshes.
    pub triangles: Vec<Triangle>,
}

impl BoxShape {
    /// The 12 outward-facing triangles of the box.
    pub fn triangles(&self) -> Vec<Triangle> {
        let (a, b) = (self.min, self.max);
        let c = |x: bool, y: bool, z: bool| {
            Vec3::new(if x { b.x } else { a.x }, if y { b.y } else { a.y }, if z { b.z } else { a.z })
        };
        // Each face as 4 corners counter-clockwise seen from outside.
        let faces = [
            [c(true, false, false), c(true, true, false), c(true, true, true), c(true, false, true)], // +x
            [c(false, false, true), c(false, true, true), c(false, true, false), c(false, false, false)], // -x
            [c(false, true, false), c(false, true, true), c(true, true, true), c(true, true, false)], // +y
            [c(false, false, false), c(true, false, false), c(true, false, true), c(false, false, true)], // -y
            [c(false, false, true), c(true, false, true), c(true, true, true), c(false, true, true)], // +z
            [c(true, false, false), c(false, false, false), c(false, true, false), c(true, true, false)], // -z
        ];
        faces
            .iter()
            .flat_map(|f| {
                [
                    Triangle { v: [f[0], f[1], f[2]], albedo: self.albedo },
                    Triangle { v: [f[0], f[2], f[3]], albedo: self.albedo },
                ]
            })
            .collect()
    }
}

impl Geometry {
    /// Every triangle, boxes included (for rasterisation).
    pub fn all_triangles(&self) -> Vec<Triangle> {
        let mut t: Vec<Triangle> = self.boxes.iter().flat_map(|b| b.triangles()).collect();
        t.extend_from_slice(&self.triangles);
        t
    }

    /// Bounds of everything, or `None` when there is no geometry.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let points =
            self.boxes.iter().flat_map(|b| [b.min, b.max]).chain(self.triangles.iter().flat_map(|t| t.v));
        points.fold(None, |acc, p| match acc {
            None => Some((p, p)),
            Some((lo, hi)) => Some((lo.min(p), hi.max(p))),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn box_triangles_face_outward() {
        let b = BoxShape { min: Vec3::ZERO, max: Vec3::ONE, albedo: Vec3::ONE };
        let centre = Vec3::splat(0.5);
        let tris = b.triangles();
        assert_eq!(tris.len(), 12);
        for t in tris {
            let mid = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
            assert!(t.normal().dot(mid - centre) > 0.0, "{t:?}");
        }
    }
}
