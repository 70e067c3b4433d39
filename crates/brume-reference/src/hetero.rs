//! A medium that is not one closed form: the global medium with density noise, plus local
//! fog volumes. Everything here is numerical quadrature over pieces cut at every place the
//! density is not smooth — volume surfaces, fade starts, texel-centre planes, and every
//! lattice plane of the finest noise octave (inside one lattice cell of every octave the
//! noise along a line is a polynomial of degree 16, so Gauss–Legendre on such a piece is
//! all but exact) — with panels of optical depth at most 0.5 on the camera ray. The
//! noise-free global medium keeps its closed forms, and only what noise and volumes add on
//! top is integrated numerically (so a long unbounded sun path costs nothing extra where
//! there is no noise).
// Per-channel arithmetic indexes several arrays with one channel index.
#![allow(clippy::needless_range_loop)]
use crate::medium::MediumModel;
use crate::noise;
use crate::quadrature::gauss_legendre;
use crate::volumes::VolumeModel;
use brume_data::{FogScene, Noise};
use glam::DVec3;

/// The heterogeneous medium.
#[derive(Clone, Debug)]
pub struct HeteroMedium {
    /// The global medium without its noise (closed forms).
    pub global: MediumModel,
    /// Its Henyey-Greenstein g.
    pub global_g: f64,
    noise: Option<Noise>,
    time: f64,
    /// The local volumes.
    pub volumes: Vec<VolumeModel>,
    /// Longest panel, m (a cap: the lattice cuts already keep pieces within one cell).
    pub max_step: f64,
    /// Cells per metre of the finest octave.
    finest: f64,
    depth_rule: Vec<(f64, f64)>,
}

impl HeteroMedium {
    /// The scene's medium, or `None` when it has neither noise nor volumes (the closed-form
    /// path then applies as it is).
    pub fn new(fog: &FogScene, nodes: usize) -> Option<HeteroMedium> {
        let noise = fog.medium.noise.is_on().then_some(fog.medium.noise);
        if noise.is_none() && fog.volumes.is_empty() {
            return None;
        }
        let finest = noise.map(|n| n.frequency as f64 * f64::from(1u32 << (n.octaves - 1))).unwrap_or(0.0);
        let max_step = if finest > 0.0 { 2.0 / finest } else { f64::INFINITY };
        Some(HeteroMedium {
            global: MediumModel::new(&fog.medium),
            global_g: fog.medium.anisotropy as f64,
            noise,
            time: fog.time,
            volumes: fog.volumes.iter().map(VolumeModel::new).collect(),
            max_step,
            finest,
            depth_rule: gauss_legendre(nodes.max(1)),
        })
    }

    /// Components: 0 the global medium, 1.. the volumes.
    pub fn components(&self) -> usize {
        1 + self.volumes.len()
    }

    /// The phase g of component k.
    pub fn g(&self, k: usize) -> f64 {
        if k == 0 {
            self.global_g
        } else {
            self.volumes[k - 1].g
        }
    }

    fn inside_global(&self, p: DVec3) -> bool {
        match self.global.bounds {
            Some((lo, hi)) => p.cmpge(lo).all() && p.cmple(hi).all(),
            None => true,
        }
    }

    /// Relative density of the global medium at p, noise included (0 outside its bounds).
    pub fn global_density(&self, p: DVec3) -> f64 {
        if !self.inside_global(p) {
            return 0.0;
        }
        let n = self.noise.as_ref().map(|n| noise::density_factor(n, p, self.time)).unwrap_or(1.0);
        self.global.density(p.y) * n
    }

    /// σs per component into `sigma_s` (length [`HeteroMedium::components`]); returns σt and
    /// the emission at p.
    pub fn eval(&self, p: DVec3, sigma_s: &mut [[f64; 3]]) -> ([f64; 3], [f64; 3]) {
        let rho = self.global_density(p);
        let mut t = [0.0; 3];
        let mut e = [0.0; 3];
        for c in 0..3 {
            sigma_s[0][c] = self.global.sigma_s[c] * rho;
            t[c] = self.global.sigma_t[c] * rho;
        }
        for (k, v) in self.volumes.iter().enumerate() {
            let r = v.density(p);
            for c in 0..3 {
                sigma_s[k + 1][c] = v.sigma_s[c] * r;
                t[c] += v.sigma_t[c] * r;
                e[c] += v.emission[c] * r;
            }
        }
        (t, e)
    }

