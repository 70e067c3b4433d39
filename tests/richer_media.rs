//! Richer media against the reference: the sky as spherical harmonics (the GPU's zonal
//! g^l shortcut against the reference's quadrature over the sphere), on the froxel path
//! and the ray march. `cargo test richer_media` runs them.
use brume_cli::compare::stats;
use brume_cli::image_io::RgbImage;
use brume_cli::render::{render, RenderOptions};
use brume_tests::scene;

/// A bounded homogeneous medium under a sky with all three bands: a blue zenith, a bright
/// warm horizon toward +x, a darker ground.
const SKY: &str = "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [6.0, 3.0, -20.0]\nwidth = 128\nheight = 72\n\
    [fog]\nresolution = [64, 36, 48]\nfar = 80.0\n\
    [medium]\nscattering = [0.03, 0.04, 0.05]\nabsorption = [0.01, 0.01, 0.01]\nanisotropy = 0.6\n\
    bounds = { min = [-30.0, 0.0, -60.0], max = [30.0, 15.0, -3.0] }\n\
    [ambient]\nradiance = [0.01, 0.01, 0.01]\n\
    sh = [[1.2, 1.4, 1.9], [0.5, 0.6, 0.9], [0.1, 0.1, 0.0], [0.4, 0.25, 0.1], [0.05, 0.0, 0.0], \
          [0.1, 0.1, 0.15], [-0.2, -0.2, -0.25], [0.1, 0.05, 0.0], [0.15, 0.1, 0.05]]\n";

fn reference(s: &brume_scene::Scene) -> (RgbImage, RgbImage) {
    let img = brume_reference::render(s, s.width, s.height, &Default::default(), None);
    let rgb = |v: &[[f64; 3]]| brume_cli::reference::to_rgb(s.width, s.height, v);
    (rgb(&img.inscatter), rgb(&img.transmittance))
}

#[test]
fn richer_media_sky_sh_froxels_and_march_match_the_reference() {
    let s = scene(SKY);
    let (s_ref, t_ref) = reference(&s);
    let froxel = render(&s, &RenderOptions { validation: true, ..Default::default() }).expect("froxels");
    assert_eq!(froxel.validation_errors, 0);
    assert!(froxel.plan.variants.iter().any(|v| v == "sky_sh"), "{:?}", froxel.plan.variants);
    let f = stats(&froxel.inscatter, &s_ref).expect("sizes");
    let ft = stats(&froxel.transmittance, &t_ref).expect("sizes");
    let opts = RenderOptions {
        validation: true,
        ray_march: Some(brume_fog::RayMarchSettings { steps: 64, jitter: false }),
        ..Default::default()
    };
    let march = render(&s, &opts).expect("march");
    let m = stats(&march.inscatter, &s_ref).expect("sizes");
    eprintln!(
        "sky SH: froxel S rRMSE {:.2e} (mean ratio {:.5}), T {:.2e}; march S rRMSE {:.2e} (mean ratio {:.5})",
        f.relative_rmse, f.mean_ratio, ft.relative_rmse, m.relative_rmse, m.mean_ratio
    );
    assert!(f.relative_rmse < 0.01 && (f.mean_ratio - 1.0).abs() < 0.005, "froxels: {f:?}");
    // Measured 9.42e-3 (2026-12-17): the froxels' T across the screen, from the volume's
    // filtered columns; a bound near it so a regression shows.
    assert!(ft.relative_rmse < 0.012, "froxel T: {ft:?}");
    assert!(m.relative_rmse < 0.01 && (m.mean_ratio - 1.0).abs() < 0.005, "march: {m:?}");
    // The bands matter: without 1 and 2 the image is far off.
    let mut flat = s.clone();
    for c in flat.fog.sky_sh.iter_mut().skip(1) {
        *c = brume_fog::glam::Vec3::ZERO;
    }
    let band0 = render(&flat, &RenderOptions::default()).expect("band 0");
    let off = stats(&band0.inscatter, &s_ref).expect("sizes");
    assert!(off.relative_rmse > 5.0 * f.relative_rmse, "bands 1-2 change nothing? {off:?} vs {f:?}");
}

#[test]
fn richer_media_sky_sh_band_zero_is_the_uniform_ambient() {
    // c00 = L sqrt(4 pi) is a uniform sky of radiance L: the same image as ambient = L.
    let base = "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 64\nheight = 36\n\
        [fog]\nresolution = [32, 18, 16]\n[medium]\nscattering = [0.03, 0.03, 0.03]\nanisotropy = 0.7\n";
    let l = [0.2f32, 0.3, 0.4];
    let k = (4.0 * std::f32::consts::PI).sqrt();
    let uniform = scene(&format!("{base}[ambient]\nradiance = [{}, {}, {}]\n", l[0], l[1], l[2]));
    let sh = scene(&format!(
        "{base}[ambient]\nsh = [[{}, {}, {}], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], \
         [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n",
        l[0] * k,
        l[1] * k,
        l[2] * k
    ));
    let a = render(&uniform, &RenderOptions::default()).expect("uniform");
    let b = render(&sh, &RenderOptions::default()).expect("sh");
    let d = stats(&b.inscatter, &a.inscatter).expect("sizes");
    assert!(d.relative_rmse < 1e-5, "{d:?}");
}

