//! A real drop-in: an engine's own device and images, frames in flight, per-frame inputs
//! with their sizes and layouts, the engine's matrices, no blocking submit. `cargo test
//! drop_in` runs them.
use brume_fog::glam::{Mat4, Vec3};
use brume_fog::{
    Camera, DepthEncoding, Executor, FogPlugin, FogPluginDesc, FogScene, FogSettings, FrameSerial,
    FrameShadows, HostImage,
};
use brume_foreign_host::{run, Options};
use brume_host::{Host, HostDesc};
use brume_vk::{vk, Device, DeviceDesc, InstanceDesc};
use std::sync::Arc;

/// A named edit of otherwise good frame inputs.
type Edit = (&'static str, Box<dyn Fn(&mut brume_fog::FrameInputs)>);

#[test]
fn drop_in_foreign_host_two_frames_in_flight_resize_and_copies_run_clean() {
    for (name, opts) in [
        ("reversed-Z infinite", Options::default()),
        (
            "forward-Z finite, jittered",
            Options { forward_depth: true, jitter_px: [0.37, -0.21], ..Default::default() },
        ),
        ("three frames in flight", Options { frames_in_flight: 3, frames_per_size: 5, ..Default::default() }),
        ("two records a frame", Options { records_per_frame: 2, ..Default::default() }),
    ] {
        let r = run(&opts).expect("the foreign host runs");
        eprintln!("{name}: {r:?}");
        assert_eq!(r.validation_errors, 0, "{name}: {:#?}", r.validation_messages);
        assert!(r.fog_errors.is_empty(), "{name}: {:?}", r.fog_errors);
        assert_eq!(r.blocking_submits, 0, "{name}: Brume blocked the engine's queue");
        assert!(r.relative_error < 0.01, "{name}: composite {:?} vs closed form {:?}", r.centre, r.expected);
        assert_eq!(r.frames, 2 * opts.frames_per_size);
    }
}

fn small_scene() -> brume_scene::Scene {
    brume_tests::scene(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 64\nheight = 36\n\
         [fog]\nresolution = [32, 18, 16]\n[medium]\nscattering = [0.02, 0.02, 0.02]\n\
         [sun]\ndirection_to_sun = [0.0, 0.6, -0.8]\nilluminance = [5.0, 5.0, 5.0]\n\
         [[box]]\nmin = [-20.0, 0.0, -30.0]\nmax = [20.0, 10.0, -29.0]\n",
    )
}

fn plugin(device: &Arc<Device>, scene: &FogScene, size: [u32; 2], host: &Host) -> FogPlugin {
    FogPlugin::new(&FogPluginDesc {
        device,
        settings: &scene.settings,
        scene: None,
        output_size: size,
        frames_in_flight: 2,
        sun_atlas: Some(host.sun_atlas_desc()),
        debug_outputs: false,
    })
    .expect("plugin")
}

#[test]
fn drop_in_mismatched_sizes_and_wrong_layouts_are_errors_before_anything_is_recorded() {
    // No validation layer: the plugin's own checks must catch these.
    let device = Device::new(&DeviceDesc {
        instance: InstanceDesc { validation: false, sync_validation: false, ..Default::default() },
        device_name: None,
        extensions: Vec::new(),
    })
    .expect("device");
    let scene = small_scene();
    let host_at = |size: [u32; 2]| {
        Host::new(&HostDesc {
            device: &device,
            geometry: &scene.geometry,
            size,
            shadow_resolution: 256,
            light_shadow_faces: 0,
            light_shadow_resolution: 64,
        })
        .expect("host")
    };
    let host = host_at([32, 18]);
    let mut fog = plugin(&device, &scene.fog, [64, 36], &host);
    let shadows = FrameShadows::default();
    let cases: Vec<Edit> = vec![
        ("inputs.depth", Box::new(|_| {})), // the host's images are 32x18, the fog's output 64x36
    ];
    for (n, (field, edit)) in cases.iter().enumerate() {
        let mut inputs = host.frame_inputs(&shadows, FrameSerial::after_wait(n as u64 + 1));
        edit(&mut inputs);
        let err = device
            .submit_and_wait(|cmd| {
                let mut exec = Executor::new(&device, cmd, None, "graphics");
                Ok(fog.record(&mut exec, &scene.fog, &inputs))
            })
            .expect("submit");
        let msg = err.expect_err("a size mismatch must be an error").to_string();
        assert!(msg.contains(field) && msg.contains("32x18"), "{msg}");
    }
    // Right sizes, wrong things: each one named.
    let host = host_at([64, 36]);
    let bad: Vec<Edit> = vec![
        ("inputs.color", Box::new(|i| i.color.layout = vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)),
        ("inputs.depth", Box::new(|i| i.depth.format = vk::Format::R8G8B8A8_UNORM)),
        ("inputs.target", Box::new(|i| i.target.image.layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)),
        ("inputs.target", Box::new(|i| i.target.image.format = vk::Format::R8G8B8_SRGB)),
        ("inputs.sun_atlas", Box::new(|i| i.sun_atlas.as_mut().unwrap().extent = [100, 100])),
        ("inputs.depth", Box::new(|i| i.depth.view = vk::ImageView::null())),
    ];
    for (n, (field, edit)) in bad.iter().enumerate() {
        // Record once so the host's images hold something, then the broken inputs.
        let result = device
            .submit_and_wait(|cmd| {
                let mut exec = Executor::new(&device, cmd, None, "graphics");
                let shadows = match host.record(&mut exec, &scene.fog) {
                    Ok(s) => s,
                    Err(e) => return Ok(Err(format!("host: {e}"))),
                };
                let mut inputs = host.frame_inputs(&shadows, FrameSerial::after_wait(n as u64 + 1));
                edit(&mut inputs);
                Ok(fog.record(&mut exec, &scene.fog, &inputs).map_err(|e| e.to_string()))
            })
            .expect("submit");
        let msg = result.expect_err("must be refused");
        assert!(msg.contains(field), "{field}: {msg}");
    }
}

#[test]
fn drop_in_per_frame_calls_never_block_and_resize_keeps_working() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let scene = small_scene();
    let host = Host::new(&HostDesc {
        device: &device,
        geometry: &scene.geometry,
        size: [64, 36],
        shadow_resolution: 256,
        light_shadow_faces: 0,
        light_shadow_resolution: 64,
    })
    .expect("host");
    let before = device.blocking_submits();
    let mut fog = plugin(&device, &scene.fog, [64, 36], &host);
    let mut ring = brume_vk::FramesInFlight::new(&device, device.graphics_queue().family, 2).expect("ring");
    for _ in 0..3 {
        let cmd = ring.begin().expect("begin");
        let mut exec = Executor::new(&device, cmd, None, "graphics");
        let shadows = host.record(&mut exec, &scene.fog).expect("host");
        let serial = ring.serials().expect("serial").into();
        fog.record(&mut exec, &scene.fog, &host.frame_inputs(&shadows, serial)).expect("fog");
        ring.submit(device.graphics_queue()).expect("submit");
    }
    fog.resize([48, 27]).expect("resize");
    assert_eq!(fog.output_size(), [48, 27]);
    assert_eq!(device.blocking_submits(), before, "FogPlugin::new, record or resize submitted and waited");
    ring.wait_all().expect("wait");
    drop(fog);
    drop(host);
    drop(ring);
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}

