//! The reference integrator: single scattering along every pixel-centre camera ray, f64.
//!
//! Per ray: the first opaque hit (exact, through the BVH) or the end of the fog range
//! bounds the ray; the part inside the medium is split into panels at every place the
//! integrand is not smooth that is known in closed form (medium entry/exit, kinks of the
//! sun's path through the bounds, a light's range sphere), and where sun visibility
//! changes, found by sampling shadow rays and bisecting each change to 1e-10 m. On each
//! smooth piece:
//! - sun: Gauss–Legendre in u = (1 − T(t)) / (1 − T(b)) per channel — importance
//!   sampling of the camera extinction, exact for the textbook homogeneous case and
//!   stable for stiff media;
//! - point and spot lights: Gauss–Legendre in the equiangular angle θ (t = t_c + h·tanθ),
//!   which cancels the 1/r² peak; each node sees the light through a shadow ray (when the
//!   light casts shadows) and extinguished by the medium's exact optical depth between the
//!   light and the node (when `dimmed_by_medium`);
//! - ambient: exact, (σs/σt)·(1 − T)·L per piece; L is the uniform ambient plus the sky's
//!   SH integrated against the phase over the sphere by quadrature ([`crate::sky`]).
use crate::closed_form::phase_hg;
use crate::geometry::Bvh;
use crate::hetero::HeteroMedium;
use crate::medium::MediumModel;
use crate::quadrature::gauss_legendre;
use brume_data::{FogScene, LightKind, LocalLight};
use brume_scene::Scene;
use glam::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Quadrature sizes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ReferenceOptions {
    /// Gauss–Legendre nodes per smooth sun piece. Default 16.
    pub sun_nodes: usize,
    /// Shadow-ray samples per panel that locate sun visibility changes. Default 128.
    pub visibility_samples: usize,
    /// Gauss–Legendre nodes per light panel. Default 24.
    pub light_nodes: usize,
    /// Equal-angle panels per light and medium piece. Default 8.
    pub light_panels: usize,
    /// Gauss–Legendre nodes per piece of a heterogeneous medium (noise, volumes), on the
    /// camera ray and along the paths toward the sun and the lights. Default 8.
    pub medium_nodes: usize,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        ReferenceOptions {
            sun_nodes: 16,
            visibility_samples: 512,
            light_nodes: 24,
            light_panels: 8,
            medium_nodes: 8,
        }
    }
}

impl ReferenceOptions {
    /// Half of every count: the re-run that estimates the error.
    pub fn halved(&self) -> Self {
        ReferenceOptions {
            sun_nodes: (self.sun_nodes / 2).max(1),
            visibility_samples: (self.visibility_samples / 2).max(1),
            light_nodes: (self.light_nodes / 2).max(1),
            light_panels: (self.light_panels / 2).max(1),
            medium_nodes: (self.medium_nodes / 2).max(1),
        }
    }
}

/// S and T per pixel, row 0 at the top.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// In-scattered radiance.
    pub inscatter: Vec<[f64; 3]>,
    /// Transmittance.
    pub transmittance: Vec<[f64; 3]>,
}

pub(crate) struct Context<'a> {
    pub(crate) fog: &'a FogScene,
    pub(crate) bvh: Bvh,
    medium: MediumModel,
    pub(crate) opts: ReferenceOptions,
    sun_rule: Vec<(f64, f64)>,
    light_rule: Vec<(f64, f64)>,
    /// Noise or volumes: the numerical path ([`crate::hetero`]).
    pub(crate) hetero: Option<HeteroMedium>,
    pub(crate) medium_rule: Vec<(f64, f64)>,
}

/// Renders the reference at `width`×`height`. `progress` is called with the number of rows
/// finished so far.
pub fn render(
    scene: &Scene,
    width: u32,
    height: u32,
    opts: &ReferenceOptions,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> ReferenceImage {
    let ctx = Context {
        fog: &scene.fog,
        bvh: Bvh::new(&scene.geometry),
        medium: MediumModel::new(&scene.fog.medium),
        opts: *opts,
        sun_rule: gauss_legendre(opts.sun_nodes),
        light_rule: gauss_legendre(opts.light_nodes),
        hetero: HeteroMedium::new(&scene.fog, opts.medium_nodes),
        medium_rule: gauss_legendre(opts.medium_nodes),
    };
    let done = AtomicUsize::new(0);
    let rows: Vec<Vec<([f64; 3], [f64; 3])>> = (0..height)
        .into_par_iter()
        .map(|j| {
            let row = (0..width).map(|i| ctx.pixel(i, j, width, height)).collect();
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(n);
            }
            row
        })
        .collect();
    let (inscatter, transmittance) = rows.into_iter().flatten().unzip();
    ReferenceImage { width, height, inscatter, transmittance }
}

