//! A Brume scene file rendered by Bevy with the fog in Bevy's own renderer:
//! `cargo run -p brume-bevy --example colonnade -- [SCENE.toml] --headless --frames N --screenshot out.png`
//! (default scene: assets/scenes/colonnade.toml; headless is the only mode built so far).
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::render_resource::TextureFormat;
use brume_bevy::headless::Headless;
use brume_bevy::scene::{spawn, SpawnOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (mut path, mut frames, mut shot) = ("assets/scenes/colonnade.toml".to_string(), 4u32, None);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--headless" => {}
            "--frames" => frames = args.next().ok_or("--frames needs a number")?.parse()?,
            "--screenshot" => shot = Some(args.next().ok_or("--screenshot needs a path")?),
            _ => path = a,
        }
    }
    let scene = brume_scene::Scene::load(std::path::Path::new(&path))?;
    let mut h = Headless::new(scene.width, scene.height, TextureFormat::Rgba8UnormSrgb);
    let opts = SpawnOptions {
        target: Some(h.render_target()),
        exposure: brume_bevy::scene::UNIT_EXPOSURE,
        black_surfaces: false,
        tonemapping: Tonemapping::AcesFitted,
    };
    let world = h.app.world_mut();
    world.resource_scope(|world, mut meshes: Mut<Assets<Mesh>>| {
        world.resource_scope(|world, mut materials: Mut<Assets<StandardMaterial>>| {
            let mut commands = world.commands();
            spawn(&mut commands, &mut meshes, &mut materials, &scene, opts);
        });
    });
    world.flush();
    for _ in 0..frames {
        h.frame();
    }
    let image = h.screenshot(8).ok_or("no screenshot arrived")?;
    let fog = h
        .app
        .get_sub_app(bevy::render::RenderApp)
        .and_then(|r| r.world().get_resource::<brume_bevy::FogRenderer>());
    println!("fog frames recorded: {}", fog.map(|f| f.frames).unwrap_or(0));
    if let Some(out) = shot {
        image.try_into_dynamic()?.to_rgb8().save(&out)?;
        println!("wrote {out}");
    }
    Ok(())
}
