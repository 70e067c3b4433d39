//! A bevy_app world: a street of coloured lamps in fog, eight flagged (they light the fog)
//! and four not, bobbing; a low sun. `BrumePlugin` gathers them each frame; the headless
//! renderer uploads only the changed light slots and writes the last frame's PNG.
//!
//! `cargo run --release -p brume-ecs --example bevy_lamps -- [FRAMES] [OUT.png]`
#[path = "headless/mod.rs"]
mod headless;

use bevy_app::App;
use bevy_ecs::prelude::*;
use brume_ecs::{AtmosphereLight, BrumeFog, BrumePlugin, GatheredScene, PointLight};

/// Which lamp an entity is.
#[derive(Component)]
struct Lamp(usize);

/// Simulation time, seconds.
#[derive(Resource, Default)]
struct Time(f32);

fn bob(time: Res<Time>, mut lamps: Query<(&Lamp, &mut PointLight)>) {
    for (lamp, mut light) in &mut lamps {
        light.position = headless::lamp_position(lamp.0, time.0);
    }
}

struct Street {
    app: App,
    frames: u32,
}

impl headless::App for Street {
    type Key = Entity;
    fn step(&mut self, frame: u32) -> bool {
        self.app.world_mut().resource_mut::<Time>().0 = frame as f32 / 30.0;
        self.app.update();
        frame < self.frames
    }
    fn gathered(&mut self) -> &mut GatheredScene<Entity> {
        &mut self.app.world_mut().resource_mut::<BrumeFog>().into_inner().gathered
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let frames = args.next().map(|f| f.parse()).transpose()?.unwrap_or(12);
    let out = args.next().unwrap_or_else(|| "bevy_lamps.png".into());
    let mut app = App::new();
    app.add_plugins(BrumePlugin).init_resource::<Time>().add_systems(bevy_app::Update, bob);
    let w = app.world_mut();
    w.spawn(headless::fog_camera());
    w.spawn((headless::sun(), AtmosphereLight::default()));
    for (k, light, flagged) in headless::lamps() {
        if flagged {
            w.spawn((Lamp(k), light, AtmosphereLight::default()));
        } else {
            w.spawn((Lamp(k), light)); // lights surfaces only, never gathered
        }
    }
    headless::run(std::path::Path::new(&out), &mut Street { app, frames })
}
