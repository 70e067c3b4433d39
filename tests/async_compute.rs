//! Async compute: the fog's compute phase in its own command buffer on the compute queue
//! (lavapipe: the graphics queue, same submissions and semaphores), apply on graphics.
//! `cargo test async` runs these (and brume-vk's queue-selection tests).
use brume_cli::render::{render, RenderOptions, COMPUTE_SUBMIT_SCOPE};
use brume_fog::{Executor, FogPlugin, FogPluginDesc};
use brume_host::{AsyncFrames, Host, HostDesc};
use brume_tests::root;
use brume_vk::{plan_queues, vk, Device, QueueFamilyDesc, QueuePlan};

/// One device at a time in this binary: once, in CI, with these tests' devices working in
/// parallel threads, lavapipe (Mesa 22.3) crashed the process (SIGSEGV) mid-test. The
/// crash came back serialised, and its cause was the async ring's drop (the last test
/// here, docs/toolchain.md); one device at a time is kept as the cheaper thing to debug.
static ONE_DEVICE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_device_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_DEVICE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn asset(name: &str) -> brume_scene::Scene {
    brume_scene::Scene::load(&root().join("assets/scenes").join(name)).expect("scene")
}

#[test]
fn async_and_inline_paths_give_identical_images() {
    let _alone = one_device_at_a_time();
    for name in ["default.toml", "shadowed_lights.toml", "god_rays.toml"] {
        // Bit identity of exact frames. Under temporal reprojection the inline path's early
        // out marks skipped cells in the history, and the fetch of a neighbour weighs them at
        // float roundoff, so the two paths differ in the last bits there.
        let mut s = asset(name);
        s.fog.settings.temporal = None;
        // The async plan has no near lights and no sun edges (docs/async-compute.md): the
        // inline path is compared with them switched off.
        let opts = |async_compute| RenderOptions {
            width: Some(96),
            height: Some(54),
            frames: 3,
            validation: true,
            async_compute,
            no_near_lights: !async_compute,
            no_sun_edges: !async_compute,
            ..Default::default()
        };
        let a = render(&s, &opts(true)).expect("async");
        let i = render(&s, &opts(false)).expect("inline");
        assert!(!a.plan.variants.iter().any(|v| v == "near_lights"), "{name}: {:?}", a.plan.variants);
        assert!(!a.plan.variants.iter().any(|v| v == "sun_edges"), "{name}: {:?}", a.plan.variants);
        if name != "god_rays.toml" {
            assert!(
                a.plan.omitted.iter().any(|(w, why)| w == "near_lights" && why.contains("async")),
                "{name}: {:?}",
                a.plan.omitted
            );
        }
        assert_eq!(a.validation_errors + i.validation_errors, 0, "{name}");
        assert_eq!(a.inscatter.pixels, i.inscatter.pixels, "{name}: S");
        assert_eq!(a.transmittance.pixels, i.transmittance.pixels, "{name}: T");
        assert_eq!(a.final_color.pixels, i.final_color.pixels, "{name}: composite");
        // The async plan says why the early out is gone.
        assert!(!a.plan.passes.iter().any(|p| p == "depth_tiles"), "{name}: {:?}", a.plan.passes);
        if i.plan.passes.iter().any(|p| p == "depth_tiles") {
            assert!(
                a.plan.omitted.iter().any(|(w, why)| w == "early_out" && why.contains("async")),
                "{name}"
            );
        }
    }
}

#[test]
fn async_trace_shows_the_compute_phase_on_its_own_track() {
    let _alone = one_device_at_a_time();
    let r = render(
        &asset("default.toml"),
        &RenderOptions {
            width: Some(96),
            height: Some(54),
            frames: 3,
            async_compute: true,
            ..Default::default()
        },
    )
    .expect("render");
    let json: serde_json::Value = serde_json::from_str(&r.trace.chrome_trace_json(&r.device)).expect("json");
    let events = json["traceEvents"].as_array().expect("events");
    let track = |name: &str| {
        events
            .iter()
            .find(|e| e["ph"] == "M" && e["args"]["name"] == name)
            .map(|e| e["tid"].as_u64().unwrap())
            .unwrap_or_else(|| panic!("no {name} track"))
    };
    let (graphics, compute) = (track("graphics queue"), track("compute queue"));
    let on = |tid: u64| -> Vec<&str> {
        events
            .iter()
            .filter(|e| e["ph"] == "X" && e["tid"] == tid)
            .map(|e| e["name"].as_str().unwrap())
            .collect()
    };
    for pass in [COMPUTE_SUBMIT_SCOPE, "fog_constants", "density_lighting", "scatter"] {
        assert!(on(compute).contains(&pass), "{pass} not on the compute track: {:?}", on(compute));
        assert!(!on(graphics).contains(&pass), "{pass} on the graphics track");
    }
    for pass in ["sun_cascades", "surface", "apply"] {
        assert!(on(graphics).contains(&pass) && !on(compute).contains(&pass), "{pass}");
    }
    for p in &r.passes {
        let expected = if ["fog_constants", "light_bins", "density_lighting", "temporal", "scatter"]
            .contains(&p.name.as_str())
        {
            "compute"
        } else {
            "graphics"
        };
        assert_eq!(p.queue, expected, "{}", p.name);
    }
}

