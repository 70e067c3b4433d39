//! Gather and upload with 10 000 flagged lights, when 1% and when all of them change per
//! frame, in bevy_ecs and in hecs. "Upload" is what `FogPlugin::record` does with the
//! dirty ranges before its vkCmdUpdateBuffer calls: pack those slots into bytes.
//! `cargo bench -p brume-ecs`; numbers in docs/ecs-bridge.md.
use bevy_ecs::prelude::*;
use brume_data::glam::Vec3;
use brume_data::LightShadows;
use brume_ecs::{AtmosphereLight, BrumeFog, FogCamera, HecsBridge, PointLight};
use criterion::{criterion_group, criterion_main, Criterion};
use std::time::{Duration, Instant};

const LIGHTS: usize = 10_000;

fn light(i: usize, t: f32) -> PointLight {
    let a = i as f32 * 0.618;
    PointLight {
        position: Vec3::new(a.cos() * 50.0 + t, 2.0, a.sin() * 50.0),
        range: Some(6.0),
        ..Default::default()
    }
}

/// What the plugin does with the dirty ranges: pack them.
fn upload(lights: &[brume_data::LocalLight], ranges: &[std::ops::Range<u32>], bytes: &mut Vec<u8>) {
    bytes.clear();
    let shadows = LightShadows::default();
    for r in ranges {
        brume_fog::GpuLight::pack_slots(lights, &shadows, r.start as usize..r.end as usize, bytes);
    }
}

fn bench(c: &mut Criterion) {
    for (label, changed) in [("1% change", LIGHTS / 100), ("all change", LIGHTS)] {
        // bevy_ecs, with the bridge's systems in a bare schedule.
        let mut world = World::new();
        world.init_resource::<BrumeFog>();
        world.spawn(FogCamera::default());
        let entities: Vec<Entity> =
            (0..LIGHTS).map(|i| world.spawn((light(i, 0.0), AtmosphereLight::default())).id()).collect();
        let mut schedule = Schedule::default();
        brume_ecs::add_systems(&mut schedule);
        let mut bytes = Vec::new();
        let mut frame = 0usize;
        let mut step = |world: &mut World, bytes: &mut Vec<u8>| {
            frame += 1;
            for k in 0..changed {
                let i = (frame * changed + k) % LIGHTS;
                world.get_mut::<PointLight>(entities[i]).unwrap().position = light(i, frame as f32).position;
            }
            let t0 = Instant::now();
            schedule.run(world);
            world.clear_trackers();
            let mut fog = world.resource_mut::<BrumeFog>();
            let (scene, ranges) = fog.gathered.frame();
            upload(&scene.lights, ranges, bytes);
            fog.gathered.mark_uploaded();
            t0.elapsed()
        };
        step(&mut world, &mut bytes);
        c.bench_function(&format!("bevy gather+upload, 10k lights, {label}"), |b| {
            b.iter_custom(|n| (0..n).map(|_| step(&mut world, &mut bytes)).sum::<Duration>())
        });

        let mut world = hecs::World::new();
        world.spawn((FogCamera::default(),));
        let entities: Vec<hecs::Entity> =
            (0..LIGHTS).map(|i| world.spawn((light(i, 0.0), AtmosphereLight::default()))).collect();
        let mut bridge = HecsBridge::default();
        let mut frame = 0usize;
        let mut step = |world: &mut hecs::World, bytes: &mut Vec<u8>| {
            frame += 1;
            for k in 0..changed {
                let i = (frame * changed + k) % LIGHTS;
                world.get::<&mut PointLight>(entities[i]).unwrap().position = light(i, frame as f32).position;
            }
            let t0 = Instant::now();
            bridge.gather(world);
            let (scene, ranges) = bridge.gathered.frame();
            upload(&scene.lights, ranges, bytes);
            bridge.gathered.mark_uploaded();
            t0.elapsed()
        };
        step(&mut world, &mut bytes);
        c.bench_function(&format!("hecs gather+upload, 10k lights, {label}"), |b| {
            b.iter_custom(|n| (0..n).map(|_| step(&mut world, &mut bytes)).sum::<Duration>())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
