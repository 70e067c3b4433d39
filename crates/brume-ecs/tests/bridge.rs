//! Add, change, flag, unflag and despawn lights in bevy_ecs and in hecs; check the slot
//! contents and the dirty ranges after each step. `cargo test -p brume-ecs` runs them.
#![allow(clippy::single_range_in_vec_init)]
use bevy_app::App;
use brume_data::glam::Vec3;
use brume_ecs::brume_data::{Camera, LightKind};
use brume_ecs::{
    empty_slot, AtmosphereLight, BrumeFog, BrumePlugin, DirectionalLight, FogCamera, HecsBridge, PointLight,
    SpotLight,
};

fn point(x: f32) -> PointLight {
    PointLight { position: Vec3::new(x, 2.0, -8.0), intensity: Vec3::splat(5.0), ..Default::default() }
}

fn camera() -> FogCamera {
    FogCamera {
        camera: Camera {
            position: Vec3::new(0.0, 2.0, 0.0),
            look_at: Vec3::new(0.0, 2.0, -10.0),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn bevy_update(app: &mut App) -> (Vec<std::ops::Range<u32>>, Vec<brume_data::LocalLight>) {
    app.update();
    let mut fog = app.world_mut().resource_mut::<BrumeFog>();
    let ranges = fog.gathered.dirty_ranges().to_vec();
    let lights = fog.gathered.scene().lights.clone();
    fog.gathered.mark_uploaded();
    (ranges, lights)
}

#[test]
fn bevy_add_change_flag_unflag_despawn_and_invalid() {
    let mut app = App::new();
    app.add_plugins(BrumePlugin);
    let a = app.world_mut().spawn((point(0.0), AtmosphereLight::default())).id();
    let unflagged = app.world_mut().spawn(point(1.0)).id();
    let spot = app
        .world_mut()
        .spawn((
            SpotLight { position: Vec3::new(3.0, 4.0, -6.0), ..Default::default() },
            AtmosphereLight { volumetric_scale: 2.0 },
        ))
        .id();
    app.world_mut().spawn((DirectionalLight::default(), AtmosphereLight::default()));
    app.world_mut().spawn(camera());
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(ranges, vec![0..2], "two flagged lights, the unflagged one never gathered");
    assert_eq!(lights.len(), 2);
    let fog = app.world().resource::<BrumeFog>();
    let (sa, ss) = (fog.gathered.slot(a).unwrap() as usize, fog.gathered.slot(spot).unwrap() as usize);
    assert_eq!(fog.gathered.slot(unflagged), None);
    assert_eq!(lights[sa].position, Vec3::new(0.0, 2.0, -8.0));
    assert!(matches!(lights[ss].kind, LightKind::Spot { .. }));
    assert_eq!(lights[ss].volumetric_scale, 2.0);
    assert!(fog.gathered.scene().sun.is_some());
    assert!(fog.gathered.has_camera());

    // Nothing changed: nothing dirty.
    assert!(bevy_update(&mut app).0.is_empty());

    // Move one light: only its slot.
    app.world_mut().get_mut::<PointLight>(a).unwrap().position.x = 5.0;
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa].position.x, 5.0);
    // A write of the same value is change-detected but not dirty.
    app.world_mut().get_mut::<PointLight>(a).unwrap().position.x = 5.0;
    assert!(bevy_update(&mut app).0.is_empty());

    // Unflag: the slot is emptied; flag the other: it takes the freed slot.
    app.world_mut().entity_mut(a).remove::<AtmosphereLight>();
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa], empty_slot());
    app.world_mut().entity_mut(unflagged).insert(AtmosphereLight::default());
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(app.world().resource::<BrumeFog>().gathered.slot(unflagged), Some(sa as u32));
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa].position.x, 1.0);

    // Despawn.
    app.world_mut().despawn(spot);
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(ranges, vec![ss as u32..ss as u32 + 1]);
    assert_eq!(lights[ss], empty_slot());

    // Invalid values: skipped, named, and the buffer stays valid.
    app.world_mut().get_mut::<PointLight>(unflagged).unwrap().position.y = f32::NAN;
    let (ranges, lights) = bevy_update(&mut app);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa], empty_slot());
    let fog = app.world().resource::<BrumeFog>();
    let (who, err) = fog.gathered.skipped().next().expect("listed");
    assert_eq!(*who, unflagged);
    assert!(err.field.contains(&format!("{unflagged:?}")), "{err}");
    assert!(fog.gathered.scene().validate().is_ok());
    app.world_mut().get_mut::<PointLight>(unflagged).unwrap().intensity = Vec3::new(-1.0, 0.0, 0.0);
    bevy_update(&mut app);
    assert!(app.world().resource::<BrumeFog>().gathered.scene().validate().is_ok());
    // Fixed: back in a slot.
    {
        let mut l = app.world_mut().get_mut::<PointLight>(unflagged).unwrap();
        l.position.y = 2.0;
        l.intensity = Vec3::ONE;
    }
    let (_, lights) = bevy_update(&mut app);
    assert_eq!(app.world().resource::<BrumeFog>().gathered.skipped().count(), 0);
    assert!(lights.iter().any(|l| l.atmosphere && l.position.x == 1.0));

    // Removing the sun's flag removes the sun.
    let mut q =
        app.world_mut().query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<DirectionalLight>>();
    let sun = q.single(app.world()).unwrap();
    app.world_mut().entity_mut(sun).remove::<AtmosphereLight>();
    bevy_update(&mut app);
    assert!(app.world().resource::<BrumeFog>().gathered.scene().sun.is_none());
}

