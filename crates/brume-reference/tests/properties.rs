//! Property-based tests of the reference over random media, suns and lights including the
//! extremes (σ from 1e-6 to 1e3 /m, |g| up to 0.9999, suns from 1e-6 to 1e6 W/m², lights
//! up to 1e6 W/sr, on or near the camera): every value finite, S ≥ 0, 0 ≤ T ≤ 1, T
//! non-increasing as the ray gets longer, the homogeneous closed form held; and the scene
//! loader never panics on any number, however absurd.
use brume_reference::closed_form::{homogeneous, phase_hg};
use brume_reference::integrator::pixel_ray;
use brume_reference::{render, ReferenceOptions};
use brume_scene::Scene;
use proptest::prelude::*;
use std::path::Path;

const W: u32 = 4;
const H: u32 = 3;

fn scene(text: &str) -> Scene {
    Scene::parse(text, Path::new("/properties.toml")).expect("scene parses")
}

#[allow(clippy::too_many_arguments)]
fn text(st: f64, g: f64, falloff: f64, bounded: bool, e: f64, light: (f64, [f64; 3]), far: f64) -> String {
    let bounds =
        if bounded { "bounds = { min = [-20.0, -1.0, -40.0], max = [20.0, 10.0, 5.0] }\n" } else { "" };
    format!(
        "format = 1\n[camera]\nposition = [0.0, 1.0, 0.0]\nlook_at = [0.2, 1.1, -10.0]\nwidth = {W}\nheight = {H}\n\
         [fog]\nfar = {far:e}\n[medium]\nscattering = [{:e}, {:e}, {:e}]\nabsorption = [{:e}, 0.0, {:e}]\n\
         anisotropy = {g}\nheight_falloff = {falloff}\n{bounds}\
         [sun]\ndirection_to_sun = [0.3, 0.4, -0.866]\nilluminance = [{e:e}, {e:e}, {e:e}]\nshadows = false\n\
         [ambient]\nradiance = [0.01, 0.02, 0.03]\n\
         [[light]]\nkind = \"point\"\nposition = [{}, {}, {}]\nintensity = [{:e}, {:e}, {:e}]\n",
        0.8 * st,
        0.6 * st,
        0.5 * st,
        0.2 * st,
        0.5 * st,
        light.1[0],
        light.1[1],
        light.1[2],
        light.0,
        light.0,
        light.0
    )
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi).prop_map(|u: f64| 10f64.powf(u))
}

