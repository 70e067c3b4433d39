//! Density noise, local fog volumes and the extinction volume on the GPU against the
//! reference (which integrates the same medium numerically in f64, with no extinction
//! volume): the asset scenes noise_fog.toml and fog_volumes.toml, the camera 10⁵ m from the
//! origin, a density texture written through the API, and frustum culling. `cargo test
//! --test media` runs them; `-- --nocapture` prints the numbers docs/richer-media.md quotes.
use brume_cli::compare::comparison;
use brume_cli::reference::to_rgb;
use brume_reference::{render as reference, ReferenceOptions};
use brume_scene::Scene;
use brume_tests::render_validated;

fn asset(name: &str, w: u32, h: u32) -> Scene {
    brume_tests::exact_asset(name, w, h)
}

/// (S rRMSE outside light cores, S mean ratio, T rRMSE outside silhouettes) of the GPU
/// against the reference.
fn against_reference(scene: &Scene, w: u32, h: u32) -> (f64, f64, f64) {
    let gpu = render_validated(scene, w, h, 1);
    let r = reference(scene, w, h, &ReferenceOptions::default(), None);
    let c = comparison(
        &scene.fog,
        (&gpu.inscatter, &gpu.transmittance),
        (&to_rgb(w, h, &r.inscatter), &to_rgb(w, h, &r.transmittance)),
    )
    .expect("same size");
    let s = &c.inscatter_outside_cores;
    (s.relative_rmse, s.mean_ratio, c.transmittance_outside_silhouettes.relative_rmse)
}

/// (scene, S rRMSE bound outside the light cores, T rRMSE bound): just above what lavapipe
/// measured at 160×90 (docs/richer-media.md), so a regression fails.
const ASSETS: &[(&str, f64, f64)] = &[
    ("noise_fog.toml", 0.012, 0.001),    // measured 0.0077, T 3.3e-4
    ("fog_volumes.toml", 0.008, 0.0002), // measured 0.0046, T 3.7e-5
];

#[test]
fn media_asset_scenes_match_the_reference() {
    let (w, h) = (160, 90);
    for &(name, s_bound, t_bound) in ASSETS {
        let s = asset(name, w, h);
        let (e, ratio, t) = against_reference(&s, w, h);
        eprintln!("{name}: S rRMSE {e:.4} ratio {ratio:.4}, T rRMSE {t:.2e}");
        assert!(e < s_bound && (ratio - 1.0).abs() < 0.01 && t < t_bound, "{name}: {e} {ratio} {t}");
    }
}

/// The volumes' chords in closed form (volume_paths) are what dims the sun and the lamp
/// through the volumes, with no extinction volume (that is for density noise): without
/// them (the sun's closed form through the global medium alone) the error against the
/// reference is far larger, so the test above sees it.
#[test]
fn media_volume_paths_carry_the_volumes_shadows() {
    let (w, h) = (160, 90);
    let s = asset("fog_volumes.toml", w, h);
    let gpu = render_validated(&s, w, h, 1);
    assert!(gpu.plan.variants.iter().any(|v| v == "volume_paths"), "{:?}", gpu.plan.variants);
    assert!(!gpu.passes.iter().any(|p| p.name == "extinction_volume"), "no noise: no extinction volume");
    // The same volumes without any extinction: a scene whose volumes only scatter light they
    // do not absorb or block is not physical, so compare instead against the reference of
    // the scene with the sun undimmed: the froxels must be far from it.
    let mut undimmed = s.clone();
    if let Some(sun) = &mut undimmed.fog.sun {
        sun.dimmed_by_medium = false;
    }
    let r_dim = reference(&s, w, h, &ReferenceOptions::default(), None);
    let r_undim = reference(&undimmed, w, h, &ReferenceOptions::default(), None);
    let stat = |r: &brume_reference::ReferenceImage| {
        comparison(
            &s.fog,
            (&gpu.inscatter, &gpu.transmittance),
            (&to_rgb(w, h, &r.inscatter), &to_rgb(w, h, &r.transmittance)),
        )
        .expect("sizes")
        .inscatter_outside_cores
        .relative_rmse
    };
    let (right, wrong) = (stat(&r_dim), stat(&r_undim));
    eprintln!("fog_volumes: S rRMSE against the dimmed reference {right:.4}, the undimmed one {wrong:.4}");
    assert!(wrong > 3.0 * right, "{wrong} vs {right}");
}

