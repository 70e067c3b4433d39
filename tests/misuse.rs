//! Misuse an engine can make (docs/host-integration.md, "Rules"): each test commits one
//! under validation and synchronization validation, through the plain-ash foreign host or
//! brume-host, and gets either a `FogError` naming the field, or a correct frame with no
//! validation message. The two rules the plugin cannot check are tested the other way:
//! the validation message the rules table names must appear. `cargo test misuse_`.
use brume_fog::{Executor, FogPlugin, FogPluginDesc, FrameSerial, FrameShadows};
use brume_foreign_host::{run, Misuse, Options, Report};
use brume_host::{Host, HostDesc};
use brume_vk::Device;

fn with(misuse: Misuse) -> Report {
    let r = run(&Options { misuse: Some(misuse), ..Default::default() }).expect("the foreign host runs");
    eprintln!("{misuse:?}: {r:#?}");
    r
}

/// The engine went on after the error: later frames are right and nothing was half-recorded.
fn recovered(r: &Report) {
    assert_eq!(r.validation_errors, 0, "{:#?}", r.validation_messages);
    assert!(r.relative_error < 0.01, "composite {:?} vs closed form {:?}", r.centre, r.expected);
    assert_eq!(r.scopes_in_failed_records, 0, "a failed record recorded passes");
}

fn one_error_naming(r: &Report, field: &str, also: &str) {
    assert_eq!(r.fog_errors.len(), 1, "{:?}", r.fog_errors);
    assert!(r.fog_errors[0].contains(field) && r.fog_errors[0].contains(also), "{:?}", r.fog_errors);
}

#[test]
fn misuse_two_records_a_frame_with_two_frames_in_flight_run_clean() {
    for records_per_frame in [2, 3] {
        let r = run(&Options { records_per_frame, ..Default::default() }).expect("runs");
        assert!(r.fog_errors.is_empty(), "{:?}", r.fog_errors);
        recovered(&r);
    }
}

#[test]
fn misuse_recording_more_frames_in_flight_than_declared_is_an_error_naming_the_serial() {
    // Told 1 frame in flight, the engine records frame 2 before frame 1 finished.
    let r = with(Misuse::FramesInFlightUndercounted);
    one_error_naming(&r, "inputs.serial", "frames_in_flight (1)");
    recovered(&r);
}

#[test]
fn misuse_a_target_without_storage_usage_is_an_error() {
    let r = with(Misuse::TargetWithoutStorage);
    one_error_naming(&r, "inputs.target.usage", "STORAGE");
    recovered(&r);
}

#[test]
fn misuse_a_depth_image_of_another_size_than_the_output_is_an_error() {
    // Its create info says 320x180; the output is 160x90.
    let r = with(Misuse::DepthOfAnotherSize);
    one_error_naming(&r, "inputs.depth", "320x180");
    recovered(&r);
}

#[test]
fn misuse_seventeen_records_in_a_frame_is_an_error_and_the_failed_one_records_nothing() {
    // Frame 1 still holds one slot: the records past the 16th slot are refused, each alone.
    let r = with(Misuse::SeventeenRecordsInAFrame);
    assert!(!r.fog_errors.is_empty());
    assert!(
        r.fog_errors.iter().all(|e| e.contains("inputs.serial") && e.contains("16 frame slots")),
        "{:?}",
        r.fog_errors
    );
    recovered(&r);
}

#[test]
fn misuse_a_profiler_that_refuses_a_scope_leaves_the_frame_whole() {
    let r = with(Misuse::ProfilerRefuses);
    assert!(r.fog_errors.is_empty(), "{:?}", r.fog_errors);
    assert_eq!(r.scope_errors.len(), 1, "{:?}", r.scope_errors);
    assert!(r.scope_errors[0].contains("no room"), "{:?}", r.scope_errors);
    recovered(&r);
}

#[test]
fn misuse_an_image_in_another_layout_than_declared_is_the_validation_layers_to_catch() {
    // The rules table: the plugin cannot see an image's real layout; this message names it.
    let r = with(Misuse::DepthInAnotherLayout);
    assert!(r.fog_errors.is_empty(), "{:?}", r.fog_errors);
    assert!(
        r.validation_messages.iter().any(|m| m.contains("VUID-VkDescriptorImageInfo-imageLayout-00344")),
        "{:#?}",
        r.validation_messages
    );
}

#[test]
fn misuse_a_host_transition_ending_in_stage_none_is_unordered_and_the_rule_fixes_it() {
    // Declared as its clear, a transition that ends in NONE is unordered before the fog.
    let r = with(Misuse::TransitionEndsInNone);
    assert!(r.validation_messages.iter().any(|m| m.contains("SYNC-HAZARD")), "{:#?}", r.validation_messages);
    // As the rule says: the transition ends in the stage declared as its last use.
    let r = with(Misuse::TransitionEndsInAllCommands);
    assert!(r.fog_errors.is_empty(), "{:?}", r.fog_errors);
    recovered(&r);
}

fn small_scene(sun_shadows: bool) -> brume_scene::Scene {
    brume_tests::scene(&format!(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 64\nheight = 36\n\
         [fog]\nresolution = [32, 18, 16]\n[medium]\nscattering = [0.02, 0.02, 0.02]\n\
         [sun]\ndirection_to_sun = [0.0, 0.6, -0.8]\nilluminance = [5.0, 5.0, 5.0]\nshadows = {sun_shadows}\n\
         [[box]]\nmin = [-20.0, 0.0, -30.0]\nmax = [20.0, 10.0, -29.0]\n"
    ))
}

