//! A Brume scene file rendered by Bevy, with the fog in Bevy's own renderer.
//!
//! `cargo run -p brume-bevy --example colonnade -- [SCENE.toml] [--frames N]` opens a window
//! (N frames, then it closes; default: until closed). With `--headless --frames N
//! --screenshot out.png` it renders into an image instead (no display needed). The default
//! scene is assets/scenes/colonnade.toml; `--no-fog` renders it without the fog.
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::render_resource::TextureFormat;
use brume_bevy::headless::Headless;
use brume_bevy::scene::{SpawnOptions, UNIT_EXPOSURE};

struct Args {
    path: String,
    frames: Option<u32>,
    headless: bool,
    screenshot: Option<String>,
    fog: bool,
}

fn args() -> Result<Args, Box<dyn std::error::Error>> {
    let mut a = Args {
        path: "assets/scenes/colonnade.toml".into(),
        frames: None,
        headless: false,
        screenshot: None,
        fog: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        match s.as_str() {
            "--headless" => a.headless = true,
            "--no-fog" => a.fog = false,
            "--frames" => a.frames = Some(it.next().ok_or("--frames needs a number")?.parse()?),
            "--screenshot" => a.screenshot = Some(it.next().ok_or("--screenshot needs a path")?),
            _ => a.path = s,
        }
    }
    Ok(a)
}

fn options(target: Option<bevy::camera::RenderTarget>, fog: bool) -> SpawnOptions {
    SpawnOptions {
        target,
        exposure: UNIT_EXPOSURE,
        black_surfaces: false,
        tonemapping: Tonemapping::AcesFitted,
        fog,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = args()?;
    let scene = brume_scene::Scene::load(std::path::Path::new(&a.path))?;
    if !a.headless {
        return windowed(scene, a.frames, a.fog);
    }
    let mut h = Headless::new(scene.width, scene.height, TextureFormat::Rgba8UnormSrgb);
    let opts = options(Some(h.render_target()), a.fog);
    h.spawn(&scene, opts);
    for _ in 0..a.frames.unwrap_or(4) {
        h.frame();
    }
    let image = h.screenshot(8).ok_or("no screenshot arrived")?;
    let fog = h
        .app
        .get_sub_app(bevy::render::RenderApp)
        .and_then(|r| r.world().get_resource::<brume_bevy::FogRenderer>());
    println!("fog frames recorded: {}", fog.map(|f| f.frames).unwrap_or(0));
    if let Some(out) = a.screenshot {
        image.try_into_dynamic()?.to_rgb8().save(&out)?;
        println!("wrote {out}");
    }
    Ok(())
}

#[derive(Resource)]
struct SceneToSpawn(brume_scene::Scene, Option<u32>, bool);

#[cfg(feature = "window")]
fn windowed(
    scene: brume_scene::Scene,
    frames: Option<u32>,
    fog: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let window = Window {
        title: "brume-bevy: froxel fog in Bevy".into(),
        resolution: (scene.width, scene.height).into(),
        ..default()
    };
    App::new()
        .add_plugins((
            brume_bevy::BrumeFogPlugin,
            DefaultPlugins.set(WindowPlugin { primary_window: Some(window), ..default() }),
        ))
        .insert_resource(SceneToSpawn(scene, frames, fog))
        .add_systems(Startup, spawn_scene)
        .add_systems(Update, stop_after)
        .run();
    Ok(())
}

#[cfg(not(feature = "window"))]
fn windowed(_: brume_scene::Scene, _: Option<u32>, _: bool) -> Result<(), Box<dyn std::error::Error>> {
    Err("built without the `window` feature: use --headless".into())
}

fn spawn_scene(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    scene: Res<SceneToSpawn>,
) {
    brume_bevy::scene::spawn(&mut commands, &mut meshes, &mut materials, &scene.0, options(None, scene.2));
}

fn stop_after(scene: Res<SceneToSpawn>, mut n: Local<u32>, mut exit: MessageWriter<AppExit>) {
    *n += 1;
    if scene.1.is_some_and(|f| *n >= f) {
        exit.write(AppExit::Success);
    }
}