/// A noisy fog with the camera 10⁵ m from the origin renders what it renders at the origin:
/// the scene is moved by 98 lattice periods of the noise (256 / frequency), so the pattern
/// is the same, and the GPU (camera-relative lattice) stays within the origin's error of
/// the f64 reference there.
#[test]
fn media_noise_keeps_its_digits_at_1e5_m() {
    let text = "format = 1\ntime = 40.0\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [3.0, 2.5, -20.0]\nwidth = 96\nheight = 54\n\
        [fog]\nresolution = [96, 54, 64]\nfar = 60.0\n\
        [medium]\nscattering = [0.05, 0.05, 0.05]\nabsorption = [0.01, 0.01, 0.01]\nanisotropy = 0.4\n\
        bounds = { min = [-30.0, 0.0, -50.0], max = [30.0, 10.0, 5.0] }\n\
        noise = { amplitude = 1.0, frequency = 0.25, octaves = 3, wind = [2.0, 0.0, 1.0] }\n\
        [sun]\ndirection_to_sun = [0.3, 0.5, -0.81]\nilluminance = [4.0, 4.0, 4.0]\nshadows = false\n\
        [ambient]\nradiance = [0.05, 0.05, 0.05]\n";
    let origin = brume_tests::scene(text);
    let period = 256.0 / 0.25f64;
    let offset = brume_fog::glam::Vec3::new((98.0 * period) as f32, 0.0, (-98.0 * period) as f32);
    let mut far = origin.clone();
    far.fog.camera.position += offset;
    far.fog.camera.look_at += offset;
    if let Some(b) = &mut far.fog.medium.bounds {
        b.min += offset;
        b.max += offset;
    }
    assert!(far.fog.camera.position.x > 1.0e5, "{}", far.fog.camera.position);
    let (w, h) = (96, 54);
    let (e0, _, t0) = against_reference(&origin, w, h);
    let (e1, _, t1) = against_reference(&far, w, h);
    let a = render_validated(&origin, w, h, 1);
    let b = render_validated(&far, w, h, 1);
    let same = brume_cli::compare::stats(&b.inscatter, &a.inscatter).expect("sizes");
    eprintln!(
        "noise at the origin: S rRMSE {e0:.4}, T {t0:.2e}; at 1e5 m: S {e1:.4}, T {t1:.2e}; \
         far against origin image: {:.2e}",
        same.relative_rmse
    );
    assert!(e1 < 1.2 * e0 + 1e-3 && t1 < 1.2 * t0 + 1e-4, "{e1} vs {e0}, {t1} vs {t0}");
    assert!(same.relative_rmse < 0.01, "{same:?}");
}