#[test]
fn richer_media_ac4_preset_sets_ac4s_choices_and_explicit_keys_win() {
    let base = "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\n\
        [medium]\nscattering = [0.03, 0.03, 0.03]\n[sun]\ndirection_to_sun = [0.0, 0.6, -0.8]\nilluminance = [4.0, 4.0, 4.0]\n\
        [[light]]\nkind = \"point\"\nposition = [0.0, 3.0, -5.0]\nintensity = [5.0, 5.0, 5.0]\n";
    let ac4 = scene(&base.replace("[medium]", "[fog]\npreset = \"ac4\"\n[medium]"));
    let f = &ac4.fog;
    assert_eq!(f.settings, brume_fog::FogSettings::ac4());
    assert_eq!(f.settings.integration, brume_fog::Integration::Riemann);
    assert_eq!(f.settings.sun_shadow_filter, brume_fog::SunShadowFilter::Esm);
    assert!(!f.sun.as_ref().unwrap().dimmed_by_medium && !f.lights[0].dimmed_by_medium);
    let mixed = scene(
        &base.replace("[medium]", "[fog]\npreset = \"ac4\"\nintegration = \"energy_conserving\"\n[medium]"),
    );
    assert_eq!(mixed.fog.settings.integration, brume_fog::Integration::EnergyConserving);
    assert_eq!(mixed.fog.settings.far, 100.0);
    let plain = scene(base);
    assert!(plain.fog.sun.as_ref().unwrap().dimmed_by_medium);
    let err = brume_scene::Scene::parse(
        &base.replace("[medium]", "[fog]\npreset = \"ac5\"\n[medium]"),
        "x.toml".as_ref(),
    )
    .expect_err("unknown preset");
    assert!(err.to_string().contains("fog.preset"), "{err}");
}

#[test]
fn richer_media_temporal_converges_to_the_same_error_and_follows_a_moving_camera() {
    let base = brume_scene::Scene::load(&brume_tests::root().join("assets/scenes/shadowed_lights.toml"))
        .expect("scene");
    let (w, h) = (96, 54);
    let s = base.clone().with_size(w, h);
    let (s_ref, t_ref) = reference(&s);
    let opts = |frames| RenderOptions {
        width: Some(w),
        height: Some(h),
        frames,
        validation: true,
        ..Default::default()
    };
    let mut exact = s.clone();
    exact.fog.settings.temporal = None;
    let plain = render(&exact, &opts(1)).expect("plain");
    let t = s.clone();
    assert_eq!(t.fog.settings.temporal, Some(0.9), "temporal is on by default");
    let one = render(&t, &opts(1)).expect("temporal, 1 frame");
    let many = render(&t, &opts(16)).expect("temporal, 16 frames");
    assert_eq!(many.validation_errors, 0);
    assert!(many.plan.passes.iter().any(|p| p == "temporal"), "{:?}", many.plan.passes);
    assert!(one.plan.omitted.iter().any(|(w, _)| w == "reprojection"), "the first frame has no history");
    assert!(plain.plan.omitted.iter().any(|(w, why)| w == "temporal" && why.contains("off")));
    let e = |r: &brume_cli::render::RenderResult| stats(&r.inscatter, &s_ref).expect("sizes").relative_rmse;
    let (e_plain, e_one, e_many) = (e(&plain), e(&one), e(&many));
    eprintln!("temporal, all pixels: plain {e_plain:.3e}, 1 frame {e_one:.3e}, 16 frames {e_many:.3e}");
    // Light cores included: one frame of stratified nodes is about the fixed nodes' error,
    // sixteen still frames no worse (measured 1.02x and 0.97x of plain).
    assert!(e_one < 1.1 * e_plain, "one temporal frame: {e_one} vs {e_plain}");
    assert!(e_many < 1.02 * e_plain, "16 temporal frames: {e_many} vs {e_plain}");
    for v in many.inscatter.pixels.iter().chain(&many.transmittance.pixels).flatten() {
        assert!(v.is_finite());
    }

    // A camera moving 0.3 m and turning a little each frame, ending on the scene's view:
    // the history is reprojected (history from the wrong place would smear the shafts).
    let mut gpu = brume_tests::HeadlessFog::new(&t, [w, h], 2);
    let mut moving = t.fog.clone();
    let frames = 16;
    for f in 0..frames {
        let back = (frames - 1 - f) as f32;
        moving.camera.position = t.fog.camera.position + brume_fog::glam::Vec3::new(-0.05, 0.0, 0.3) * back;
        moving.camera.look_at = t.fog.camera.look_at + brume_fog::glam::Vec3::new(-0.1, 0.0, 0.0) * back;
        gpu.submit(&moving);
    }
    assert_eq!(moving.camera, t.fog.camera, "the last frame is the scene's own view");
    let moved = gpu.inscatter();
    let outside = |img: &RgbImage, tt: &RgbImage| {
        brume_cli::compare::comparison(&s.fog, (img, tt), (&s_ref, &t_ref))
            .expect("sizes")
            .inscatter_outside_cores
            .relative_rmse
    };
    let (e_plain, e_still, e_moved) = (
        outside(&plain.inscatter, &plain.transmittance),
        outside(&many.inscatter, &many.transmittance),
        outside(&moved, &plain.transmittance),
    );
    eprintln!("temporal, S outside the light cores: plain {e_plain:.3e}, still 16 frames {e_still:.3e}, moving 16 frames {e_moved:.3e}");
    // Still: as good as without history. Moving 0.3 m and turning each frame: the
    // resampled history blurs a little (measured 1.9% against 1.3%), bounded here.
    assert!(e_still < 1.1 * e_plain, "{e_still} vs {e_plain}");
    assert!(e_moved < 2.0 * e_plain, "{e_moved} vs {e_plain}");
    gpu.finish();
}
