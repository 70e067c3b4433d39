//! The numerical (noise and volume) path of the reference against answers found another
//! way: the closed-form path on the same medium, closed forms, and a brute-force sum.
use brume_reference::closed_form::homogeneous;
use brume_reference::integrator::pixel_ray;
use brume_reference::{noise, render, ReferenceOptions};
use brume_scene::Scene;
use std::path::Path;

const W: u32 = 24;
const H: u32 = 14;

fn scene(body: &str) -> Scene {
    let text = format!(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 6.0]\nlook_at = [0.0, 2.5, -10.0]\nwidth = {W}\nheight = {H}\n\
         [fog]\nfar = 60.0\n{body}"
    );
    Scene::parse(&text, Path::new("/hetero.toml")).expect("scene")
}

fn worst_rel(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let mean = b.iter().flatten().map(|v| v.abs()).sum::<f64>() / (b.len() * 3) as f64;
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs() / y.abs().max(1e-3 * mean))
        .fold(0.0, f64::max)
}

const LIGHTING: &str =
    "[sun]\ndirection_to_sun = [0.4, 0.8, 0.2]\nilluminance = [5.0, 4.0, 3.0]\nshadows = false\n\
    [ambient]\nradiance = [0.05, 0.08, 0.12]\n\
    [[light]]\nkind = \"point\"\nposition = [1.0, 2.5, -4.0]\nintensity = [30.0, 20.0, 10.0]\nrange = 12.0\n";

/// A fade-free box volume is the bounded global medium by another name: the numerical path
/// must give what the closed-form path gives, with the sun and a light dimmed by it.
#[test]
fn box_volume_matches_the_closed_form_bounded_medium() {
    let coeff = "scattering = [0.08, 0.1, 0.12]\nabsorption = [0.02, 0.01, 0.0]\nanisotropy = 0.4\n";
    let closed = scene(&format!(
        "[medium]\n{coeff}bounds = {{ min = [-4.0, 0.0, -14.0], max = [4.0, 5.0, -2.0] }}\n{LIGHTING}"
    ));
    let numeric = scene(&format!(
        "[[volume]]\nshape = \"box\"\ncenter = [0.0, 2.5, -8.0]\nhalf_extents = [4.0, 2.5, 6.0]\nedge_fade = 0.0\n{coeff}{LIGHTING}"
    ));
    let opts = ReferenceOptions::default();
    let a = render(&closed, W, H, &opts, None);
    let b = render(&numeric, W, H, &opts, None);
    let s = worst_rel(&b.inscatter, &a.inscatter);
    let t = worst_rel(&b.transmittance, &a.transmittance);
    assert!(s < 1e-5 && t < 1e-9, "S {s:e} T {t:e}");
}

/// A uniform ellipsoid lit only by the uniform sky: S and T along each chord in closed form.
#[test]
fn ellipsoid_under_the_sky_is_the_homogeneous_closed_form() {
    let s = scene(
        "[[volume]]\nshape = \"ellipsoid\"\ncenter = [0.5, 2.2, -8.0]\nhalf_extents = [3.0, 2.0, 4.0]\n\
         rotation_deg = [10.0, 30.0, 0.0]\nedge_fade = 0.0\nscattering = [0.2, 0.3, 0.4]\nabsorption = [0.1, 0.0, 0.1]\n\
         emission = [0.01, 0.0, 0.02]\n[ambient]\nradiance = [0.5, 0.4, 0.3]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let v = &s.fog.volumes[0];
    let o = s.fog.camera.position.as_dvec3();
    let inv = v.rotation.as_dquat().inverse();
    let inv_h = v.half_extents.as_dvec3().recip();
    let (mut worst, mut hits) = (0.0f64, 0);
    for j in 0..H {
        for i in 0..W {
            let (d, _) = pixel_ray(&s.fog, i, j, W, H);
            let lo = (inv * (o - v.center.as_dvec3())) * inv_h;
            let ld = (inv * d) * inv_h;
            let (a, b, c) = (ld.length_squared(), lo.dot(ld), lo.length_squared() - 1.0);
            let disc = b * b - a * c;
            let len = if disc > 0.0 { 2.0 * disc.sqrt() / a } else { 0.0 };
            hits += (len > 0.0) as usize;
            let k = (j * W + i) as usize;
            for ch in 0..3 {
                let ss = v.scattering[ch] as f64;
                let st = ss + v.absorption[ch] as f64;
                let src = s.fog.ambient[ch] as f64 + v.emission[ch] as f64 / ss;
                let (s_cf, t_cf) = homogeneous(src, ss, st, len);
                worst = worst
                    .max((r.inscatter[k][ch] - s_cf).abs() / s_cf.max(1e-12))
                    .max((r.transmittance[k][ch] - t_cf).abs());
            }
        }
    }
    assert!(hits > 10, "{hits}");
    assert!(worst < 2e-6, "{worst:e}");
}

/// Noise: the transmittance is e^(−σt ∫ρ); checked against a brute-force midpoint sum of the
/// noise function along each ray (2·10⁵ points), also at 10⁵ m from the origin.
#[test]
fn noisy_transmittance_matches_a_brute_force_sum() {
    for x0 in [0.0f32, 1.0e5] {
        let s = scene(&format!(
            "[medium]\nscattering = [0.05, 0.05, 0.05]\nabsorption = [0.01, 0.02, 0.03]\n\
             bounds = {{ min = [{}, 0.0, -30.0], max = [{}, 6.0, 0.0] }}\n\
             noise = {{ amplitude = 0.8, frequency = 0.3, octaves = 3, wind = [1.0, 0.0, -0.5] }}\n",
            x0 - 20.0,
            x0 + 20.0
        ));
        let mut s = s;
        s.fog.time = 3.5;
        s.fog.camera.position.x += x0;
        s.fog.camera.look_at.x += x0;
        let r = render(&s, 8, 5, &ReferenceOptions::default(), None);
        let n = &s.fog.medium.noise;
        let o = s.fog.camera.position.as_dvec3();
        let (lo, hi) = {
            let b = s.fog.medium.bounds.unwrap();
            (b.min.as_dvec3(), b.max.as_dvec3())
        };
        let mut worst = 0.0f64;
        for j in 0..5 {
            for i in 0..8 {
                let (d, sec) = pixel_ray(&s.fog, i, j, 8, 5);
                // The ray's chord through the bounds (slab test), then the midpoint sum on it.
                let inv = d.recip();
                let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
                let a = t0.min(t1).max_element().max(0.0);
                let b = t0.max(t1).min_element().min(60.0 * sec);
                let steps = 200_000;
                let mut integral = 0.0;
                for k in 0..steps {
                    let p = o + d * (a + (b - a) * (k as f64 + 0.5) / steps as f64);
                    integral += noise::density_factor(n, p, s.fog.time) * (b - a).max(0.0) / steps as f64;
                }
                let t = (-(0.05f32 as f64 + 0.01f32 as f64) * integral).exp();
                worst = worst.max((r.transmittance[(j * 8 + i) as usize][0] - t).abs());
            }
        }
        assert!(worst < 1e-8, "x0 {x0}: {worst:e}");
    }
}
