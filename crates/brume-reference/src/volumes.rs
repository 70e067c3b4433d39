//! Local fog volumes in f64: each volume's own frame, its density (shape, edge fade,
//! density texture) and, along a ray, every distance where that density is not smooth
//! (surface, start of the fade, texel-centre planes), found exactly.
// Per-channel arithmetic indexes several arrays with one channel index.
#![allow(clippy::needless_range_loop)]
use brume_data::{FogVolume, VolumeShape};
use glam::{DQuat, DVec3};

/// One volume in f64.
#[derive(Clone, Debug)]
pub struct VolumeModel {
    /// Box or ellipsoid.
    pub shape: VolumeShape,
    center: DVec3,
    inv_rotation: DQuat,
    inv_half: DVec3,
    /// Bounding sphere radius, m.
    pub radius: f64,
    /// σs per channel at density 1.
    pub sigma_s: [f64; 3],
    /// σt per channel at density 1.
    pub sigma_t: [f64; 3],
    /// Emission per channel at density 1, W/(m³ sr).
    pub emission: [f64; 3],
    /// Henyey-Greenstein g.
    pub g: f64,
    fade: f64,
    texture: Option<([usize; 3], Vec<f64>)>,
}

fn smoothstep01(e: f64, x: f64) -> f64 {
    if e <= 0.0 {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    let t = (x / e).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl VolumeModel {
    /// From the scene's volume.
    pub fn new(v: &FogVolume) -> VolumeModel {
        let s = v.scattering.as_dvec3();
        let t = s + v.absorption.as_dvec3();
        VolumeModel {
            shape: v.shape,
            center: v.center.as_dvec3(),
            inv_rotation: v.rotation.as_dquat().normalize().inverse(),
            inv_half: v.half_extents.as_dvec3().recip(),
            radius: v.bounding_radius() as f64,
            sigma_s: s.into(),
            sigma_t: t.into(),
            emission: v.emission.as_dvec3().into(),
            g: v.anisotropy as f64,
            fade: v.edge_fade as f64,
            texture: v
                .density
                .as_ref()
                .map(|d| (d.size.map(|n| n as usize), d.texels.iter().map(|&x| x as f64).collect())),
        }
    }

    /// Centre, m.
    pub fn center(&self) -> DVec3 {
        self.center
    }

    /// Local coordinates of world point p (the volume is |u_k| ≤ 1 or |u| ≤ 1).
    pub fn local(&self, p: DVec3) -> DVec3 {
        (self.inv_rotation * (p - self.center)) * self.inv_half
    }

    /// Relative density at p: 0 outside, the edge fade, times the texture.
    pub fn density(&self, p: DVec3) -> f64 {
        if (p - self.center).length_squared() > self.radius * self.radius * 1.0000001 {
            return 0.0;
        }
        let u = self.local(p);
        let shape = match self.shape {
            VolumeShape::Box => {
                if u.abs().max_element() >= 1.0 {
                    return 0.0;
                }
                (0..3).map(|k| smoothstep01(self.fade, 1.0 - u[k].abs())).product::<f64>()
            }
            VolumeShape::Ellipsoid => {
                let r = u.length();
                if r >= 1.0 {
                    return 0.0;
                }
                smoothstep01(self.fade, 1.0 - r)
            }
        };
        match &self.texture {
            Some((n, texels)) => shape * trilinear(*n, texels, u),
            None => shape,
        }
    }

    /// Distances t in (t0, t1) along o + t·d where the density has a kink or a jump.
    pub fn breakpoints(&self, o: DVec3, d: DVec3, t0: f64, t1: f64, out: &mut Vec<f64>) {
        // Bounding sphere first: most rays miss most volumes.
        let oc = o - self.center;
        let b = oc.dot(d);
        let c = oc.length_squared() - self.radius * self.radius;
        let dd = d.length_squared();
        if b * b - dd * c < 0.0 {
            return;
        }
        let lo = self.local(o);
        let ld = (self.inv_rotation * d) * self.inv_half;
        let mut push = |t: f64| {
            if t > t0 && t < t1 && t.is_finite() {
                out.push(t);
            }
        };
        match self.shape {
            VolumeShape::Box => {
                let mut levels = vec![1.0, 1.0 - self.fade];
                if let Some((n, _)) = &self.texture {
                    for k in 0..3 {
                        // Texel-centre planes of axis k: u = 2 (i + ½) / n − 1.
                        for i in 0..n[k] {
                            let u = 2.0 * (i as f64 + 0.5) / n[k] as f64 - 1.0;
                            if ld[k] != 0.0 {
                                push((u - lo[k]) / ld[k]);
                            }
                        }
                    }
                }
                levels.dedup();
                for k in 0..3 {
                    if ld[k] == 0.0 {
                        continue;
                    }
                    for &l in &levels {
                        push((l - lo[k]) / ld[k]);
                        push((-l - lo[k]) / ld[k]);
                    }
                }
            }
            VolumeShape::Ellipsoid => {
                for r in [1.0, 1.0 - self.fade] {
                    // |lo + t ld|² = r²
                    let a = ld.length_squared();
                    let b = lo.dot(ld);
                    let c = lo.length_squared() - r * r;
                    let disc = b * b - a * c;
                    if disc > 0.0 && a > 0.0 {
                        let s = disc.sqrt();
                        push((-b - s) / a);
                        push((-b + s) / a);
                    }
                }
            }
        }
    }
}

impl VolumeModel {
    /// Distances in (t0, t1) along o + t·d where the exit face of a box toward direction
    /// `l` changes: there the path length toward `l` inside the box has a kink.
    pub fn exit_face_breakpoints(&self, o: DVec3, d: DVec3, l: DVec3, t0: f64, t1: f64, out: &mut Vec<f64>) {
        if self.shape != VolumeShape::Box {
            return;
        }
        let lo = self.local(o);
        let ld = (self.inv_rotation * d) * self.inv_half;
        let ll = (self.inv_rotation * l) * self.inv_half;
        // Exit parameter through the face of axis k: (±1 − lo_k − t ld_k) / ll_k.
        let lines: Vec<(f64, f64)> = (0..3)
            .filter(|&k| ll[k].abs() > 1e-15)
            .map(|k| {
                let face = if ll[k] > 0.0 { 1.0 } else { -1.0 };
                ((face - lo[k]) / ll[k], -ld[k] / ll[k])
            })
            .collect();
        for i in 0..lines.len() {
            for j in i + 1..lines.len() {
                let ((a1, b1), (a2, b2)) = (lines[i], lines[j]);
                if (b1 - b2).abs() > 1e-15 {
                    let t = (a2 - a1) / (b1 - b2);
                    if t > t0 && t < t1 {
                        out.push(t);
                    }
                }
            }
        }
    }
}

/// Trilinear read of texel-centred values at local position u ∈ [−1, 1]³, clamped edges.
fn trilinear(n: [usize; 3], texels: &[f64], u: DVec3) -> f64 {
    let mut i0 = [0usize; 3];
    let mut frac = [0.0f64; 3];
    for k in 0..3 {
        let x = ((u[k] + 1.0) * 0.5 * n[k] as f64 - 0.5).clamp(0.0, (n[k] - 1) as f64);
        let f = x.floor();
        i0[k] = (f as usize).min(n[k] - 1);
        frac[k] = x - f;
    }
    let at = |x: usize, y: usize, z: usize| texels[x + n[0] * (y + n[1] * z)];
    let mut sum = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { frac[0] } else { 1.0 - frac[0] })
                    * (if dy == 1 { frac[1] } else { 1.0 - frac[1] })
                    * (if dz == 1 { frac[2] } else { 1.0 - frac[2] });
                if w > 0.0 {
                    let x = (i0[0] + dx).min(n[0] - 1);
                    let y = (i0[1] + dy).min(n[1] - 1);
                    let z = (i0[2] + dz).min(n[2] - 1);
                    sum += w * at(x, y, z);
                }
            }
        }
    }
    sum
}
