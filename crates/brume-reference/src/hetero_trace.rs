//! Single scattering along one camera ray through a heterogeneous medium ([`HeteroMedium`]):
//! the ray's medium intervals are cut at every density breakpoint, every sun visibility
//! change (bisected), each light's closest point, range sphere and visibility changes,
//! then into panels (at most a quarter noise cell, optical depth at most 0.5). The camera
//! transmittance is the running optical depth over the panels plus a Gauss–Legendre
//! partial inside one; on each panel the sun, the ambient and the emission are Gauss–
//! Legendre in distance, each local light Gauss–Legendre in its equiangular angle (which
//! cancels 1/r²). Phase: Σ_k σs_k p_HG(g_k) over the medium's components. The sun is
//! dimmed by the exact noise-free optical depth plus the numerical integral of what noise
//! and volumes add ([`HeteroMedium::sun_transmittance`]); the lights likewise.
// Per-channel arithmetic indexes several arrays with one channel index.
#![allow(clippy::needless_range_loop)]
use crate::closed_form::phase_hg;
use crate::hetero::{panels, HeteroMedium};
use crate::integrator::{attenuation, visible_pieces, Context};
use crate::quadrature::gauss_legendre;
use brume_data::LocalLight;
use glam::DVec3;

/// Largest optical depth of one panel.
const PANEL_DEPTH: f64 = 0.5;