/// A density texture written through the API (an engine's particle system, say): the host
/// replaces the `Arc` between frames, the plugin uploads the new texels, and the image
/// follows the reference of the new texture, not the old. (The sun is not dimmed here, so
/// what is measured is the texture, not the extinction volume's resolution.)
#[test]
fn media_density_texture_written_through_the_api_is_uploaded_again() {
    use brume_fog::{glam::Vec3, DensityTexture, FogVolume};
    use std::sync::Arc;
    let mut s = brume_tests::scene(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 6.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 96\nheight = 54\n\
         [fog]\nresolution = [96, 54, 48]\nfar = 40.0\n\
         [sun]\ndirection_to_sun = [0.5, 0.7, 0.5]\nilluminance = [4.0, 4.0, 4.0]\nshadows = false\n\
         dimmed_by_medium = false\n[ambient]\nradiance = [0.05, 0.06, 0.08]\n",
    );
    let n = 8u32;
    let texture = |f: &dyn Fn(f32, f32, f32) -> f32| {
        let mut texels = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = |x: u32| (x as f32 + 0.5) / n as f32;
                    texels.push(f(c(i), c(j), c(k)));
                }
            }
        }
        Arc::new(DensityTexture { size: [n; 3], texels })
    };
    let left = texture(&|x, _, _| 2.0 * (1.0 - x));
    let top = texture(&|_, y, z| 3.0 * y * y * (0.5 + z));
    s.fog.volumes.push(FogVolume {
        center: Vec3::new(0.0, 2.0, -4.0),
        half_extents: Vec3::new(3.0, 2.0, 2.0),
        scattering: Vec3::splat(0.3),
        absorption: Vec3::splat(0.05),
        edge_fade: 0.1,
        density: Some(left.clone()),
        ..Default::default()
    });
    let (w, h) = (96, 54);
    let mut gpu = brume_tests::HeadlessFog::new(&s, [w, h], 2);
    gpu.submit(&s.fog);
    let first = gpu.inscatter();
    let mut changed = s.clone();
    changed.fog.volumes[0].density = Some(top.clone());
    gpu.submit(&changed.fog);
    let second = gpu.inscatter();
    gpu.submit(&changed.fog);
    let again = gpu.inscatter();
    let r_left = reference(&s, w, h, &ReferenceOptions::default(), None);
    let r_top = reference(&changed, w, h, &ReferenceOptions::default(), None);
    let e = |img: &brume_cli::image_io::RgbImage, r: &brume_reference::ReferenceImage| {
        brume_cli::compare::stats(img, &to_rgb(w, h, &r.inscatter)).expect("sizes").relative_rmse
    };
    let (a, b, c, d) = (e(&first, &r_left), e(&second, &r_top), e(&second, &r_left), e(&again, &r_top));
    eprintln!("density texture: first against its reference {a:.4}; after the change {b:.4} (against the old {c:.4}); same Arc again {d:.4}");
    assert!(a < 0.02 && b < 0.02 && d < 0.02, "{a} {b} {d}");
    assert!(c > 5.0 * b, "the new texels did not arrive: {c} vs {b}");
    gpu.finish();
}

/// Volumes outside the frustum are culled (the plan says so and the image is the same as
/// without them), except those between the view and the sun, whose shadow still falls in.
#[test]
fn media_volumes_outside_the_view_are_culled_unless_they_shade_it() {
    use brume_fog::{glam::Vec3, FogVolume};
    let base = brume_tests::scene(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 64\nheight = 36\n\
         [fog]\nresolution = [64, 36, 32]\nfar = 40.0\n\
         [medium]\nscattering = [0.03, 0.03, 0.03]\nabsorption = [0.01, 0.01, 0.01]\n\
         bounds = { min = [-50.0, -1.0, -60.0], max = [50.0, 10.0, 10.0] }\n\
         [sun]\ndirection_to_sun = [0.0, 0.5, 0.866]\nilluminance = [4.0, 4.0, 4.0]\nshadows = false\n",
    );
    let plain = render_validated(&base, 64, 36, 1);
    let volume = |z: f32, y: f32| FogVolume {
        center: Vec3::new(0.0, y, z),
        half_extents: Vec3::splat(6.0),
        scattering: Vec3::splat(0.5),
        absorption: Vec3::splat(0.5),
        edge_fade: 0.2,
        ..Default::default()
    };
    // Far to the side and below: neither in view nor between the view and the sun.
    let mut hidden = base.clone();
    hidden.fog.volumes.push(FogVolume { center: Vec3::new(300.0, -60.0, 0.0), ..volume(0.0, 0.0) });
    let a = render_validated(&hidden, 64, 36, 1);
    assert!(
        a.plan.omitted.iter().any(|(w, why)| w == "volumes" && why.contains("outside the view")),
        "{:?}",
        a.plan.omitted
    );
    assert_eq!(a.inscatter.pixels, plain.inscatter.pixels, "a culled volume changes the image");
    // Behind the camera, toward the sun (the sun is behind and above): its shadow falls
    // on the fog in view.
    let mut caster = base.clone();
    caster.fog.volumes.push(FogVolume { half_extents: Vec3::new(20.0, 8.0, 6.0), ..volume(24.0, 22.0) });
    let b = render_validated(&caster, 64, 36, 1);
    assert!(b.plan.variants.iter().any(|v| v == "volume_paths"), "{:?}", b.plan.variants);
    let mean = |img: &brume_cli::image_io::RgbImage| img.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
    assert!(mean(&b.inscatter) < 0.9 * mean(&plain.inscatter), "no shadow from the volume toward the sun");
    let (e, _, _) = against_reference(&caster, 64, 36);
    eprintln!(
        "culling: a volume between the view and the sun shades it; S rRMSE against the reference {e:.4}"
    );
    assert!(e < 0.03, "{e}");
}

