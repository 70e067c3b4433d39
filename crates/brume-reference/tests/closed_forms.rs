//! The reference integrator against every closed form, to 1e-9 relative or better.
use brume_reference::closed_form::{
    bounded_dimmed_sun, height_fog_optical_depth, homogeneous, phase_hg, point_light_no_extinction,
};
use brume_reference::integrator::pixel_ray;
use brume_reference::{render, ReferenceOptions};
use brume_scene::Scene;
use std::path::Path;

const W: u32 = 32;
const H: u32 = 18;

fn scene(body: &str) -> Scene {
    let text = format!(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 4.8, -20.0]\nwidth = {W}\nheight = {H}\n[fog]\nfar = 150.0\n{body}"
    );
    Scene::parse(&text, Path::new("/closed-form.toml")).expect("scene")
}

/// The scene's own (f32) parameters widened to f64, so the oracle answers the same question.
fn params(s: &Scene) -> ([f64; 3], [f64; 3]) {
    (s.fog.medium.scattering.as_dvec3().into(), s.fog.medium.absorption.as_dvec3().into())
}

fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        (a - b).abs() / b.abs()
    }
}

#[test]
fn homogeneous_sun_and_ambient() {
    let s = scene(
        "[medium]\nscattering = [0.02, 0.03, 0.045]\nabsorption = [0.01, 0.0, 0.005]\nanisotropy = 0.6\n\
         [sun]\ndirection_to_sun = [0.3, 0.35, -0.887]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\n\
         [ambient]\nradiance = [0.05, 0.1, 0.2]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let l = s.fog.sun.as_ref().unwrap().direction_to_sun.as_dvec3().normalize();
    let (ss, sa) = params(&s);
    let e: [f64; 3] = s.fog.sun.as_ref().unwrap().illuminance.as_dvec3().into();
    let amb: [f64; 3] = s.fog.ambient.as_dvec3().into();
    let g = s.fog.medium.anisotropy as f64;
    let mut worst: f64 = 0.0;
    for j in 0..H {
        for i in 0..W {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            let len = 150.0 * sec;
            let k = (j * W + i) as usize;
            for c in 0..3 {
                let st: f64 = ss[c] + sa[c];
                let (s_cf, t_cf) = homogeneous(e[c] * phase_hg(g, l.dot(d)) + amb[c], ss[c], st, len);
                worst = worst.max(rel(r.inscatter[k][c], s_cf)).max(rel(r.transmittance[k][c], t_cf));
            }
        }
    }
    assert!(worst < 1e-9, "worst relative error {worst:e}");
}

#[test]
fn bounded_medium_dims_the_sun() {
    let s = scene(
        "[medium]\nscattering = [0.04, 0.02, 0.01]\nabsorption = [0.01, 0.01, 0.03]\nanisotropy = 0.3\n\
         bounds = { min = [-60.0, -1.0, -45.0], max = [60.0, 39.0, 15.0] }\n\
         [sun]\ndirection_to_sun = [0.136, 0.208, -0.969]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = true\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let l = s.fog.sun.as_ref().unwrap().direction_to_sun.as_dvec3().normalize();
    let (ss, sa) = params(&s);
    let e: [f64; 3] = s.fog.sun.as_ref().unwrap().illuminance.as_dvec3().into();
    let g = s.fog.medium.anisotropy as f64;
    let (lo, hi) = ([-60.0, -1.0, -45.0], [60.0, 39.0, 15.0]);
    let o = [0.0, 2.0, 0.0];
    let mut worst: f64 = 0.0;
    for j in 0..H {
        for i in 0..W {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            // The camera is inside the box: the medium runs from 0 to the box exit or the range.
            let inv = d.recip();
            let exit = (0..3)
                .map(|a| {
                    let (t0, t1) = ((lo[a] - o[a]) * inv[a], (hi[a] - o[a]) * inv[a]);
                    t0.max(t1)
                })
                .fold(f64::INFINITY, f64::min);
            let t1 = exit.min(150.0 * sec);
            let k = (j * W + i) as usize;
            for c in 0..3 {
                let st = ss[c] + sa[c];
                let s_cf = bounded_dimmed_sun(
                    e[c] * phase_hg(g, l.dot(d)),
                    ss[c],
                    st,
                    lo,
                    hi,
                    o,
                    d.into(),
                    l.into(),
                    0.0,
                    t1,
                );
                worst =
                    worst.max(rel(r.inscatter[k][c], s_cf)).max(rel(r.transmittance[k][c], (-st * t1).exp()));
            }
        }
    }
    assert!(worst < 1e-9, "worst relative error {worst:e}");
}

#[test]
fn exponential_height_fog_optical_depth_and_ambient() {
    let s = scene(
        "[medium]\nscattering = [0.05, 0.04, 0.03]\nabsorption = [0.01, 0.02, 0.0]\nheight_falloff = 0.12\nbase_height = 1.0\n\
         [ambient]\nradiance = [0.3, 0.2, 0.1]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let (ss, sa) = params(&s);
    let amb: [f64; 3] = s.fog.ambient.as_dvec3().into();
    let b = s.fog.medium.height_falloff as f64;
    let mut worst: f64 = 0.0;
    for j in 0..H {
        for i in 0..W {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            let len = 150.0 * sec;
            let k = (j * W + i) as usize;
            for c in 0..3 {
                let st: f64 = ss[c] + sa[c];
                let tau = height_fog_optical_depth(st, b, 1.0, 2.0, len, d.y * len);
                let t = (-tau).exp();
                worst = worst
                    .max(rel(r.transmittance[k][c], t))
                    .max(rel(r.inscatter[k][c], ss[c] / st * (1.0 - t) * amb[c]));
            }
        }
    }
    assert!(worst < 1e-9, "worst relative error {worst:e}");
}

#[test]
fn point_light_without_extinction() {
    // σs = 1e-12: extinction changes S by < 1e-10 relative over these rays.
    let s = scene(
        "[medium]\nscattering = [1e-12, 1e-12, 1e-12]\n\
         [[light]]\nkind = \"point\"\nposition = [-6.0, 3.0, -12.0]\nintensity = [40.0, 5.0, 2.0]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let light = [-6.0, 3.0, -12.0];
    let intensity = [40.0, 5.0, 2.0];
    let sigma_s = s.fog.medium.scattering.x as f64;
    let mut worst: f64 = 0.0;
    for j in 0..H {
        for i in 0..W {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            let k = (j * W + i) as usize;
            for (c, &i_c) in intensity.iter().enumerate() {
                let s_cf = point_light_no_extinction(
                    i_c,
                    sigma_s,
                    [0.0, 2.0, 0.0],
                    d.into(),
                    0.0,
                    150.0 * sec,
                    light,
                );
                worst = worst.max(rel(r.inscatter[k][c], s_cf));
            }
        }
    }
    assert!(worst < 1e-9, "worst relative error {worst:e}");
}

#[test]
fn half_node_estimate_is_small_where_the_integrand_is_smooth() {
    let s = scene(
        "[medium]\nscattering = [0.04, 0.04, 0.04]\nabsorption = [0.01, 0.01, 0.01]\nanisotropy = 0.6\n\
         bounds = { min = [-60.0, -1.0, -45.0], max = [60.0, 39.0, 15.0] }\n\
         [sun]\ndirection_to_sun = [0.136, 0.208, -0.969]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = true\n",
    );
    let o = ReferenceOptions::default();
    let full = render(&s, W, H, &o, None);
    let half = render(&s, W, H, &o.halved(), None);
    let est = brume_reference::estimate(&full, &half);
    assert!(est.inscatter_relative_max < 1e-9, "{est:?}");
}