#[test]
fn async_sync_validation_clean_over_many_frames_with_changing_plans() {
    let _alone = one_device_at_a_time();
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let base = asset("default.toml");
    // Four plans in turn: everything; no sun; no lights; no medium.
    let mut scenes = vec![base.fog.clone(); 4];
    scenes[1].sun = None;
    scenes[2].lights.clear();
    scenes[3].medium.scattering = brume_fog::glam::Vec3::ZERO;
    scenes[3].medium.absorption = brume_fog::glam::Vec3::ZERO;
    let size = [96, 54];
    let scenes: Vec<_> = scenes
        .into_iter()
        .map(|mut s| {
            s.camera.aspect = size[0] as f32 / size[1] as f32;
            s
        })
        .collect();
    let host = Host::new(&HostDesc {
        device: &device,
        geometry: &base.geometry,
        size,
        shadow_resolution: 256,
        light_shadow_faces: 0,
        light_shadow_resolution: 64,
    })
    .expect("host");
    let mut fog = FogPlugin::new(&FogPluginDesc {
        device: &device,
        settings: &base.fog.settings,
        scene: None,
        output_size: size,
        frames_in_flight: 2,
        sun_atlas: Some(host.sun_atlas_desc()),
        debug_outputs: true,
    })
    .expect("plugin");
    let mut frames = AsyncFrames::new(&device, 2).expect("frames");
    let mut plans = Vec::new();
    for f in 0..16 {
        let scene = &scenes[f % 4];
        let a = frames.begin().expect("begin");
        let shadows = host
            .record_shadows(&mut Executor::new(&device, a.shadows, None, "graphics"), scene)
            .expect("shadows");
        let inputs = host.frame_inputs(&shadows, frames.serials().expect("serial").into());
        fog.record_compute(&mut Executor::new(&device, a.compute, None, "compute"), scene, &inputs)
            .expect("compute");
        host.record_surfaces(&mut Executor::new(&device, a.surfaces, None, "graphics"), scene)
            .expect("surfaces");
        fog.record_apply(&mut Executor::new(&device, a.apply, None, "graphics"), &inputs).expect("apply");
        plans.push(fog.last_plan().expect("plan").variant);
        frames.submit().expect("submit");
    }
    frames.wait_all().expect("wait");
    plans.dedup();
    assert!(plans.len() >= 8, "the plans alternate: {plans:?}");
    // Misuse: an apply with no compute phase, a second compute phase before the apply.
    let a = frames.begin().expect("begin");
    let shadows = host
        .record_shadows(&mut Executor::new(&device, a.shadows, None, "graphics"), &scenes[0])
        .expect("shadows");
    let inputs = host.frame_inputs(&shadows, frames.serials().expect("serial").into());
    let e = fog
        .record_apply(&mut Executor::new(&device, a.apply, None, "graphics"), &inputs)
        .expect_err("no compute phase");
    assert!(e.to_string().contains("record_apply"), "{e}");
    fog.record_compute(&mut Executor::new(&device, a.compute, None, "compute"), &scenes[0], &inputs)
        .expect("compute");
    let e = fog
        .record_compute(&mut Executor::new(&device, a.compute, None, "compute"), &scenes[0], &inputs)
        .expect_err("twice");
    assert!(e.to_string().contains("record_apply"), "{e}");
    fog.record_apply(&mut Executor::new(&device, a.apply, None, "graphics"), &inputs).expect("apply");
    host.record_surfaces(&mut Executor::new(&device, a.surfaces, None, "graphics"), &scenes[0])
        .expect("surfaces");
    frames.submit().expect("submit");
    frames.wait_all().expect("wait");
    drop(frames);
    drop(fog);
    drop(host);
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}

#[test]
fn async_queue_selection_over_synthetic_family_tables() {
    use vk::QueueFlags as F;
    let f = |flags, count| QueueFamilyDesc { flags, count, timestamp_bits: 64 };
    let (g, c, t) = (F::GRAPHICS, F::COMPUTE, F::TRANSFER);
    // NVIDIA-like: a compute-only family of 8 queues.
    let nvidia = plan_queues(&[f(g | c | t, 16), f(t, 2), f(c | t, 8)]).expect("plan");
    assert_eq!(nvidia, QueuePlan { graphics: (0, 0), compute: (2, 0) });
    // AMD-like: several compute-only queues in family 1.
    assert_eq!(plan_queues(&[f(g | c | t, 1), f(c | t, 4), f(t, 2)]).expect("plan").compute, (1, 0));
    // Intel-like: one family, no async compute: the same queue.
    let intel = plan_queues(&[f(g | c | t, 1)]).expect("plan");
    assert!(!intel.has_async_compute());
    // lavapipe-like, and this device.
    let device = Device::new_validated().expect("device");
    assert_eq!(device.has_async_compute(), device.compute_queue().family != device.graphics_queue().family);
    assert_eq!(device.sharing_families().len(), if device.has_async_compute() { 2 } else { 1 });
}

#[test]
fn async_frames_can_be_dropped_as_soon_as_their_last_frame_is_done() {
    // Mesa's runtime (lavapipe's timelines are emulated) releases a batch's wait on
    // `compute_done` on its submit thread after the batch's `frame_done` signal is visible
    // to the host: destroying the semaphores on that signal alone once crashed CI (a
    // freed mutex locked). Dropping a ring right after its last frame, many times, catches
    // a drop that does not wait for the device's submissions to be retired.
    let _alone = one_device_at_a_time();
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    for _ in 0..2000 {
        let mut frames = AsyncFrames::new(&device, 2).expect("frames");
        for _ in 0..2 {
            frames.begin().expect("begin");
            frames.submit().expect("submit");
        }
        frames.wait_all().expect("wait");
        drop(frames);
    }
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}