    /// σt at p.
    pub fn sigma_t(&self, p: DVec3) -> [f64; 3] {
        let mut out = self.extra_sigma_t(p);
        if self.inside_global(p) {
            let rho = self.global.density(p.y);
            for c in 0..3 {
                out[c] += self.global.sigma_t[c] * rho;
            }
        }
        out
    }

    /// What noise and volumes add to the noise-free global σt at p (negative where the
    /// noise thins the medium).
    pub fn extra_sigma_t(&self, p: DVec3) -> [f64; 3] {
        let mut out = [0.0; 3];
        if let Some(n) = &self.noise {
            if self.inside_global(p) {
                let extra = self.global.density(p.y) * (noise::density_factor(n, p, self.time) - 1.0);
                for c in 0..3 {
                    out[c] = self.global.sigma_t[c] * extra;
                }
            }
        }
        for v in &self.volumes {
            let r = v.density(p);
            if r > 0.0 {
                for c in 0..3 {
                    out[c] += v.sigma_t[c] * r;
                }
            }
        }
        out
    }

    /// Distances in (t0, t1) along o + t·d where the density is not smooth: the global
    /// bounds and every volume's surface, fade and texel planes.
    pub fn breakpoints(&self, o: DVec3, d: DVec3, t0: f64, t1: f64, out: &mut Vec<f64>) {
        if let Some(n) = &self.noise {
            if let Some((a, b)) = self.global.segment(o, d, f64::NEG_INFINITY, f64::INFINITY) {
                out.extend([a, b].into_iter().filter(|&t| t > t0 && t < t1));
                // The finest octave's lattice planes (coarser octaves' are among them):
                // q_k(t) = finest · (o_k + t d_k − wind_k · time) crosses an integer.
                let (lo, hi) = (a.max(t0), b.min(t1));
                if hi > lo {
                    let x = o - n.wind.as_dvec3() * self.time;
                    for k in 0..3 {
                        if d[k] == 0.0 {
                            continue;
                        }
                        let (qa, qb) = (self.finest * (x[k] + lo * d[k]), self.finest * (x[k] + hi * d[k]));
                        let (first, last) = (qa.min(qb).ceil(), qa.max(qb).floor());
                        if last - first > 1e6 {
                            continue;
                        }
                        let mut q = first;
                        while q <= last {
                            out.push((q / self.finest - x[k]) / d[k]);
                            q += 1.0;
                        }
                    }
                }
            }
        }
        for v in &self.volumes {
            v.breakpoints(o, d, t0, t1, out);
        }
    }

