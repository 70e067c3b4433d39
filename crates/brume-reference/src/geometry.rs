//! Exact ray tests against the scene's opaque geometry (boxes by slabs, triangles by
//! Möller–Trumbore, f64) through a bounding-volume hierarchy.
use brume_scene::Geometry;
use glam::DVec3;

#[derive(Clone, Copy, Debug)]
enum Prim {
    Box { min: DVec3, max: DVec3 },
    Tri { v0: DVec3, e1: DVec3, e2: DVec3 },
}

impl Prim {
    fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            Prim::Box { min, max } => (min, max),
            Prim::Tri { v0, e1, e2 } => {
                let (v1, v2) = (v0 + e1, v0 + e2);
                (v0.min(v1).min(v2), v0.max(v1).max(v2))
            }
        }
    }

    /// Hit distance in (t_min, t_max), if any.
    fn hit(&self, o: DVec3, d: DVec3, inv: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Prim::Box { min, max } => {
                let (t0, t1) = slab(o, inv, min, max);
                // Entering hit, or the exit when the origin is inside (then the ray is blocked at once).
                let t = if t0 > t_min { t0 } else { t1 };
                (t0 <= t1 && t > t_min && t < t_max).then_some(t)
            }
            Prim::Tri { v0, e1, e2 } => {
                let p = d.cross(e2);
                let det = e1.dot(p);
                if det.abs() < 1e-14 {
                    return None;
                }
                let inv_det = 1.0 / det;
                let s = o - v0;
                let u = s.dot(p) * inv_det;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let q = s.cross(e1);
                let v = d.dot(q) * inv_det;
                if v < 0.0 || u + v > 1.0 {
                    return None;
                }
                let t = e2.dot(q) * inv_det;
                (t > t_min && t < t_max).then_some(t)
            }
        }
    }
}

/// Entry and exit distances of the line o + t·d through a box (inv = 1/d).
pub fn slab(o: DVec3, inv: DVec3, min: DVec3, max: DVec3) -> (f64, f64) {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let (lo, hi) = ((min[a] - o[a]) * inv[a], (max[a] - o[a]) * inv[a]);
        // A zero direction component gives ±inf or NaN (0·inf) when the origin is on a face;
        // NaN-safe min/max keep the other axes' answer.
        let (lo, hi) = if lo.is_nan() || hi.is_nan() {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (lo.min(hi), lo.max(hi))
        };
        t0 = t0.max(lo);
        t1 = t1.min(hi);
    }
    (t0, t1)
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: DVec3,
    max: DVec3,
    /// Leaf: first primitive and count; inner: left child index (right = left + 1) and 0.
    first: u32,
    count: u32,
}

/// A bounding-volume hierarchy over boxes and triangles.
pub struct Bvh {
    nodes: Vec<Node>,
    prims: Vec<Prim>,
}

const LEAF: usize = 4;

impl Bvh {
    /// Builds the hierarchy (median split on the longest axis of the centroids).
    pub fn new(geometry: &Geometry) -> Bvh {
        let mut prims: Vec<Prim> = geometry
            .boxes
            .iter()
            .map(|b| Prim::Box { min: b.min.as_dvec3(), max: b.max.as_dvec3() })
            .collect();
        for t in &geometry.triangles {
            let v0 = t.v[0].as_dvec3();
            prims.push(Prim::Tri { v0, e1: t.v[1].as_dvec3() - v0, e2: t.v[2].as_dvec3() - v0 });
        }
        let mut bvh = Bvh { nodes: Vec::new(), prims };
        if !bvh.prims.is_empty() {
            bvh.nodes.push(Node { min: DVec3::ZERO, max: DVec3::ZERO, first: 0, count: 0 });
            let n = bvh.prims.len();
            bvh.build(0, 0, n);
        }
        bvh
    }