impl Context<'_> {
    pub(crate) fn trace_hetero(
        &self,
        h: &HeteroMedium,
        o: DVec3,
        d: DVec3,
        t_end: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let fog = self.fog;
        let intervals = h.intervals(o, d, 0.0, t_end);
        if intervals.is_empty() {
            return ([0.0; 3], [1.0; 3]);
        }
        let n_comp = h.components();
        let sky_sh = fog.sky_sh.map(|c| c.as_dvec3());
        let has_sky = sky_sh.iter().any(|c| *c != DVec3::ZERO);
        let ambient: Vec<DVec3> = (0..n_comp)
            .map(|k| {
                let sky = if has_sky { crate::sky::in_scatter(&sky_sh, h.g(k), d) } else { DVec3::ZERO };
                fog.ambient.as_dvec3() + sky
            })
            .collect();
        let sun = fog.sun.as_ref().map(|s| (s, s.direction_to_sun.as_dvec3().normalize()));
        let lights: Vec<&LocalLight> = fog.lights.iter().filter(|l| l.lights_fog()).collect();

        // Cuts: where anything along the ray stops being smooth.
        let mut cuts = Vec::new();
        for &(a, b) in &intervals {
            cuts.extend([a, b]);
            h.breakpoints(o, d, a, b, &mut cuts);
            if let Some((s, l)) = sun {
                if s.dimmed_by_medium {
                    cuts.extend(h.global.sun_breakpoints(o, d, l, a, b));
                    for v in &h.volumes {
                        v.exit_face_breakpoints(o, d, l, a, b, &mut cuts);
                    }
                }
                if s.shadows {
                    for (x, y) in self.lit_pieces(o, d, l, a, b, true) {
                        cuts.extend([x, y]);
                    }
                }
            }
            for light in &lights {
                self.light_cuts(o, d, a, b, light, &mut cuts);
            }
        }
        cuts.retain(|t| t.is_finite());
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|x, y| (*x - *y).abs() <= 1e-12 * (1.0 + y.abs()));
        let inside = |t: f64| intervals.iter().any(|&(a, b)| t > a && t < b);

        // Panels and the optical depth before each.
        let mut sigma_s = vec![[0.0; 3]; n_comp];
        let rule = &self.medium_rule;
        let depth = |a: f64, b: f64| -> [f64; 3] {
            let mut out = [0.0; 3];
            for &(u, w) in rule {
                let x = h.sigma_t(o + d * (a + (b - a) * u));
                for c in 0..3 {
                    out[c] += w * (b - a) * x[c];
                }
            }
            out
        };
        let mut panel_list: Vec<(f64, f64, [f64; 3])> = Vec::new(); // (a, b, tau before a)
        let mut tau = [0.0f64; 3];
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a || !inside(0.5 * (a + b)) {
                continue;
            }
            let n = panels(b - a, h.max_step);
            let step = (b - a) / n as f64;
            for i in 0..n {
                let (pa, pb) = (a + step * i as f64, if i + 1 == n { b } else { a + step * (i + 1) as f64 });
                let dt = depth(pa, pb);
                let worst = dt.iter().cloned().fold(0.0, f64::max);
                let m = ((worst / PANEL_DEPTH).ceil() as usize).clamp(1, 4096);
                let sub = (pb - pa) / m as f64;
                for j in 0..m {
                    let (qa, qb) =
                        (pa + sub * j as f64, if j + 1 == m { pb } else { pa + sub * (j + 1) as f64 });
                    let dq = if m == 1 { dt } else { depth(qa, qb) };
                    panel_list.push((qa, qb, tau));
                    for c in 0..3 {
                        tau[c] += dq[c];
                    }
                }
            }
        }
        let transmittance = tau.map(|t| (-t).exp());
        let partial_rule = gauss_legendre(6);
        let camera_t = |a: f64, tau_a: &[f64; 3], t: f64| -> [f64; 3] {
            let mut x = *tau_a;
            for &(u, w) in &partial_rule {
                let s = h.sigma_t(o + d * (a + (t - a) * u));
                for c in 0..3 {
                    x[c] += w * (t - a) * s[c];
                }
            }
            x.map(|v| (-v).exp())
        };

        let mut out = [0.0; 3];
        for (a, b, tau_a) in &panel_list {
            let (a, b) = (*a, *b);
            let mid = o + d * (0.5 * (a + b));
            let sun_here = sun.filter(|(s, l)| !s.shadows || !self.bvh.occluded(mid, *l, 0.0, f64::INFINITY));
            // Sun, ambient and emission: Gauss–Legendre in distance.
            for &(u, w) in rule {
                let t = a + (b - a) * u;
                let p = o + d * t;
                let (_, emission) = h.eval(p, &mut sigma_s);
                let cam = camera_t(a, tau_a, t);
                let mut src = emission;
                for (k, s) in sigma_s.iter().enumerate() {
                    for c in 0..3 {
                        src[c] += s[c] * ambient[k][c];
                    }
                }
                if let Some((s, l)) = sun_here {
                    let e = s.illuminance.as_dvec3();
                    let dim = if s.dimmed_by_medium { h.sun_transmittance(p, l) } else { [1.0; 3] };
                    for (k, sk) in sigma_s.iter().enumerate() {
                        let phase = phase_hg(h.g(k), l.dot(d));
                        for c in 0..3 {
                            src[c] += e[c] * sk[c] * phase * dim[c];
                        }
                    }
                }
                for c in 0..3 {
                    out[c] += w * (b - a) * cam[c] * src[c];
                }
            }
            // Local lights: Gauss–Legendre in each light's equiangular angle.
            for light in &lights {
                let lp = light.position.as_dvec3();
                if light.shadows {
                    let to = lp - mid;
                    if self.bvh.occluded(mid, to.normalize(), 0.0, to.length()) {
                        continue;
                    }
                }
                let intensity = light.intensity.as_dvec3() * light.volumetric_scale as f64;
                let tc = (lp - o).dot(d);
                let hh = (o + d * tc - lp).length().max(1e-9);
                let (th_a, th_b) = (((a - tc) / hh).atan(), ((b - tc) / hh).atan());
                for &(u, w) in rule {
                    let theta = th_a + (th_b - th_a) * u;
                    let t = (tc + hh * theta.tan()).clamp(a, b);
                    let p = o + d * t;
                    let to_light = lp - p;
                    let r = to_light.length();
                    let att = attenuation(light, to_light, r);
                    if att == 0.0 {
                        continue;
                    }
                    h.eval(p, &mut sigma_s);
                    let cam = camera_t(a, tau_a, t);
                    let dim = if light.dimmed_by_medium { h.depth_between(lp, p) } else { [0.0; 3] };
                    let cos = (to_light / r).dot(d);
                    // dt/dθ = r²/h cancels the 1/r² of the light.
                    let weight = w * (th_b - th_a) * att / hh;
                    for (k, sk) in sigma_s.iter().enumerate() {
                        let phase = phase_hg(h.g(k), cos);
                        for c in 0..3 {
                            out[c] += weight * phase * sk[c] * cam[c] * (-dim[c]).exp() * intensity[c];
                        }
                    }
                }
            }
        }
        (out, transmittance)
    }

    /// A light's cuts on [a, b]: its closest point, its range sphere and (shadowed) every
    /// change of its visibility, bisected.
    fn light_cuts(&self, o: DVec3, d: DVec3, a: f64, b: f64, light: &LocalLight, cuts: &mut Vec<f64>) {
        let lp = light.position.as_dvec3();
        let tc = (lp - o).dot(d);
        let hh = (o + d * tc - lp).length().max(1e-9);
        let mut push = |t: f64| {
            if t > a && t < b {
                cuts.push(t);
            }
        };
        push(tc);
        if let Some(r) = light.range {
            let r = r as f64;
            if r > hh {
                let half = (r * r - hh * hh).sqrt();
                push(tc - half);
                push(tc + half);
            }
        }
        if light.shadows {
            let visible = |t: f64| {
                let p = o + d * t;
                let to = lp - p;
                !self.bvh.occluded(p, to.normalize(), 0.0, to.length())
            };
            let (th_a, th_b) = (((a - tc) / hh).atan(), ((b - tc) / hh).atan());
            let n = self.opts.visibility_samples.max(1);
            let ts: Vec<f64> = (0..n)
                .map(|k| (tc + hh * (th_a + (th_b - th_a) * (k as f64 + 0.5) / n as f64).tan()).clamp(a, b))
                .collect();
            for (x, y) in visible_pieces(a, b, &ts, visible) {
                cuts.extend([x, y]);
            }
        }
    }
}
