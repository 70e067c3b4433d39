//! The medium along a ray, exactly: where the ray is inside it, its optical depth between
//! two points (closed form for exponential height falloff), the inverse of that, and the
//! sun's transmittance from a point. Same model as the GPU path: per-channel σs, σa,
//! optional bounds (vacuum outside), density × e^(−b (y − base)).
use crate::closed_form::one_minus_exp_over_x;
use crate::geometry::slab;
use brume_data::Medium;
use glam::DVec3;

/// The medium in f64.
#[derive(Clone, Debug)]
pub struct MediumModel {
    /// σs per channel, 1/m, at relative density 1.
    pub sigma_s: [f64; 3],
    /// σt per channel.
    pub sigma_t: [f64; 3],
    /// Bounds, if any.
    pub bounds: Option<(DVec3, DVec3)>,
    /// Height falloff b, 1/m.
    pub falloff: f64,
    /// Base height, m.
    pub base: f64,
}

impl MediumModel {
    /// From the scene's medium.
    pub fn new(m: &Medium) -> MediumModel {
        // σt = σs + σa summed in f64, not the f32 sum.
        let t = m.scattering.as_dvec3() + m.absorption.as_dvec3();
        MediumModel {
            sigma_s: m.scattering.as_dvec3().into(),
            sigma_t: t.into(),
            bounds: m.bounds.map(|b| (b.min.as_dvec3(), b.max.as_dvec3())),
            falloff: m.height_falloff as f64,
            base: m.base_height as f64,
        }
    }

    /// Relative density at height y (inside the medium). The exponent is capped at 600
    /// (density 1e260): far below the base of a height fog the density would overflow to
    /// inf and turn the quadrature into inf·0 = NaN, while any optical depth past 745
    /// already gives a transmittance of exactly 0 in f64, so the cap changes no answer.
    pub fn density(&self, y: f64) -> f64 {
        (-self.falloff * (y - self.base)).min(600.0).exp()
    }

    /// Whether the medium has any extinction at all.
    pub fn is_empty(&self) -> bool {
        self.sigma_t.iter().all(|&s| s == 0.0)
    }

    /// The part of [t0, t1] of the ray o + t·d that lies inside the medium.
    pub fn segment(&self, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
        let (a, b) = match self.bounds {
            Some((lo, hi)) => slab(o, d.recip(), lo, hi),
            None => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let (a, b) = (a.max(t0), b.min(t1));
        (a < b).then_some((a, b))
    }

    /// Optical depth of channel c from point p along unit direction d over length x, with
    /// p and p + x·d inside the medium.
    pub fn optical_depth(&self, c: usize, p: DVec3, d: DVec3, x: f64) -> f64 {
        self.optical_depth_for(self.sigma_t[c], p, d, x)
    }

    /// Optical depth for an extinction `sigma` at density 1.
    pub fn optical_depth_for(&self, sigma: f64, p: DVec3, d: DVec3, x: f64) -> f64 {
        // Capped like the density (e^-1e300 is as 0 as e^-inf, without the NaNs inf brings).
        (sigma * self.density(p.y) * x * one_minus_exp_over_x(self.falloff * d.y * x)).min(1e300)
    }

    /// Length x such that optical_depth(c, p, d, x) = tau (the inverse, exact).
    pub fn length_for_depth(&self, c: usize, p: DVec3, d: DVec3, tau: f64) -> f64 {
        self.length_for_depth_of(self.sigma_t[c], p, d, tau)
    }

    /// The inverse of [`MediumModel::optical_depth_for`].
    pub fn length_for_depth_of(&self, sigma: f64, p: DVec3, d: DVec3, tau: f64) -> f64 {
        let a = sigma * self.density(p.y);
        let k = self.falloff * d.y;
        let r = tau * k / a;
        if r.abs() < 1e-12 {
            tau / a * (1.0 + 0.5 * r)
        } else {
            -(-r).ln_1p() / k
        }
    }

    /// Optical depth of channel c along the straight segment from `a` to `b` (either end
    /// may lie outside the bounds): the part inside the medium, in closed form.
    pub fn optical_depth_between(&self, c: usize, a: DVec3, b: DVec3) -> f64 {
        if self.sigma_t[c] == 0.0 {
            return 0.0;
        }
        let len = (b - a).length();
        if len == 0.0 {
            return 0.0;
        }
        let d = (b - a) / len;
        match self.segment(a, d, 0.0, len) {
            Some((t0, t1)) => self.optical_depth(c, a + d * t0, d, t1 - t0),
            None => 0.0,
        }
    }

    /// Transmittance of the medium from p (inside it) toward the sun `l`, per channel.
    pub fn sun_transmittance(&self, p: DVec3, l: DVec3) -> [f64; 3] {
        let path = match self.bounds {
            Some((lo, hi)) => slab(p, l.recip(), lo, hi).1.max(0.0),
            None => f64::INFINITY,
        };
        let mut out = [0.0; 3];
        for (c, o) in out.iter_mut().enumerate() {
            if self.sigma_t[c] == 0.0 {
                *o = 1.0;
                continue;
            }
            let tau = if path.is_finite() {
                self.optical_depth(c, p, l, path)
            } else if self.falloff * l.y > 0.0 {
                self.sigma_t[c] * self.density(p.y) / (self.falloff * l.y)
            } else {
                f64::INFINITY
            };
            *o = (-tau).exp();
        }
        out
    }

    /// Distances along o + t·d (t in (t0, t1)) where the sun's exit face of the bounds
    /// changes: there the sun's path length has a kink.
    pub fn sun_breakpoints(&self, o: DVec3, d: DVec3, l: DVec3, t0: f64, t1: f64) -> Vec<f64> {
        let Some((lo, hi)) = self.bounds else { return Vec::new() };
        // Exit distance along l through the face of axis k: (face_k − o_k − t d_k) / l_k.
        let lines: Vec<(f64, f64)> = (0..3)
            .filter(|&k| l[k].abs() > 1e-15)
            .map(|k| {
                let face = if l[k] > 0.0 { hi[k] } else { lo[k] };
                ((face - o[k]) / l[k], -d[k] / l[k])
            })
            .collect();
        let mut out = Vec::new();
        for i in 0..lines.len() {
            for j in i + 1..lines.len() {
                let (a1, b1) = lines[i];
                let (a2, b2) = lines[j];
                if (b1 - b2).abs() > 1e-15 {
                    let t = (a2 - a1) / (b1 - b2);
                    if t > t0 && t < t1 {
                        out.push(t);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_undoes_optical_depth() {
        let m = MediumModel {
            sigma_s: [0.01; 3],
            sigma_t: [0.02, 0.05, 0.1],
            bounds: None,
            falloff: 0.15,
            base: 1.0,
        };
        let p = DVec3::new(0.0, 3.0, 0.0);
        for d in [DVec3::new(0.0, 0.6, -0.8), DVec3::new(0.0, -0.6, -0.8), DVec3::NEG_Z] {
            for x in [1e-6, 0.5, 20.0] {
                for c in 0..3 {
                    let tau = m.optical_depth(c, p, d, x);
                    let back = m.length_for_depth(c, p, d, tau);
                    assert!((back - x).abs() / x < 1e-10, "{d:?} {x} {back}");
                }
            }
        }
    }
}