#[test]
fn drop_in_camera_from_matrices_gives_the_look_at_cameras_rays_and_depth() {
    let look = Camera {
        position: Vec3::new(1.0, 2.0, 3.0),
        look_at: Vec3::new(-4.0, 3.0, -20.0),
        fov_y_deg: 50.0,
        near: 0.1,
        aspect: 1.5,
        ..Default::default()
    };
    let view = Mat4::look_at_rh(look.position, look.look_at, Vec3::Y);
    let mut proj = Mat4::perspective_infinite_reverse_rh(50f32.to_radians(), 1.5, 0.1);
    proj.y_axis.y = -proj.y_axis.y;
    let cam = Camera::from_matrices(view, proj).expect("perspective");
    for (i, j) in [(0, 0), (63, 41), (120, 79)] {
        let (a, b) = (look.pixel_ray(i, j, 120, 80), cam.pixel_ray(i, j, 120, 80));
        assert!((a - b).length() < 1e-5, "{i},{j}: {a} vs {b}");
    }
    assert_eq!(cam.depth_encoding(), DepthEncoding::reversed_infinite(0.1));
    assert!((cam.near - 0.1).abs() < 1e-6);
    // The clip rows the host rasterises with reproduce the engine's matrix.
    let rows = cam.clip_rows();
    let m = proj * view;
    for (r, row) in rows.iter().enumerate() {
        for (c, &x) in row.iter().enumerate() {
            assert!((x - m.row(r)[c]).abs() < 1e-4, "row {r} col {c}: {x} vs {}", m.row(r)[c]);
        }
    }
    // Forward Z, finite far: z = b / (d - a) gives the near and far planes back.
    let mut fwd = Mat4::perspective_rh(50f32.to_radians(), 1.5, 0.1, 300.0);
    fwd.y_axis.y = -fwd.y_axis.y;
    let e = Camera::from_matrices(view, fwd).expect("forward").depth_encoding();
    assert!(
        (e.view_depth(0.0).unwrap() - 0.1).abs() < 1e-5 && (e.view_depth(1.0).unwrap() - 300.0).abs() < 0.1
    );
    // Refused with a reason: orthographic, and a projection with y up.
    let ortho = Mat4::orthographic_rh(-1.0, 1.0, -1.0, 1.0, 0.1, 10.0);
    assert!(Camera::from_matrices(view, ortho).unwrap_err().to_string().contains("orthographic"));
    let up = Mat4::perspective_infinite_reverse_rh(1.0, 1.5, 0.1);
    assert!(Camera::from_matrices(view, up).unwrap_err().to_string().contains("y down"));
}

#[test]
fn drop_in_plain_data_has_the_documented_defaults() {
    let s = FogScene::default();
    assert_eq!(s.settings, FogSettings::default());
    assert!(s.sun.is_none() && s.lights.is_empty());
    let light = brume_fog::LocalLight::default();
    assert!(light.atmosphere && light.dimmed_by_medium && !light.shadows && light.volumetric_scale == 1.0);
    let sun = brume_fog::Sun::default();
    assert!(sun.shadows && sun.dimmed_by_medium);
    // The scene loader takes the same defaults where a file leaves a key out.
    let parsed = brume_tests::scene(
        "format = 1\n[camera]\nposition = [0.0, 1.0, 0.0]\nlook_at = [0.0, 1.0, -1.0]\n\
         [sun]\ndirection_to_sun = [0.0, 1.0, 0.0]\nilluminance = [1.0, 1.0, 1.0]\n\
         [[light]]\nkind = \"point\"\nposition = [0.0, 1.0, -3.0]\nintensity = [1.0, 1.0, 1.0]\n",
    );
    let l = &parsed.fog.lights[0];
    assert_eq!(
        (l.atmosphere, l.shadows, l.dimmed_by_medium),
        (light.atmosphere, light.shadows, light.dimmed_by_medium)
    );
    let s = parsed.fog.sun.as_ref().unwrap();
    assert_eq!((s.shadows, s.dimmed_by_medium), (sun.shadows, sun.dimmed_by_medium));
    let _: HostImage; // the per-frame image description is public plain data too
}
