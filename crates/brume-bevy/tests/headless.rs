//! brume-bevy in a headless Bevy app on the Vulkan device (lavapipe here), validation and
//! synchronization validation on (wgpu turns both on in debug builds): a scene built from
//! Bevy entities — sun with Bevy's cascaded shadows, two atmosphere-flagged point lights,
//! one fog volume (assets/scenes/bevy_lamps.toml) — renders with no validation error, adds
//! no pipeline after warm-up, and its fog (surfaces black and unlit, so the composite is S)
//! matches `brume render` of the same file outside the lights' cores.
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::render_resource::TextureFormat;
use bevy::render::renderer::RenderDevice;
use brume_bevy::headless::Headless;
use brume_bevy::scene::{SpawnOptions, UNIT_EXPOSURE};

/// Brume's own messenger on Bevy's instance (wgpu only logs what validation says).
fn messenger(device: &RenderDevice) -> brume_vk::ForeignMessenger {
    // SAFETY: handles copied out of wgpu's device; wgpu enables VK_EXT_debug_utils with
    // validation, and the messenger is dropped before the app.
    unsafe {
        let hal = device.wgpu_device().as_hal::<wgpu::hal::api::Vulkan>().expect("Vulkan");
        let shared = hal.shared_instance();
        brume_vk::ForeignMessenger::attach(shared.entry(), shared.raw_instance()).expect("messenger")
    }
}

fn scene_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bevy_lamps.toml")
}

#[test]
fn bevy_app_renders_the_fog_of_the_same_scene() {
    let scene = brume_scene::Scene::load(&scene_path()).expect("scene");
    let (w, h) = (scene.width, scene.height);
    let mut app = Headless::new(w, h, TextureFormat::Rgba16Float);
    let messenger = messenger(app.app.world().resource::<RenderDevice>());
    let log = messenger.log();
    let opts = SpawnOptions {
        target: Some(app.render_target()),
        exposure: UNIT_EXPOSURE,
        black_surfaces: true,
        tonemapping: Tonemapping::None,
        fog: true,
    };
    app.spawn(&scene, opts);
    for _ in 0..3 {
        app.frame();
    }
    let fog = |app: &Headless| {
        let r = app.app.get_sub_app(bevy::render::RenderApp).expect("render app");
        let f = r.world().resource::<brume_bevy::FogRenderer>();
        (f.frames, f.pipelines_created(), f.last_error.clone())
    };
    let (_, warm, _) = fog(&app);
    let faces = app
        .app
        .get_sub_app(bevy::render::RenderApp)
        .expect("render app")
        .world()
        .resource::<brume_bevy::FogRenderer>()
        .light_shadow_faces;
    assert_eq!(faces, 6, "the shadowed point light's 6 cube faces from Bevy");
    let image = app.screenshot(8).expect("a screenshot");
    let (frames, after, error) = fog(&app);
    assert!(frames >= 4, "the fog was recorded into {frames} frames");
    assert_eq!(error, None);
    assert_eq!(warm, after, "pipelines created after warm-up");
    // The profiler's scopes reached Bevy's diagnostics.
    let store = app.app.world().resource::<bevy::diagnostic::DiagnosticsStore>();
    for pass in ["density_lighting", "scatter", "apply"] {
        let d = store.get(&brume_bevy::timings::path(pass)).expect("registered");
        let ms = d.value().unwrap_or(0.0);
        eprintln!("brume/{pass}: {ms:.2} ms (Bevy diagnostics)");
        assert!(ms > 0.0, "no GPU time for {pass} in Bevy's diagnostics");
    }
    // Resize follows the target: the fog resizes with it and goes on without errors.
    let before = fog(&app).0;
    let resized =
        bevy::render::render_resource::Extent3d { width: 256, height: 144, depth_or_array_layers: 1 };
    app.app.world_mut().resource_mut::<Assets<Image>>().get_mut(&app.target).expect("target").resize(resized);
    for _ in 0..3 {
        app.frame();
    }
    let (after_resize, _, error) = fog(&app);
    assert_eq!(error, None);
    assert!(after_resize >= before + 2, "fog frames after the resize: {before} -> {after_resize}");
    drop(messenger);
    assert_eq!(log.error_count(), 0, "validation errors: {:#?}", log.messages());

    // The fog-only composite against `brume render` of the same file (exact frames both).
    let bevy_s = brume_lab::image_io::RgbImage {
        width: w,
        height: h,
        pixels: (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let c = image.get_color_at(x, y).expect("pixel").to_linear();
                [c.red, c.green, c.blue]
            })
            .collect(),
    };
    let lab = brume_lab::render::render(
        &scene,
        &brume_lab::render::RenderOptions { frames: 1, validation: true, ..Default::default() },
    )
    .expect("brume render");
    assert_eq!(lab.validation_errors, 0);
    let keep: Vec<bool> = brume_lab::compare::light_cores(&scene.fog, w, h, brume_lab::compare::CORE_DEGREES)
        .into_iter()
        .map(|core| !core)
        .collect();
    let stats = brume_lab::compare::stats_where(&bevy_s, &lab.inscatter, Some(&keep)).expect("stats");
    eprintln!(
        "Bevy vs brume render, S outside light cores: relative RMSE {:.4}, mean ratio {:.4}, p99 {:.3e}",
        stats.relative_rmse, stats.mean_ratio, stats.p99_abs
    );
    if let Ok(dir) = std::env::var("BRUME_BEVY_OUT") {
        let d = std::path::Path::new(&dir);
        let _ = std::fs::create_dir_all(d);
        let _ = brume_lab::image_io::write_exr(&d.join("bevy_s.exr"), &bevy_s);
        let _ = brume_lab::image_io::write_exr(&d.join("brume_s.exr"), &lab.inscatter);
    }
    assert!(stats.relative_rmse <= 0.02, "S relative RMSE {:.4} > 2%", stats.relative_rmse);
}

/// The plugin added after `DefaultPlugins` is too late to ask for the device's features:
/// the fog stays off and says why, Bevy renders on, nothing panics, validation stays clean.
#[test]
fn plugin_added_after_default_plugins_leaves_the_fog_off() {
    let scene = brume_scene::Scene::load(&scene_path()).expect("scene");
    let mut app = Headless::with_plugin_order(160, 90, TextureFormat::Rgba16Float, false);
    let messenger = messenger(app.app.world().resource::<RenderDevice>());
    let log = messenger.log();
    let opts = SpawnOptions {
        target: Some(app.render_target()),
        exposure: UNIT_EXPOSURE,
        black_surfaces: false,
        tonemapping: Tonemapping::None,
        fog: true,
    };
    app.spawn(&scene, opts);
    assert!(app.screenshot(8).is_some(), "Bevy renders on");
    let r = app.app.get_sub_app(bevy::render::RenderApp).expect("render app");
    let fog = r.world().resource::<brume_bevy::FogRenderer>();
    assert_eq!(fog.frames, 0);
    let reason = fog.off_reason().unwrap_or_default().to_string();
    assert!(reason.contains("before DefaultPlugins"), "off reason: {reason:?}");
    drop(messenger);
    assert_eq!(log.error_count(), 0, "validation errors: {:#?}", log.messages());
}
