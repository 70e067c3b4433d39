//! The same street in a hecs world: `HecsBridge::gather` each frame, then the headless
//! renderer uploads only the changed slots and writes the last frame's PNG.
//!
//! `cargo run --release -p brume-ecs --example hecs_lamps -- [FRAMES] [OUT.png]`
#[path = "headless/mod.rs"]
mod headless;

use brume_ecs::{AtmosphereLight, GatheredScene, HecsBridge, PointLight};

/// Which lamp an entity is.
struct Lamp(usize);

struct Street {
    world: hecs::World,
    bridge: HecsBridge,
    frames: u32,
}

impl headless::App for Street {
    type Key = hecs::Entity;
    fn step(&mut self, frame: u32) -> bool {
        let t = frame as f32 / 30.0;
        for (lamp, light) in self.world.query_mut::<(&Lamp, &mut PointLight)>() {
            light.position = headless::lamp_position(lamp.0, t);
        }
        self.bridge.gather(&self.world);
        frame < self.frames
    }
    fn gathered(&mut self) -> &mut GatheredScene<hecs::Entity> {
        &mut self.bridge.gathered
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let frames = args.next().map(|f| f.parse()).transpose()?.unwrap_or(12);
    let out = args.next().unwrap_or_else(|| "hecs_lamps.png".into());
    let mut world = hecs::World::new();
    world.spawn((headless::fog_camera(),));
    world.spawn((headless::sun(), AtmosphereLight::default()));
    for (k, light, flagged) in headless::lamps() {
        if flagged {
            world.spawn((Lamp(k), light, AtmosphereLight::default()));
        } else {
            world.spawn((Lamp(k), light)); // lights surfaces only, never gathered
        }
    }
    headless::run(std::path::Path::new(&out), &mut Street { world, bridge: HecsBridge::default(), frames })
}
