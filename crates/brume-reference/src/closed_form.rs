//! Closed forms, in f64. Conventions as DESIGN.md: θ is the angle between the direction
//! the light travels and the direction toward the camera; coefficients in 1/m.
use std::f64::consts::PI;

/// Henyey-Greenstein phase, normalised to 1 over the sphere.
pub fn phase_hg(g: f64, cos_theta: f64) -> f64 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
}

/// `(1 − e^(−x)) / x`, exact to rounding for all x ≥ 0 (1 at x = 0).
pub fn one_minus_exp_over_x(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0 - 0.5 * x
    } else {
        -(-x).exp_m1() / x
    }
}

/// Homogeneous medium, source not dimmed on its way in, no occluder, segment length `d`:
/// in-scatter `S = L_in·(σs/σt)·(1 − e^(−σt d))` and `T = e^(−σt d)`, where `L_in` is the
/// phase-weighted radiance arriving at every point (E·p(θ) for a sun, L for a uniform sky).
/// Returns (S, T). σt = 0 gives S = L_in·σs·d.
pub fn homogeneous(l_in: f64, sigma_s: f64, sigma_t: f64, d: f64) -> (f64, f64) {
    let s = l_in * sigma_s * d * one_minus_exp_over_x(sigma_t * d);
    (s, (-sigma_t * d).exp())
}

/// Optical depth of exponential height fog σ(y) = a·e^(−b (y − h)) along a segment that
/// starts at height `y0`, has length `length` and rises by `dy` over it.
pub fn height_fog_optical_depth(a: f64, b: f64, h: f64, y0: f64, length: f64, dy: f64) -> f64 {
    // ∫0^L a e^(−b(y0 + dy·t/L − h)) dt = a e^(−b(y0−h)) L (1 − e^(−b dy)) / (b dy)
    a * (-b * (y0 - h)).exp() * length * one_minus_exp_over_x(b * dy)
}

/// Single scattering of an isotropic point light of intensity `intensity` (W/sr) in a
/// medium of scattering `sigma_s` without extinction, isotropic phase, along the ray
/// `origin + t·dir` (dir unit) for t in [t0, t1].
pub fn point_light_no_extinction(
    intensity: f64,
    sigma_s: f64,
    origin: [f64; 3],
    dir: [f64; 3],
    t0: f64,
    t1: f64,
    light: [f64; 3],
) -> f64 {
    let to_light = [light[0] - origin[0], light[1] - origin[1], light[2] - origin[2]];
    let tc = to_light[0] * dir[0] + to_light[1] * dir[1] + to_light[2] * dir[2];
    let closest = [
        origin[0] + dir[0] * tc - light[0],
        origin[1] + dir[1] * tc - light[1],
        origin[2] + dir[2] * tc - light[2],
    ];
    let h = (closest[0] * closest[0] + closest[1] * closest[1] + closest[2] * closest[2]).sqrt();
    // ∫ I/(h² + (t−tc)²) · 1/(4π) dt
    sigma_s * intensity / (4.0 * PI * h) * (((t1 - tc) / h).atan() - ((t0 - tc) / h).atan())
}

