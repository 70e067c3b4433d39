//! The ECS bridge on the GPU: a scene spawned into bevy_ecs and into hecs, animated for a
//! few frames and uploaded through dirty slot ranges only, renders the same image as the
//! scene loaded from TOML. `cargo test ecs_bridge` runs it.
use bevy_app::App;
use brume_ecs::{
    AtmosphereLight, BrumeFog, BrumePlugin, DirectionalLight, FogCamera, HecsBridge, PointLight, SpotLight,
};
use brume_fog::{Executor, FogPlugin, FogPluginDesc, FogScene, LightChanges, LightKind, LocalLight};
use brume_host::{Host, HostDesc};
use brume_tests::root;
use brume_vk::{vk, Device, FramesInFlight, Image};
use std::ops::Range;
use std::sync::Arc;

const SIZE: [u32; 2] = [96, 54];

fn floats(image: &Image, device: &Arc<Device>) -> Vec<f32> {
    let bytes = image.read_back(device, vk::ImageLayout::GENERAL).expect("read back");
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// One frame: the scene and the light slots to upload (`None`: all).
type Frame = (FogScene, Option<Vec<Range<u32>>>);

/// Renders one frame per item of `frames` (scene and the light slots to upload, `None`:
/// all) with two frames in flight, and returns the last frame's S and T.
fn render(
    device: &Arc<Device>,
    geometry: &brume_scene::Geometry,
    frames: &mut dyn FnMut(u32) -> Option<Frame>,
) -> (Vec<f32>, Vec<f32>) {
    let first = frames(0).expect("a first frame");
    let host = Host::new(&HostDesc {
        device,
        geometry,
        size: SIZE,
        shadow_resolution: 512,
        light_shadow_faces: brume_host::light_shadows::face_count(&first.0),
        light_shadow_resolution: 128,
    })
    .expect("host");
    let mut fog = FogPlugin::new(&FogPluginDesc {
        device,
        settings: &first.0.settings,
        scene: None,
        output_size: SIZE,
        frames_in_flight: 2,
        sun_atlas: Some(host.sun_atlas_desc()),
        debug_outputs: true,
    })
    .expect("plugin");
    let mut ring = FramesInFlight::new(device, device.graphics_queue().family, 2).expect("ring");
    let mut next = Some(first);
    let mut f = 0;
    while let Some((scene, ranges)) = next {
        let cmd = ring.begin().expect("begin");
        let mut exec = Executor::new(device, cmd, None, "graphics");
        let shadows = host.record(&mut exec, &scene).expect("host");
        let mut inputs = host.frame_inputs(&shadows, ring.serials().expect("serial").into());
        if let Some(r) = &ranges {
            inputs.light_changes = LightChanges::Ranges(r);
        }
        fog.record(&mut exec, &scene, &inputs).expect("fog");
        ring.submit(device.graphics_queue()).expect("submit");
        f += 1;
        next = frames(f);
    }
    ring.wait_all().expect("wait");
    let (s, t) = fog.debug_outputs().expect("debug outputs");
    (floats(s, device), floats(t, device))
}

fn max_rel_diff(a: &[f32], b: &[f32]) -> f64 {
    let scale = b.iter().fold(0.0f32, |m, &x| m.max(x.abs())).max(1e-30) as f64;
    a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).abs() / scale).fold(0.0, f64::max)
}

fn fog_camera(scene: &FogScene) -> FogCamera {
    FogCamera {
        camera: scene.camera.clone(),
        settings: scene.settings.clone(),
        medium: scene.medium.clone(),
        ambient: scene.ambient,
    }
}

/// The scene's sun as the bridge's component.
fn directional(sun: &brume_fog::Sun) -> DirectionalLight {
    DirectionalLight {
        direction_to_sun: sun.direction_to_sun,
        illuminance: sun.illuminance,
        shadows: sun.shadows,
        dimmed_by_medium: sun.dimmed_by_medium,
    }
}

/// The scene's light as the bridge's components.
enum Lamp {
    Point(PointLight),
    Spot(SpotLight),
}

fn lamp(l: &LocalLight) -> Lamp {
    match l.kind {
        LightKind::Point => Lamp::Point(PointLight {
            position: l.position,
            intensity: l.intensity,
            range: l.range,
            shadows: l.shadows,
            dimmed_by_medium: l.dimmed_by_medium,
        }),
        LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } => Lamp::Spot(SpotLight {
            position: l.position,
            direction,
            intensity: l.intensity,
            range: l.range,
            inner_angle_deg,
            outer_angle_deg,
            shadows: l.shadows,
            dimmed_by_medium: l.dimmed_by_medium,
        }),
    }
}

