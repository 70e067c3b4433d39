//! Steady state allocates nothing: 100 frames of gather and dirty-range packing with 1% of
//! 10 000 flagged lights changing, in bevy_ecs (the bridge's systems in a bare schedule)
//! and in hecs, counted by a global allocator.
use bevy_ecs::prelude::*;
use brume_data::glam::Vec3;
use brume_data::LightShadows;
use brume_ecs::{AtmosphereLight, BrumeFog, HecsBridge, PointLight};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const LIGHTS: usize = 10_000;

fn light(i: usize, t: f32) -> PointLight {
    PointLight { position: Vec3::new(i as f32 * 0.01 + t, 2.0, -5.0), ..Default::default() }
}

fn pack(lights: &[brume_data::LocalLight], ranges: &[std::ops::Range<u32>], bytes: &mut Vec<u8>) {
    bytes.clear();
    for r in ranges {
        brume_fog::GpuLight::pack_slots(
            lights,
            &LightShadows::default(),
            r.start as usize..r.end as usize,
            bytes,
        );
    }
}

#[test]
fn steady_state_gather_allocates_nothing() {
    // bevy_ecs
    let mut world = World::new();
    world.init_resource::<BrumeFog>();
    let entities: Vec<Entity> =
        (0..LIGHTS).map(|i| world.spawn((light(i, 0.0), AtmosphereLight::default())).id()).collect();
    let mut schedule = Schedule::default();
    // The single-threaded executor: with bevy_ecs's `multi_threaded` feature on (brume-bevy
    // turns it on in a workspace build), the default executor allocates its own tasks each
    // run (about 8 a frame here), which says nothing about the gather.
    schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
    brume_ecs::add_systems(&mut schedule);
    let mut bytes = Vec::new();
    let mut run = |world: &mut World, frame: usize, bytes: &mut Vec<u8>| {
        for k in 0..LIGHTS / 100 {
            let i = (frame * 7919 + k * 101) % LIGHTS;
            world.get_mut::<PointLight>(entities[i]).unwrap().position.x += 0.5;
        }
        schedule.run(world);
        world.clear_trackers();
        let mut fog = world.resource_mut::<BrumeFog>();
        let (scene, ranges) = fog.gathered.frame();
        pack(&scene.lights, ranges, bytes);
        fog.gathered.mark_uploaded();
    };
    for f in 0..20 {
        run(&mut world, f, &mut bytes);
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for f in 20..120 {
        run(&mut world, f, &mut bytes);
    }
    let bevy = ALLOCATIONS.load(Ordering::Relaxed) - before;

    // hecs
    let mut world = hecs::World::new();
    let entities: Vec<hecs::Entity> =
        (0..LIGHTS).map(|i| world.spawn((light(i, 0.0), AtmosphereLight::default()))).collect();
    // One light with a NaN position: skipped with one warning, never again allocating.
    world.spawn((PointLight { position: Vec3::NAN, ..Default::default() }, AtmosphereLight::default()));
    let mut bridge = HecsBridge::default();
    let mut run = |world: &mut hecs::World, frame: usize, bytes: &mut Vec<u8>| {
        for k in 0..LIGHTS / 100 {
            let i = (frame * 7919 + k * 101) % LIGHTS;
            world.get::<&mut PointLight>(entities[i]).unwrap().position.x += 0.5;
        }
        bridge.gather(world);
        let (scene, ranges) = bridge.gathered.frame();
        pack(&scene.lights, ranges, bytes);
        bridge.gathered.mark_uploaded();
    };
    for f in 0..20 {
        run(&mut world, f, &mut bytes);
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for f in 20..120 {
        run(&mut world, f, &mut bytes);
    }
    let hecs = ALLOCATIONS.load(Ordering::Relaxed) - before;
    eprintln!("allocations over 100 steady frames: bevy {bevy}, hecs {hecs}");
    assert_eq!((bevy, hecs), (0, 0), "steady-state frames allocated");
}