/// The camera ray through pixel centre (i, j) in f64: (unit direction, secant).
pub fn pixel_ray(fog: &FogScene, i: u32, j: u32, w: u32, h: u32) -> (DVec3, f64) {
    let c = &fog.camera;
    let fwd = (c.look_at.as_dvec3() - c.position.as_dvec3()).normalize();
    let right = fwd.cross(c.up.as_dvec3()).normalize();
    let up = right.cross(fwd);
    let ty = (c.fov_y_deg as f64).to_radians().mul_add(0.5, 0.0).tan();
    let tx = ty * (w as f64 / h as f64);
    let x = ((i as f64 + 0.5) / w as f64) * 2.0 - 1.0;
    let y = 1.0 - ((j as f64 + 0.5) / h as f64) * 2.0;
    let (ox, oy) = (c.offset[0] as f64, c.offset[1] as f64);
    let ray = fwd + right * (x * tx + ox) + up * (y * ty + oy);
    (ray.normalize(), ray.length())
}

/// Optical depth past which a ray's remaining medium is one quadrature panel.
const MAX_PANEL_DEPTH: f64 = 40.0;

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Context<'_> {
    fn pixel(&self, i: u32, j: u32, w: u32, h: u32) -> ([f64; 3], [f64; 3]) {
        let (d, sec) = pixel_ray(self.fog, i, j, w, h);
        let o = self.fog.camera.position.as_dvec3();
        let t_range = self.fog.settings.far as f64 * sec;
        let t_end = self.bvh.closest_hit(o, d, 0.0, t_range).unwrap_or(t_range);
        self.trace(o, d, t_end)
    }

    /// (S, T) along o + t·d for t in [0, t_end].
    fn trace(&self, o: DVec3, d: DVec3, t_end: f64) -> ([f64; 3], [f64; 3]) {
        if let Some(h) = &self.hetero {
            return self.trace_hetero(h, o, d, t_end);
        }
        let m = &self.medium;
        let Some((ta, tb)) = m.segment(o, d, 0.0, t_end).filter(|_| !m.is_empty()) else {
            return ([0.0; 3], [1.0; 3]);
        };
        let pa = o + d * ta;
        let cam_t = |c: usize, t: f64| (-m.optical_depth(c, pa, d, t - ta)).exp();
        let mut s = [0.0; 3];
        let transmittance = [cam_t(0, tb), cam_t(1, tb), cam_t(2, tb)];
        let sky_sh = self.fog.sky_sh.map(|c| c.as_dvec3());
        let ambient = self.fog.ambient.as_dvec3()
            + crate::sky::in_scatter(&sky_sh, self.fog.medium.anisotropy as f64, d.normalize());
        for c in 0..3 {
            if m.sigma_t[c] > 0.0 {
                s[c] += m.sigma_s[c] / m.sigma_t[c] * (1.0 - transmittance[c]) * ambient[c];
            }
        }
        if let Some(sun) = &self.fog.sun {
            let sun_s = self.sun(o, d, ta, tb, sun);
            for c in 0..3 {
                s[c] += sun_s[c];
            }
        }
        for light in self.fog.lights.iter().filter(|l| l.atmosphere && l.volumetric_scale > 0.0) {
            let ls = self.light(o, d, ta, tb, light);
            for c in 0..3 {
                s[c] += ls[c];
            }
        }
        (s, transmittance)
    }

    fn sun(&self, o: DVec3, d: DVec3, ta: f64, tb: f64, sun: &brume_data::Sun) -> [f64; 3] {
        let m = &self.medium;
        let l = sun.direction_to_sun.as_dvec3().normalize();
        let e = sun.illuminance.as_dvec3();
        let phase = phase_hg(self.fog.medium.anisotropy as f64, l.dot(d));
        let mut cuts = vec![ta];
        if sun.dimmed_by_medium {
            cuts.extend(m.sun_breakpoints(o, d, l, ta, tb));
        }
        cuts.push(tb);
        cuts.sort_by(f64::total_cmp);
        let pa = o + d * ta;
        let mut out = [0.0; 3];
        for panel in cuts.windows(2) {
            for (a, b) in self.lit_pieces(o, d, l, panel[0], panel[1], sun.shadows) {
                for c in 0..3 {
                    if m.sigma_t[c] == 0.0 || e[c] == 0.0 {
                        continue;
                    }
                    for (a, b) in self.optical_panels(c, o, d, a, b) {
                        let p_a = o + d * a;
                        let t_a = (-m.optical_depth(c, pa, d, a - ta)).exp();
                        let tau_ab = m.optical_depth(c, p_a, d, b - a);
                        let absorbed = -(-tau_ab).exp_m1();
                        let mut integral = 0.0;
                        for &(u, w) in &self.sun_rule {
                            let tau = -(u * (-tau_ab).exp_m1()).ln_1p();
                            let t = (a + m.length_for_depth(c, p_a, d, tau)).min(b);
                            let dim =
                                if sun.dimmed_by_medium { m.sun_transmittance(o + d * t, l)[c] } else { 1.0 };
                            integral += w * dim;
                        }
                        out[c] += t_a * m.sigma_s[c] / m.sigma_t[c] * absorbed * e[c] * phase * integral;
                    }
                }
            }
        }
        out
    }

    /// [a, b] cut where channel c's optical depth from a crosses 1, 2, … (up to
    /// `MAX_PANEL_DEPTH`; beyond it the rest is one panel, weighing < e^-40). Inside a
    /// panel of optical depth ≤ 1 the importance map t(u) stays analytic well beyond
    /// [0, 1], so Gauss–Legendre converges geometrically even in stiff media.
    fn optical_panels(&self, c: usize, o: DVec3, d: DVec3, a: f64, b: f64) -> Vec<(f64, f64)> {
        let m = &self.medium;
        let p_a = o + d * a;
        let total = m.optical_depth(c, p_a, d, b - a);
        let n = (total.min(MAX_PANEL_DEPTH).ceil() as usize).max(1);
        let mut cuts = vec![a];
        for k in 1..n {
            let t = a + m.length_for_depth(c, p_a, d, k as f64);
            if t > *cuts.last().unwrap_or(&a) && t < b {
                cuts.push(t);
            }
        }
        cuts.push(b);
        cuts.windows(2).map(|w| (w[0], w[1])).collect()
    }

    /// The sub-intervals of [a, b] where the sun is visible.
    pub(crate) fn lit_pieces(
        &self,
        o: DVec3,
        d: DVec3,
        l: DVec3,
        a: f64,
        b: f64,
        shadows: bool,
    ) -> Vec<(f64, f64)> {
        if !shadows || b <= a {
            return vec![(a, b)];
        }
        let visible = |t: f64| !self.bvh.occluded(o + d * t, l, 0.0, f64::INFINITY);
        // Samples follow the mean extinction, so a stiff medium is sampled where it matters.
        let m = &self.medium;
        let sigma = (m.sigma_t[0] + m.sigma_t[1] + m.sigma_t[2]) / 3.0;
        let p_a = o + d * a;
        let tau_ab = m.optical_depth_for(sigma, p_a, d, b - a);
        let n = self.opts.visibility_samples.max(1);
        let ts: Vec<f64> = (0..n)
            .map(|k| {
                let u = (k as f64 + 0.5) / n as f64;
                if tau_ab > 1e-12 {
                    let tau = -(u * (-tau_ab).exp_m1()).ln_1p();
                    (a + m.length_for_depth_of(sigma, p_a, d, tau)).min(b)
                } else {
                    a + u * (b - a)
                }
            })
            .collect();
        visible_pieces(a, b, &ts, visible)
    }

    fn light(&self, o: DVec3, d: DVec3, ta: f64, tb: f64, light: &LocalLight) -> [f64; 3] {
        let m = &self.medium;
        let lp = light.position.as_dvec3();
        let intensity = light.intensity.as_dvec3() * light.volumetric_scale as f64;
        let g = self.fog.medium.anisotropy as f64;
        let tc = (lp - o).dot(d);
        let h = (o + d * tc - lp).length().max(1e-9);
        let mut cuts = vec![ta, tb];
        if let Some(r) = light.range {
            let r = r as f64;
            if r > h {
                let half = (r * r - h * h).sqrt();
                cuts.extend([tc - half, tc + half].into_iter().filter(|&t| t > ta && t < tb));
            }
        }
        // Where the largest extinction's optical depth crosses integers: the camera
        // transmittance is smooth on each piece whatever the stiffness.
        let c_max = (0..3).max_by(|&x, &y| m.sigma_t[x].total_cmp(&m.sigma_t[y])).unwrap_or(0);
        if m.sigma_t[c_max] > 0.0 {
            cuts.extend(self.optical_panels(c_max, o, d, ta, tb).iter().skip(1).map(|p| p.0));
        }
        cuts.sort_by(f64::total_cmp);
        if light.shadows {
            // Split at every change of the light's visibility along the ray, found from
            // equal-angle samples seen from the light and bisected.
            let visible = |t: f64| {
                let p = o + d * t;
                let to_light = lp - p;
                let r = to_light.length();
                !self.bvh.occluded(p, to_light / r, 0.0, r)
            };
            let (th_a, th_b) = (((ta - tc) / h).atan(), ((tb - tc) / h).atan());
            let n = self.opts.visibility_samples.max(1);
            let ts: Vec<f64> = (0..n)
                .map(|k| (tc + h * (th_a + (th_b - th_a) * (k as f64 + 0.5) / n as f64).tan()).clamp(ta, tb))
                .collect();
            let pieces = visible_pieces(ta, tb, &ts, visible);
            let mut out = [0.0; 3];
            for (a, b) in pieces {
                let mut piece_cuts = vec![a];
                piece_cuts.extend(cuts.iter().copied().filter(|&t| t > a && t < b));
                piece_cuts.push(b);
                let s = self.light_panels(o, d, ta, &piece_cuts, light, (lp, intensity, g, tc, h), false);
                for c in 0..3 {
                    out[c] += s[c];
                }
            }
            return out;
        }
        self.light_panels(o, d, ta, &cuts, light, (lp, intensity, g, tc, h), true)
    }

    /// The light's contribution over the panels between consecutive `cuts` (ta: where the
    /// ray enters the medium); `shadow_test` tests visibility at every node.
    #[allow(clippy::too_many_arguments)]
    fn light_panels(
        &self,
        o: DVec3,
        d: DVec3,
        ta: f64,
        cuts: &[f64],
        light: &LocalLight,
        (lp, intensity, g, tc, h): (DVec3, DVec3, f64, f64, f64),
        shadow_test: bool,
    ) -> [f64; 3] {
        let m = &self.medium;
        let pa = o + d * ta;
        let mut out = [0.0; 3];
        for panel in cuts.windows(2) {
            let (th_a, th_b) = (((panel[0] - tc) / h).atan(), ((panel[1] - tc) / h).atan());
            let k = self.opts.light_panels.max(1);
            for q in 0..k {
                let (p0, p1) = (
                    th_a + (th_b - th_a) * q as f64 / k as f64,
                    th_a + (th_b - th_a) * (q + 1) as f64 / k as f64,
                );
                for &(u, w) in &self.light_rule {
                    let theta = p0 + (p1 - p0) * u;
                    let t = tc + h * theta.tan();
                    let p = o + d * t;
                    let to_light = lp - p;
                    let r = to_light.length();
                    let att = attenuation(light, to_light, r);
                    if att == 0.0
                        || (shadow_test && light.shadows && self.bvh.occluded(p, to_light / r, 0.0, r))
                    {
                        continue;
                    }
                    let phase = phase_hg(g, (to_light / r).dot(d));
                    let rho = m.density(p.y);
                    // dt/dθ = r²/h cancels the 1/r² of the light.
                    let weight = w * (p1 - p0) * att * phase * rho / h;
                    for c in 0..3 {
                        let mut tau = m.optical_depth(c, pa, d, t - ta);
                        if light.dimmed_by_medium {
                            // The medium between the light and p extinguishes its light too.
                            tau += m.optical_depth_between(c, lp, p);
                        }
                        out[c] += weight * m.sigma_s[c] * (-tau).exp() * intensity[c];
                    }
                }
            }
        }
        out
    }
}