    fn build(&mut self, node: usize, start: usize, end: usize) {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (mut clo, mut chi) = (lo, hi);
        for p in &self.prims[start..end] {
            let (a, b) = p.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
            let c = 0.5 * (a + b);
            clo = clo.min(c);
            chi = chi.max(c);
        }
        self.nodes[node].min = lo;
        self.nodes[node].max = hi;
        if end - start <= LEAF {
            self.nodes[node].first = start as u32;
            self.nodes[node].count = (end - start) as u32;
            return;
        }
        let ext = chi - clo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        self.prims[start..end].select_nth_unstable_by(mid - start, |a, b| {
            let ca = a.bounds().0[axis] + a.bounds().1[axis];
            let cb = b.bounds().0[axis] + b.bounds().1[axis];
            ca.total_cmp(&cb)
        });
        let left = self.nodes.len();
        self.nodes.push(Node { min: DVec3::ZERO, max: DVec3::ZERO, first: 0, count: 0 });
        self.nodes.push(Node { min: DVec3::ZERO, max: DVec3::ZERO, first: 0, count: 0 });
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        self.build(left, start, mid);
        self.build(left + 1, mid, end);
    }

    fn traverse(&self, o: DVec3, d: DVec3, t_min: f64, mut t_max: f64, any: bool) -> Option<f64> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = d.recip();
        let mut best = None;
        let mut stack = [0u32; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = self.nodes[stack[sp] as usize];
            let (t0, t1) = slab(o, inv, node.min, node.max);
            if t0 > t1 || t1 < t_min || t0 > t_max {
                continue;
            }
            if node.count > 0 {
                for p in &self.prims[node.first as usize..(node.first + node.count) as usize] {
                    if let Some(t) = p.hit(o, d, inv, t_min, t_max) {
                        if any {
                            return Some(t);
                        }
                        t_max = t;
                        best = Some(t);
                    }
                }
            } else if sp + 2 <= stack.len() {
                stack[sp] = node.first;
                stack[sp + 1] = node.first + 1;
                sp += 2;
            }
        }
        best
    }

    /// Distance to the first surface along o + t·d (d unit), t in (t_min, t_max).
    pub fn closest_hit(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
        self.traverse(o, d, t_min, t_max, false)
    }

    /// Whether anything blocks o + t·d for t in (t_min, t_max).
    pub fn occluded(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> bool {
        self.traverse(o, d, t_min, t_max, true).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brume_scene::{BoxShape, Triangle};
    use glam::Vec3;

    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut g = Geometry::default();
        g.boxes.push(BoxShape {
            min: Vec3::new(-1.0, 0.0, -6.0),
            max: Vec3::new(1.0, 2.0, -5.0),
            albedo: Vec3::ONE,
        });
        // A grid of triangles as a ground.
        for i in 0..30 {
            for j in 0..30 {
                let (x, z) = (i as f32 - 15.0, -(j as f32));
                g.triangles.push(Triangle {
                    v: [Vec3::new(x, 0.0, z), Vec3::new(x + 1.0, 0.0, z), Vec3::new(x, 0.0, z - 1.0)],
                    albedo: Vec3::ONE,
                });
                g.triangles.push(Triangle {
                    v: [
                        Vec3::new(x + 1.0, 0.0, z),
                        Vec3::new(x + 1.0, 0.0, z - 1.0),
                        Vec3::new(x, 0.0, z - 1.0),
                    ],
                    albedo: Vec3::ONE,
                });
            }
        }
        let bvh = Bvh::new(&g);
        let brute = Bvh {
            nodes: vec![Node {
                min: DVec3::splat(-1e9),
                max: DVec3::splat(1e9),
                first: 0,
                count: bvh.prims.len() as u32,
            }],
            prims: bvh.prims.clone(),
        };
        let o = DVec3::new(0.1, 1.5, 0.3);
        for k in 0..200 {
            let a = k as f64 * 0.1;
            let d = DVec3::new(a.sin() * 0.7, -0.3 - 0.2 * (a * 1.3).cos(), -1.0).normalize();
            assert_eq!(bvh.closest_hit(o, d, 0.0, 1e9), brute.closest_hit(o, d, 0.0, 1e9), "ray {k}");
        }
        // Straight ahead hits the box face at z = -5.
        let t = bvh.closest_hit(DVec3::new(0.0, 1.0, 0.0), DVec3::NEG_Z, 0.0, 1e9).unwrap();
        assert!((t - 5.0).abs() < 1e-12);
        assert!(bvh.occluded(DVec3::new(0.0, 1.0, -3.0), DVec3::NEG_Z, 0.0, f64::INFINITY));
        assert!(!bvh.occluded(DVec3::new(0.0, 1.0, -3.0), DVec3::Y, 0.0, f64::INFINITY));
    }
}
