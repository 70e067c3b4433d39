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
         dimmed_by_medium = false\n[ambient]\nradiance = [0.05, 0.1, 0.2]\n",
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

/// S of one channel along o + t·d, t in [0, t1], from a point light of intensity `i_c`,
/// by brute force: composite Simpson in t with `n` intervals, the light's extinction from
/// `tau_light` (whatever the medium), the camera's from `tau_cam`.
#[allow(clippy::too_many_arguments)]
fn brute_light(
    i_c: f64,
    sigma_s: impl Fn(glam::DVec3) -> f64,
    g: f64,
    o: glam::DVec3,
    d: glam::DVec3,
    t1: f64,
    light: glam::DVec3,
    tau_cam: impl Fn(f64) -> f64,
    tau_light: impl Fn(glam::DVec3) -> f64,
    n: usize,
) -> f64 {
    let f = |t: f64| {
        let p = o + d * t;
        let to_light = light - p;
        let r2 = to_light.length_squared();
        let cos = (to_light / r2.sqrt()).dot(d);
        sigma_s(p) * i_c * phase_hg(g, cos) / r2 * (-tau_cam(t) - tau_light(p)).exp()
    };
    let h = t1 / n as f64;
    let mut sum = f(0.0) + f(t1);
    for k in 1..n {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

#[test]
fn point_light_dimmed_by_a_homogeneous_medium_matches_brute_force() {
    let s = scene(
        "[medium]\nscattering = [0.08, 0.05, 0.02]\nabsorption = [0.02, 0.05, 0.01]\nanisotropy = 0.3\n\
         [[light]]\nkind = \"point\"\nposition = [-6.0, 3.0, -12.0]\nintensity = [40.0, 5.0, 2.0]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let (ss, sa) = params(&s);
    let light = glam::DVec3::new(-6.0, 3.0, -12.0);
    let o = glam::DVec3::new(0.0, 2.0, 0.0);
    let mut worst: f64 = 0.0;
    for j in (0..H).step_by(4) {
        for i in (0..W).step_by(4) {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            let k = (j * W + i) as usize;
            for (c, i_c) in [40.0, 5.0, 2.0].into_iter().enumerate() {
                let st = ss[c] + sa[c];
                let b = brute_light(
                    i_c,
                    |_| ss[c],
                    0.3,
                    o,
                    d,
                    150.0 * sec,
                    light,
                    |t| st * t,
                    |p| st * (light - p).length(),
                    40000,
                );
                worst = worst.max(rel(r.inscatter[k][c], b));
            }
        }
    }
    assert!(worst < 1e-6, "worst relative error {worst:e}");
}

#[test]
fn point_light_outside_a_bounded_medium_is_dimmed_only_inside_it() {
    // The light sits outside the fog box: only the part of each light→point segment
    // inside the box extinguishes it. The brute force finds that part by sampling.
    let s = scene(
        "[medium]\nscattering = [0.1, 0.1, 0.1]\nabsorption = [0.05, 0.05, 0.05]\n\
         bounds = { min = [-4.0, 0.0, -30.0], max = [4.0, 8.0, -4.0] }\n\
         [[light]]\nkind = \"point\"\nposition = [-7.0, 3.0, -12.0]\nintensity = [40.0, 40.0, 40.0]\n",
    );
    let r = render(&s, W, H, &ReferenceOptions::default(), None);
    let (lo, hi) = (glam::DVec3::new(-4.0, 0.0, -30.0), glam::DVec3::new(4.0, 8.0, -4.0));
    let inside = |p: glam::DVec3| p.cmpge(lo).all() && p.cmple(hi).all();
    let (ss, sa) = params(&s);
    let st = ss[0] + sa[0];
    let light = glam::DVec3::new(-7.0, 3.0, -12.0);
    let o = glam::DVec3::new(0.0, 2.0, 0.0);
    let samples = 4000;
    let tau_segment = |a: glam::DVec3, b: glam::DVec3| {
        let len = (b - a).length();
        (0..samples).filter(|&k| inside(a + (b - a) * ((k as f64 + 0.5) / samples as f64))).count() as f64
            * st
            * len
            / samples as f64
    };
    let mut worst: f64 = 0.0;
    for j in (1..H).step_by(5) {
        for i in (1..W).step_by(5) {
            let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
            let k = (j * W + i) as usize;
            let b = brute_light(
                40.0,
                |p| if inside(p) { ss[0] } else { 0.0 },
                0.0,
                o,
                d,
                150.0 * sec,
                light,
                |t| tau_segment(o, o + d * t),
                |p| tau_segment(light, p),
                6000,
            );
            // Rays that only graze a corner of the box carry too little to judge.
            if b > 1e-3 {
                worst = worst.max(rel(r.inscatter[k][0], b));
            }
        }
    }
    // The brute force samples the box's faces: it is good to about 1% at these counts
    // (0.3% at 4x them, converging on the reference). Without the light's dimming S
    // would be 1.5 to 3 times larger.
    assert!(worst < 1.5e-2, "worst relative error {worst:e}");
}