/// The light's range window and spot cone at offset `to_light` (length r) from the point
/// to the light.
pub(crate) fn attenuation(light: &LocalLight, to_light: DVec3, r: f64) -> f64 {
    let mut att = 1.0;
    if let Some(range) = light.range {
        let x = (r / range as f64).powi(4);
        att *= (1.0 - x).clamp(0.0, 1.0).powi(2);
    }
    if let LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } = &light.kind {
        let cos = direction.as_dvec3().normalize().dot(-to_light / r);
        att *= smoothstep(
            (*outer_angle_deg as f64).to_radians().cos(),
            (*inner_angle_deg as f64).to_radians().cos(),
            cos,
        );
    }
    att
}

/// The sub-intervals of [a, b] where `visible` holds, from its values at the sorted
/// samples `ts`: each change between neighbouring samples is bisected to 1e-10 relative.
pub(crate) fn visible_pieces(a: f64, b: f64, ts: &[f64], visible: impl Fn(f64) -> bool) -> Vec<(f64, f64)> {
    let Some(&first) = ts.first() else { return vec![(a, b)] };
    let vis: Vec<bool> = ts.iter().map(|&t| visible(t)).collect();
    let mut pieces = Vec::new();
    let mut start = if visible(first) { Some(a) } else { None };
    for k in 0..ts.len() - 1 {
        if vis[k] == vis[k + 1] {
            continue;
        }
        let (mut lo, mut hi) = (ts[k], ts[k + 1]);
        while hi - lo > 1e-10 * (1.0 + hi.abs()) {
            let mid = 0.5 * (lo + hi);
            if visible(mid) == vis[k] {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let edge = 0.5 * (lo + hi);
        match start.take() {
            Some(s) => pieces.push((s, edge)),
            None => start = Some(edge),
        }
    }
    if let Some(s) = start {
        pieces.push((s, b));
    }
    pieces
}