fn hecs_update(
    world: &hecs::World,
    b: &mut HecsBridge,
) -> (Vec<std::ops::Range<u32>>, Vec<brume_data::LocalLight>) {
    b.gather(world);
    let ranges = b.gathered.dirty_ranges().to_vec();
    let lights = b.gathered.scene().lights.clone();
    b.gathered.mark_uploaded();
    (ranges, lights)
}

#[test]
fn hecs_add_change_flag_unflag_despawn_and_invalid() {
    let mut world = hecs::World::new();
    let mut b = HecsBridge::default();
    let a = world.spawn((point(0.0), AtmosphereLight::default()));
    let unflagged = world.spawn((point(1.0),));
    let spot = world.spawn((
        SpotLight { position: Vec3::new(3.0, 4.0, -6.0), ..Default::default() },
        AtmosphereLight::default(),
    ));
    world.spawn((DirectionalLight::default(), AtmosphereLight::default()));
    world.spawn((camera(),));
    let (ranges, lights) = hecs_update(&world, &mut b);
    assert_eq!(ranges, vec![0..2]);
    let (sa, ss) = (b.gathered.slot(a).unwrap() as usize, b.gathered.slot(spot).unwrap() as usize);
    assert_eq!(b.gathered.slot(unflagged), None);
    assert_eq!(lights[sa].position.x, 0.0);
    assert!(b.gathered.scene().sun.is_some() && b.gathered.has_camera());
    assert!(hecs_update(&world, &mut b).0.is_empty());

    world.get::<&mut PointLight>(a).unwrap().position.x = 5.0;
    let (ranges, lights) = hecs_update(&world, &mut b);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa].position.x, 5.0);

    world.remove_one::<AtmosphereLight>(a).unwrap();
    let (ranges, lights) = hecs_update(&world, &mut b);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa], empty_slot());
    world.insert_one(unflagged, AtmosphereLight::default()).unwrap();
    let (ranges, _) = hecs_update(&world, &mut b);
    assert_eq!(b.gathered.slot(unflagged), Some(sa as u32));
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);

    world.despawn(spot).unwrap();
    let (ranges, lights) = hecs_update(&world, &mut b);
    assert_eq!(ranges, vec![ss as u32..ss as u32 + 1]);
    assert_eq!(lights[ss], empty_slot());

    world.get::<&mut PointLight>(unflagged).unwrap().position.z = f32::INFINITY;
    let (ranges, lights) = hecs_update(&world, &mut b);
    assert_eq!(ranges, vec![sa as u32..sa as u32 + 1]);
    assert_eq!(lights[sa], empty_slot());
    assert_eq!(b.gathered.skipped().count(), 1);
    assert!(b.gathered.scene().validate().is_ok());
    // Still invalid next frame: nothing dirty, no second warning entry.
    assert!(hecs_update(&world, &mut b).0.is_empty());
    assert_eq!(b.gathered.skipped().count(), 1);
}