#[test]
fn ecs_bridge_dirty_uploads_render_the_toml_scene() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    for name in ["default.toml", "shadowed_lights.toml"] {
        let mut scene = brume_scene::Scene::load(&root().join("assets/scenes").join(name)).expect("scene");
        // Exact frames: the lights move and come back, and this compares the last frame
        // with the file's to 1e-6 (temporal history would still hold the moved light).
        scene.fog.settings.temporal = None;
        let toml = &scene.fog;
        let mut once = Some((toml.clone(), None));
        let (s_ref, t_ref) = render(&device, &scene.geometry, &mut |_| once.take());

        // bevy_ecs: a decoy light takes slot 0 and is despawned (an empty slot on the GPU),
        // the scene's lights follow, an unflagged light is never gathered; the first light
        // moves for three frames and comes back.
        let mut app = App::new();
        app.add_plugins(BrumePlugin);
        let w = app.world_mut();
        w.spawn(fog_camera(toml));
        if let Some(sun) = &toml.sun {
            w.spawn((directional(sun), AtmosphereLight::default()));
        }
        let decoy = w.spawn((PointLight::default(), AtmosphereLight::default())).id();
        let mut first = None;
        for l in &toml.lights {
            let marker = AtmosphereLight { volumetric_scale: l.volumetric_scale };
            let e = match lamp(l) {
                Lamp::Point(p) if l.atmosphere => w.spawn((p, marker)).id(),
                Lamp::Spot(s) if l.atmosphere => w.spawn((s, marker)).id(),
                Lamp::Point(p) => w.spawn(p).id(),
                Lamp::Spot(s) => w.spawn(s).id(),
            };
            first.get_or_insert(e);
        }
        w.spawn(PointLight { intensity: brume_fog::glam::Vec3::splat(100.0), ..Default::default() });
        let first = first.expect("the scene has lights");
        let home = app.world().get::<PointLight>(first).map(|p| p.position);
        let mut uploaded = Vec::new();
        let (s_ecs, t_ecs) = render(&device, &scene.geometry, &mut |f| {
            if f == 6 {
                return None;
            }
            if f == 1 {
                app.world_mut().despawn(decoy);
            }
            if let (Some(mut p), Some(home)) = (app.world_mut().get_mut::<PointLight>(first), home) {
                p.position =
                    if (1..4).contains(&f) { home + brume_fog::glam::Vec3::X * f as f32 } else { home };
            }
            app.update();
            let mut fog = app.world_mut().resource_mut::<BrumeFog>();
            let ranges = fog.gathered.dirty_ranges().to_vec();
            uploaded.push(ranges.clone());
            let frame = fog.gathered.scene().clone();
            fog.gathered.mark_uploaded();
            Some((frame, Some(ranges)))
        });
        eprintln!("{name}: bevy dirty ranges per frame {uploaded:?}");
        assert_eq!(uploaded[5], Vec::<Range<u32>>::new(), "a static frame uploads nothing");
        assert!(uploaded[1].contains(&(0..2)) || uploaded[1].contains(&(0..1)), "{uploaded:?}");
        for (what, a, b) in [("S", &s_ecs, &s_ref), ("T", &t_ecs, &t_ref)] {
            let d = max_rel_diff(a, b);
            eprintln!("{name}: bevy {what} max difference {d:.2e} of the largest value");
            assert!(d < 1e-6, "{name}: {what} from the bevy bridge differs by {d}");
        }

        // hecs: the same scene, lights spawned in reverse (other slots), gathered each frame.
        let mut world = hecs::World::new();
        world.spawn((fog_camera(toml),));
        if let Some(sun) = &toml.sun {
            world.spawn((directional(sun), AtmosphereLight::default()));
        }
        for l in toml.lights.iter().rev().filter(|l| l.atmosphere) {
            let marker = AtmosphereLight { volumetric_scale: l.volumetric_scale };
            match lamp(l) {
                Lamp::Point(p) => world.spawn((p, marker)),
                Lamp::Spot(s) => world.spawn((s, marker)),
            };
        }
        let mut bridge = HecsBridge::default();
        let (s_hecs, t_hecs) = render(&device, &scene.geometry, &mut |f| {
            if f == 3 {
                return None;
            }
            bridge.gather(&world);
            let ranges = bridge.gathered.dirty_ranges().to_vec();
            let frame = bridge.gathered.scene().clone();
            bridge.gathered.mark_uploaded();
            Some((frame, Some(ranges)))
        });
        for (what, a, b) in [("S", &s_hecs, &s_ref), ("T", &t_hecs, &t_ref)] {
            let d = max_rel_diff(a, b);
            eprintln!("{name}: hecs {what} max difference {d:.2e} of the largest value");
            // Reversed slots sum the lights in another order and put their shadow faces
            // in other atlas tiles (1.1e-5 measured on shadowed_lights): rounding only.
            assert!(d < 1e-4, "{name}: {what} from the hecs bridge differs by {d}");
        }
    }
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}