/// In-scatter of a sun that the medium dims on its way in, for a homogeneous medium
/// filling the box [lo, hi], along the camera ray o + t·d (d unit) from `t0` to `t1`
/// (both inside the box), no occluder, for one channel: radiance `e_phase` = E·p(θ).
///
/// The sun's path from p(t) to the box is s(t) = min over the exit faces of a linear
/// function of t, so the integrand e^(−σt (t − t0)) · e^(−σt s(t)) is a single
/// exponential between the breakpoints where the exit face changes; each piece integrates
/// exactly.
#[allow(clippy::too_many_arguments)]
pub fn bounded_dimmed_sun(
    e_phase: f64,
    sigma_s: f64,
    sigma_t: f64,
    lo: [f64; 3],
    hi: [f64; 3],
    o: [f64; 3],
    d: [f64; 3],
    l: [f64; 3],
    t0: f64,
    t1: f64,
) -> f64 {
    // Exit distance through face k: (face_k − o_k − t d_k) / l_k = a_k + b_k t.
    let lines: Vec<(f64, f64)> = (0..3)
        .filter(|&k| l[k] != 0.0)
        .map(|k| {
            let face = if l[k] > 0.0 { hi[k] } else { lo[k] };
            ((face - o[k]) / l[k], -d[k] / l[k])
        })
        .collect();
    if lines.is_empty() {
        return 0.0; // no direction toward the sun: nothing arrives
    }
    let mut cuts = vec![t0, t1];
    for i in 0..lines.len() {
        for j in i + 1..lines.len() {
            let (a1, b1) = lines[i];
            let (a2, b2) = lines[j];
            if b1 != b2 {
                let t = (a2 - a1) / (b1 - b2);
                if t > t0 && t < t1 {
                    cuts.push(t);
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut total = 0.0;
    for w in cuts.windows(2) {
        let (p, q) = (w[0], w[1]);
        let mid = 0.5 * (p + q);
        let &(a, b) = lines
            .iter()
            .min_by(|x, y| (x.0 + x.1 * mid).total_cmp(&(y.0 + y.1 * mid)))
            .expect("sun direction is non-zero");
        // ∫_p^q e^(−σt (t − t0 + a + b t)) dt = e^(−σt (p − t0 + a + b p)) (q − p) f(σt (1 + b)(q − p))
        let k = sigma_t * (1.0 + b);
        total += (-sigma_t * (p - t0 + a + b * p)).exp() * (q - p) * one_minus_exp_over_x(k * (q - p));
    }
    sigma_s * e_phase * total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Plain trapezoid quadrature with many nodes: an independent check of each form.
    fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = 0.5 * (f(a) + f(b));
        for i in 1..n {
            s += f(a + h * i as f64);
        }
        s * h
    }

    #[test]
    fn hg_is_normalised_and_peaks_forward() {
        for g in [-0.9, -0.3, 0.0, 0.5, 0.95] {
            // trapezoid error grows with the forward peak: 4e-6 at g = 0.95 with these nodes
            let total = integrate(|c| 2.0 * PI * phase_hg(g, c), -1.0, 1.0, 200_000);
            assert!((total - 1.0).abs() < 1e-5, "g={g}: {total}");
        }
        assert!(phase_hg(0.6, 1.0) > phase_hg(0.6, -1.0));
    }

    #[test]
    fn homogeneous_matches_quadrature_and_its_limit() {
        let (l, ss, st, d) = (3.0, 0.04, 0.05, 130.0);
        let q = integrate(|t| l * ss * (-st * t).exp(), 0.0, d, 200_000);
        let (s, t) = homogeneous(l, ss, st, d);
        assert!((s - q).abs() / q < 1e-9, "{s} {q}");
        assert!((t - (-st * d).exp()).abs() < 1e-15);
        let (s0, _) = homogeneous(l, 0.0, 0.0, d);
        assert_eq!(s0, 0.0);
        let (s_tiny, _) = homogeneous(l, 1e-12, 1e-12, d);
        assert!((s_tiny - l * 1e-12 * d).abs() / (l * 1e-12 * d) < 1e-9);
    }

    #[test]
    fn height_fog_matches_quadrature_and_flat_limit() {
        let (a, b, h, y0, len, dy) = (0.05, 0.2, 1.0, 3.0, 80.0, 25.0);
        let q = integrate(|t| a * (-b * (y0 + dy * t / len - h)).exp(), 0.0, len, 200_000);
        let c = height_fog_optical_depth(a, b, h, y0, len, dy);
        assert!((c - q).abs() / q < 1e-9, "{c} {q}");
        let flat = height_fog_optical_depth(a, b, h, y0, len, 0.0);
        assert!((flat - a * (-b * (y0 - h)).exp() * len).abs() < 1e-12);
    }

    #[test]
    fn bounded_dimmed_sun_matches_quadrature() {
        let (lo, hi) = ([-60.0, -1.0, -45.0], [60.0, 39.0, 15.0]);
        let l = {
            let v = [0.136f64, 0.208, -0.969];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        let o = [0.0, 2.0, 0.0];
        let d = {
            let v = [0.3f64, 0.25, -1.0];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        let st = 0.05;
        let path = |t: f64| {
            let p = [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
            (0..3)
                .map(|k| ((if l[k] > 0.0 { hi[k] } else { lo[k] }) - p[k]) / l[k])
                .fold(f64::INFINITY, f64::min)
        };
        let t1 = 45.0 / 0.95; // stays inside the box
        let q = integrate(|t| 0.04 * 2.0 * (-st * t).exp() * (-st * path(t)).exp(), 0.0, t1, 400_000);
        let c = bounded_dimmed_sun(2.0, 0.04, st, lo, hi, o, d, l, 0.0, t1);
        assert!((c - q).abs() / q < 1e-9, "{c} {q}");
    }

    #[test]
    fn point_light_matches_quadrature() {
        let (i, ss) = (40.0, 0.01);
        let o = [0.0, 1.0, 0.0];
        let n = (0.2f64 * 0.2 + 1.0).sqrt();
        let dir = [0.2 / n, 0.0, -1.0 / n];
        let light = [3.0, 4.0, -15.0];
        let f = |t: f64| {
            let p =
                [o[0] + dir[0] * t - light[0], o[1] + dir[1] * t - light[1], o[2] + dir[2] * t - light[2]];
            ss * i / (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / (4.0 * PI)
        };
        let q = integrate(f, 0.0, 60.0, 400_000);
        let c = point_light_no_extinction(i, ss, o, dir, 0.0, 60.0, light);
        assert!((c - q).abs() / q < 1e-9, "{c} {q}");
    }
}