#[test]
fn bevy_and_hecs_gather_the_same_scene() {
    let mut app = App::new();
    app.add_plugins(BrumePlugin);
    let mut world = hecs::World::new();
    for k in 0..40 {
        let l = point(k as f32);
        let flag = AtmosphereLight { volumetric_scale: 1.0 + k as f32 };
        if k % 3 == 0 {
            app.world_mut().spawn(l);
            world.spawn((l,));
        } else {
            app.world_mut().spawn((l, flag));
            world.spawn((l, flag));
        }
    }
    app.world_mut().spawn(camera());
    world.spawn((camera(),));
    let mut b = HecsBridge::default();
    let (_, bevy_lights) = bevy_update(&mut app);
    let (_, hecs_lights) = hecs_update(&world, &mut b);
    let key = |l: &brume_data::LocalLight| (l.position.x * 1000.0) as i64;
    let mut x: Vec<_> = bevy_lights.iter().filter(|l| l.atmosphere).cloned().collect();
    let mut y: Vec<_> = hecs_lights.iter().filter(|l| l.atmosphere).cloned().collect();
    x.sort_by_key(key);
    y.sort_by_key(key);
    assert_eq!(x.len(), 26);
    assert_eq!(x, y);
    assert_eq!(app.world().resource::<BrumeFog>().gathered.scene().camera, b.gathered.scene().camera);
}

#[test]
fn fog_volumes_are_gathered_changed_and_removed_in_both_ecs() {
    use brume_ecs::brume_data::{glam::Vec3, FogVolume};
    use brume_ecs::LocalFogVolume;
    let v = |x: f32| LocalFogVolume(FogVolume { center: Vec3::new(x, 1.0, -5.0), ..Default::default() });
    let bad = LocalFogVolume(FogVolume { anisotropy: 2.0, ..Default::default() });
    // hecs
    let mut world = hecs::World::new();
    let a = world.spawn((v(1.0),));
    world.spawn((bad.clone(),));
    let mut bridge = brume_ecs::HecsBridge::default();
    bridge.gather(&world);
    assert_eq!(bridge.gathered.scene().volumes.len(), 1, "the invalid one is skipped");
    world.get::<&mut LocalFogVolume>(a).unwrap().0.center.x = 3.0;
    bridge.gather(&world);
    assert_eq!(bridge.gathered.scene().volumes[0].center.x, 3.0);
    world.despawn(a).unwrap();
    bridge.gather(&world);
    assert!(bridge.gathered.scene().volumes.is_empty());
    // bevy
    let mut world = bevy_ecs::world::World::new();
    world.insert_resource(brume_ecs::BrumeFog::default());
    let mut schedule = bevy_ecs::schedule::Schedule::default();
    brume_ecs::add_systems(&mut schedule);
    let a = world.spawn(v(1.0)).id();
    world.spawn(v(2.0));
    world.spawn(bad);
    schedule.run(&mut world);
    let xs = |w: &bevy_ecs::world::World| -> Vec<f32> {
        let mut x: Vec<f32> =
            w.resource::<brume_ecs::BrumeFog>().gathered.scene().volumes.iter().map(|v| v.center.x).collect();
        x.sort_by(f32::total_cmp);
        x
    };
    assert_eq!(xs(&world), [1.0, 2.0]);
    world.get_mut::<LocalFogVolume>(a).unwrap().0.center.x = 5.0;
    schedule.run(&mut world);
    assert_eq!(xs(&world), [2.0, 5.0]);
    world.despawn(a);
    schedule.run(&mut world);
    assert_eq!(xs(&world), [2.0]);
}