proptest! {
    // A fixed seed: the same cases in every run (CI must not be a lottery); no
    // regression files written into the source tree.
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_b7e3),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_reference_is_finite_and_physical_on_extreme_inputs(
        st in log_uniform(-6.0, 3.0),
        g in -0.9999f64..0.9999,
        falloff in 0.0f64..0.5,
        bounded in any::<bool>(),
        e in log_uniform(-6.0, 6.0),
        i in log_uniform(-3.0, 6.0),
        lp in prop::array::uniform3(-3.0f64..3.0),
        far in log_uniform(0.0, 4.0),
    ) {
        // At least 0.5 m from the camera: a light at the eye makes every ray's S infinite
        // (the stability suite checks that the GPU stays finite there).
        let light = (i, [lp[0], 1.0 + lp[1].abs(), -0.5 - lp[2].abs()]);
        let short = scene(&text(st, g, falloff, bounded, e, light, far));
        let long = scene(&text(st, g, falloff, bounded, e, light, far * 2.0));
        let o = ReferenceOptions { visibility_samples: 16, ..Default::default() };
        let a = render(&short, W, H, &o, None);
        let b = render(&long, W, H, &o, None);
        for k in 0..a.inscatter.len() {
            for c in 0..3 {
                let (s, t, t2) = (a.inscatter[k][c], a.transmittance[k][c], b.transmittance[k][c]);
                prop_assert!(s.is_finite() && s >= 0.0, "S = {s}");
                prop_assert!((0.0..=1.0).contains(&t), "T = {t}");
                // A longer ray never lets more light through.
                prop_assert!(t2 <= t * (1.0 + 1e-12) + 1e-300, "T grew from {t} to {t2}");
                // Nor scatters less toward the camera (to 1e-4, the quadrature's own
                // accuracy: the two rays are cut into different panels; 600 cases checked).
                prop_assert!(b.inscatter[k][c] >= s * (1.0 - 1e-4), "S shrank: {s} -> {}", b.inscatter[k][c]);
            }
        }
    }

    #[test]
    fn the_reference_holds_the_homogeneous_closed_form(
        st in log_uniform(-6.0, 3.0),
        g in -0.9999f64..0.9999,
        e in log_uniform(-6.0, 6.0),
        far in log_uniform(0.0, 4.0),
    ) {
        let s = scene(&format!(
            "format = 1\n[camera]\nposition = [0.0, 1.0, 0.0]\nlook_at = [0.2, 1.1, -10.0]\nwidth = {W}\nheight = {H}\n\
             [fog]\nfar = {far:e}\n[medium]\nscattering = [{:e}, {:e}, {:e}]\nanisotropy = {g}\n\
             [sun]\ndirection_to_sun = [0.3, 0.4, -0.866]\nilluminance = [{e:e}, {e:e}, {e:e}]\nshadows = false\ndimmed_by_medium = false\n",
            st, 0.5 * st, 0.25 * st
        ));
        let r = render(&s, W, H, &ReferenceOptions::default(), None);
        let m = &s.fog.medium;
        let l = s.fog.sun.as_ref().map(|x| x.direction_to_sun.as_dvec3().normalize()).unwrap_or_default();
        for j in 0..H {
            for i in 0..W {
                let (d, sec) = pixel_ray(&s.fog, i, j, W, H);
                let k = (j * W + i) as usize;
                for c in 0..3 {
                    let ss = m.scattering.as_dvec3()[c];
                    let lin = e as f32 as f64 * phase_hg(m.anisotropy as f64, l.dot(d));
                    let (s_cf, t_cf) = homogeneous(lin, ss, ss, s.fog.settings.far as f64 * sec);
                    prop_assert!((r.inscatter[k][c] - s_cf).abs() <= 1e-9 * s_cf.abs() + 1e-300, "S {} vs {s_cf}", r.inscatter[k][c]);
                    prop_assert!((r.transmittance[k][c] - t_cf).abs() <= 1e-12 + 1e-9 * t_cf);
                }
            }
        }
    }

    #[test]
    fn the_scene_loader_never_panics_on_any_number(
        x in prop::array::uniform8(prop_oneof![
            any::<f64>(), Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), Just(0.0), Just(-0.0), Just(1e300), Just(-1e-300)
        ]),
        n in prop::array::uniform3(any::<u32>()),
    ) {
        let f = |v: f64| if v.is_nan() { "nan".to_string() } else if v.is_infinite() { if v > 0.0 { "inf".into() } else { "-inf".into() } } else { format!("{v:e}") };
        let text = format!(
            "format = 1\n[camera]\nposition = [{}, 0.0, 0.0]\nlook_at = [0.0, 0.0, {}]\nfov_y_deg = {}\nnear = {}\nwidth = {}\nheight = {}\n\
             [fog]\nresolution = [{}, 9, 8]\nfar = {}\n[medium]\nscattering = [{}, 0.0, 0.0]\nanisotropy = {}\n\
             [[light]]\nkind = \"point\"\nposition = [0.0, 0.0, 0.0]\nintensity = [{}, 1.0, 1.0]\n",
            f(x[0]), f(x[1]), f(x[2]), f(x[3]), n[0], n[1], n[2], f(x[4]), f(x[5]), f(x[6]), f(x[7])
        );
        // Ok or a named error; both are fine, a panic is not. A scene that loads must validate.
        if let Ok(s) = Scene::parse(&text, Path::new("/random.toml")) {
            prop_assert!(s.fog.validate().is_ok(), "loaded but invalid: {:?}", s.fog.validate());
        }
    }
}