    /// The parts of [t0, t1] along o + t·d (d unit) where there may be a medium: the global
    /// medium's segment and each volume's bounding-sphere chord, merged.
    pub fn intervals(&self, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Vec<(f64, f64)> {
        let mut iv = Vec::new();
        if !self.global.is_empty() {
            if let Some(s) = self.global.segment(o, d, t0, t1) {
                iv.push(s);
            }
        }
        for v in &self.volumes {
            if let Some(s) = sphere_chord(o, d, v, t0, t1) {
                iv.push(s);
            }
        }
        merge(iv)
    }

    /// ∫ of what noise and volumes add to σt along p + s·d (d unit), s ∈ [0, len].
    pub fn extra_depth(&self, p: DVec3, d: DVec3, len: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        if len.is_nan() || len <= 0.0 {
            return out;
        }
        // Where the noise part lives: the global segment, cut short where the falloff has
        // made what is left negligible.
        let mut parts: Vec<(f64, f64)> = Vec::new();
        if self.noise.is_some() && !self.global.is_empty() {
            if let Some((a, mut b)) = self.global.segment(p, d, 0.0, len) {
                let k = self.global.falloff * d.y;
                if k > 0.0 {
                    // e^(-k s) of the density at a: past s the noise adds < 1e-9 optical depth.
                    let scale = self.global.sigma_t.iter().cloned().fold(0.0, f64::max)
                        * self.global.density((p + d * a).y)
                        / k;
                    let s = (scale / 1e-9).max(1.0).ln() / k;
                    b = b.min(a + s);
                }
                if b.is_finite() && b > a {
                    parts.push((a, b));
                }
            }
        }
        for v in &self.volumes {
            if let Some(s) = sphere_chord(p, d, v, 0.0, len) {
                parts.push(s);
            }
        }
        for (a, b) in merge(parts) {
            let mut cuts = vec![a];
            self.breakpoints(p, d, a, b, &mut cuts);
            cuts.push(b);
            cuts.sort_by(f64::total_cmp);
            for w in cuts.windows(2) {
                let (a, b) = (w[0], w[1]);
                let n = panels(b - a, self.max_step);
                let h = (b - a) / n as f64;
                for i in 0..n {
                    let a0 = a + h * i as f64;
                    for &(u, wt) in &self.depth_rule {
                        let x = self.extra_sigma_t(p + d * (a0 + h * u));
                        for c in 0..3 {
                            out[c] += wt * h * x[c];
                        }
                    }
                }
            }
        }
        out
    }

    /// Transmittance from p toward the sun l (unit), per channel.
    pub fn sun_transmittance(&self, p: DVec3, l: DVec3) -> [f64; 3] {
        let base = if self.inside_global(p) || self.global.bounds.is_none() {
            self.global.sun_transmittance(p, l)
        } else {
            // Outside the bounds: the path starts where the sun ray enters them.
            match self.global.segment(p, l, 0.0, f64::INFINITY) {
                Some((a, _)) => self.global.sun_transmittance(p + l * a, l),
                None => [1.0; 3],
            }
        };
        let len = self.sun_path_length(p, l);
        let extra = self.extra_depth(p, l, len);
        let mut out = [0.0; 3];
        for c in 0..3 {
            out[c] = if base[c] == 0.0 { 0.0 } else { (base[c].ln() - extra[c]).min(0.0).exp() };
        }
        out
    }

    /// How far toward the sun anything heterogeneous may lie.
    fn sun_path_length(&self, p: DVec3, l: DVec3) -> f64 {
        let mut len: f64 = 0.0;
        if self.noise.is_some() {
            len = match self.global.segment(p, l, 0.0, f64::INFINITY) {
                Some((_, b)) => b,
                None => 0.0,
            };
        }
        for v in &self.volumes {
            if let Some((_, b)) = sphere_chord(p, l, v, 0.0, f64::INFINITY) {
                len = len.max(b);
            }
        }
        len
    }

    /// Optical depth between points a and b, per channel.
    pub fn depth_between(&self, a: DVec3, b: DVec3) -> [f64; 3] {
        let len = (b - a).length();
        if len == 0.0 {
            return [0.0; 3];
        }
        let d = (b - a) / len;
        let extra = self.extra_depth(a, d, len);
        let mut out = [0.0; 3];
        for c in 0..3 {
            out[c] = (self.global.optical_depth_between(c, a, b) + extra[c]).max(0.0);
        }
        out
    }
}

/// The union of intervals, sorted and disjoint.
fn merge(mut iv: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (a, b) in iv {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// The part of [t0, t1] of o + t·d (d unit) inside volume v's bounding sphere.
fn sphere_chord(o: DVec3, d: DVec3, v: &VolumeModel, t0: f64, t1: f64) -> Option<(f64, f64)> {
    let c = v.center();
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - v.radius * v.radius);
    if disc <= 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (a, e) = ((-b - s).max(t0), (-b + s).min(t1));
    (a < e).then_some((a, e))
}

/// Equal panels of at most `max_step` over a length.
pub fn panels(len: f64, max_step: f64) -> usize {
    if max_step.is_finite() && max_step > 0.0 {
        ((len / max_step).ceil() as usize).clamp(1, 1 << 16)
    } else {
        1
    }
}