/// The per-pixel ray march (`brume report`'s peer) samples the same heterogeneous medium.
#[test]
fn media_the_ray_march_samples_volumes_too() {
    let (w, h) = (96, 54);
    let s = asset("fog_volumes.toml", w, h);
    let opts = brume_cli::render::RenderOptions {
        width: Some(w),
        height: Some(h),
        validation: true,
        ray_march: Some(brume_fog::RayMarchSettings { steps: 128, jitter: false }),
        ..Default::default()
    };
    let march = brume_cli::render::render(&s, &opts).expect("march");
    assert_eq!(march.validation_errors, 0);
    let r = reference(&s, w, h, &ReferenceOptions::default(), None);
    let c = comparison(
        &s.fog,
        (&march.inscatter, &march.transmittance),
        (&to_rgb(w, h, &r.inscatter), &to_rgb(w, h, &r.transmittance)),
    )
    .expect("sizes");
    let e = c.inscatter_outside_cores.relative_rmse;
    eprintln!("fog_volumes, ray march 128 steps: S rRMSE {e:.4}");
    assert!(e < 0.01, "{e}");
}

/// The light paths' table (each light's optical depth through the fog volumes by direction
/// and distance, built once a frame) against the chords it replaces, both against the
/// reference: a lamp inside a sharp, dense box is the hard case for a table (the box's
/// faces are kinks in distance and its edges in direction).
#[test]
fn media_the_light_paths_table_keeps_the_chords_error() {
    let (w, h) = (160, 90);
    let s = asset("lamp_in_smoke.toml", w, h);
    let r = reference(&s, w, h, &ReferenceOptions::default(), None);
    let truth = (&to_rgb(w, h, &r.inscatter), &to_rgb(w, h, &r.transmittance));
    let error = |no_light_paths: bool| {
        let opts = brume_cli::render::RenderOptions {
            width: Some(w),
            height: Some(h),
            frames: 1,
            validation: true,
            no_light_paths,
            ..Default::default()
        };
        let gpu = brume_cli::render::render(&s, &opts).expect("render");
        assert_eq!(gpu.validation_errors, 0);
        let tabled = gpu.plan.variants.iter().any(|v| v == "light_paths");
        assert_eq!(tabled, !no_light_paths, "{:?}", gpu.plan.variants);
        assert_eq!(gpu.passes.iter().any(|p| p.name == "light_paths"), tabled);
        let c = comparison(&s.fog, (&gpu.inscatter, &gpu.transmittance), truth).expect("sizes");
        c.inscatter_outside_cores.relative_rmse
    };
    let (table, chords) = (error(false), error(true));
    eprintln!(
        "lamp_in_smoke 160x90: S rRMSE with the light paths' table {table:.5}, with the chords {chords:.5}"
    );
    assert!(table <= 1.1 * chords && table < 0.03, "table {table}, chords {chords}");
}