/// brume-host at the small scenes' 64x36, for `scene`'s geometry.
fn small_host(device: &std::sync::Arc<Device>, scene: &brume_scene::Scene) -> Host {
    Host::new(&HostDesc {
        device,
        geometry: &scene.geometry,
        size: [64, 36],
        shadow_resolution: 256,
        light_shadow_faces: 0,
        light_shadow_resolution: 64,
    })
    .expect("host")
}

/// Renders `scenes`, one a frame, with `fog`, waiting for them at the end.
fn frames_with(
    device: &std::sync::Arc<Device>,
    ring: &mut brume_vk::FramesInFlight,
    fog: &mut FogPlugin,
    host: &Host,
    scenes: &[&brume_fog::FogScene],
) {
    for s in scenes {
        let cmd = ring.begin().expect("begin");
        let mut exec = Executor::new(device, cmd, None, "graphics");
        let shadows = host.record(&mut exec, s).expect("host");
        let serial = ring.serials().expect("serial").into();
        fog.record(&mut exec, s, &host.frame_inputs(&shadows, serial)).expect("fog");
        ring.submit(device.graphics_queue()).expect("submit");
    }
    ring.wait_all().expect("wait");
}

#[test]
fn misuse_no_first_frame_hitch_when_the_scene_is_known_and_prepare_for_warms_a_level() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let (shadowed, open) = (small_scene(true), small_scene(false));
    let host = small_host(&device, &shadowed);
    let plugin = |scene: Option<&brume_fog::FogScene>| {
        FogPlugin::new(&FogPluginDesc {
            device: &device,
            settings: &shadowed.fog.settings,
            scene,
            output_size: [64, 36],
            frames_in_flight: 2,
            sun_atlas: Some(host.sun_atlas_desc()),
            debug_outputs: false,
        })
        .expect("plugin")
    };
    let mut rings: Vec<_> = (0..3)
        .map(|_| brume_vk::FramesInFlight::new(&device, device.graphics_queue().family, 2).expect("ring"))
        .collect();
    // Not told the scene: the first frame builds its variant, and says so.
    let mut cold = plugin(None);
    frames_with(&device, &mut rings[0], &mut cold, &host, &[&shadowed.fog]);
    assert!(!cold.hitches().is_empty(), "the first frame built nothing?");
    assert!(cold.hitches().iter().all(|h| h.ms > 0.0 && h.frame == 0), "{:?}", cold.hitches());
    // Told it at creation: no hitch on the frames of that scene.
    let mut warm = plugin(Some(&shadowed.fog));
    frames_with(&device, &mut rings[1], &mut warm, &host, &[&shadowed.fog, &shadowed.fog]);
    assert!(warm.hitches().is_empty(), "{:?}", warm.hitches());
    // A change of plan mid-game (the sun stops casting shadows) is a hitch, unless the
    // level was prepared for.
    frames_with(&device, &mut rings[1], &mut warm, &host, &[&open.fog]);
    assert!(!warm.hitches().is_empty(), "the new plan built nothing?");
    let mut prepared = plugin(None);
    let built = prepared.prepare_for(&shadowed.fog).expect("prepare");
    prepared.prepare_for(&open.fog).expect("prepare");
    assert!(built.len() >= 2, "{built:?}");
    frames_with(&device, &mut rings[2], &mut prepared, &host, &[&shadowed.fog, &open.fog, &shadowed.fog]);
    assert!(prepared.hitches().is_empty(), "{:?}", prepared.hitches());
    drop((cold, warm, prepared, host, rings));
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}

#[test]
fn misuse_resize_beyond_the_devices_limits_is_refused_at_the_call() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let scene = small_scene(true);
    let host = small_host(&device, &scene);
    let mut fog = FogPlugin::new(&FogPluginDesc {
        device: &device,
        settings: &scene.fog.settings,
        scene: Some(&scene.fog),
        output_size: [64, 36],
        frames_in_flight: 2,
        sun_atlas: Some(host.sun_atlas_desc()),
        debug_outputs: true,
    })
    .expect("plugin");
    let max = device.limits().max_image_dimension2_d;
    for size in [[16384, 16384], [max + 1, 16], [16, max + 1]] {
        let e = fog.resize(size).expect_err("refused").to_string();
        assert!(e.contains("output_size"), "{size:?}: {e}");
        assert_eq!(fog.output_size(), [64, 36], "a refused resize changed the plugin");
    }
    // The plugin is as it was: a frame at the old size renders clean.
    let shadows = FrameShadows::default();
    device
        .submit_and_wait(|cmd| {
            let mut exec = Executor::new(&device, cmd, None, "graphics");
            let shadows = host.record(&mut exec, &scene.fog).unwrap_or(shadows);
            fog.record(&mut exec, &scene.fog, &host.frame_inputs(&shadows, FrameSerial::after_wait(1)))
                .map_err(|e| brume_vk::Error::Invalid(e.to_string()))
        })
        .expect("a frame after the refused resize");
    drop((fog, host));
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}
