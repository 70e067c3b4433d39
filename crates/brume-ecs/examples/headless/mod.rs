//! The examples' renderer: brume-host (standing in for an engine) and the fog plugin,
//! two frames in flight, lights uploaded through the bridge's dirty ranges; the last
//! frame's composite is written as a PNG.
use brume_ecs::brume_data::glam::Vec3;
use brume_ecs::brume_data::{Camera, FogSettings, Medium};
use brume_ecs::{FogCamera, GatheredScene};
use brume_fog::{Executor, FogPlugin, FogPluginDesc, LightChanges};
use brume_host::{Host, HostDesc};
use brume_scene::{BoxShape, Geometry};
use brume_vk::{vk, Device, FramesInFlight};
use std::sync::Arc;

pub const SIZE: [u32; 2] = [480, 270];

/// A street: ground, two rows of blocks.
pub fn street() -> Geometry {
    let grey = Vec3::new(0.45, 0.43, 0.4);
    let mut boxes =
        vec![BoxShape { min: Vec3::new(-40.0, -1.0, -80.0), max: Vec3::new(40.0, 0.0, 10.0), albedo: grey }];
    for k in 0..6 {
        let z = -10.0 - 11.0 * k as f32;
        for x in [-14.0f32, 8.0] {
            boxes.push(BoxShape {
                min: Vec3::new(x, 0.0, z - 8.0),
                max: Vec3::new(x + 6.0, 9.0 + k as f32, z),
                albedo: grey,
            });
        }
    }
    Geometry { boxes, triangles: Vec::new() }
}

/// The camera and fog of the street.
pub fn fog_camera() -> FogCamera {
    FogCamera {
        camera: Camera {
            position: Vec3::new(0.0, 1.8, 4.0),
            look_at: Vec3::new(0.0, 3.0, -40.0),
            aspect: SIZE[0] as f32 / SIZE[1] as f32,
            ..Default::default()
        },
        settings: FogSettings { resolution: [96, 54, 64], far: 90.0, ..Default::default() },
        medium: Medium {
            scattering: Vec3::splat(0.03),
            absorption: Vec3::splat(0.005),
            anisotropy: 0.4,
            ..Default::default()
        },
        ambient: Vec3::new(0.01, 0.012, 0.02),
    }
}

/// Coloured lamp `k` of `n` at time `t` seconds: two rows along the street, bobbing.
pub fn lamp_position(k: usize, t: f32) -> Vec3 {
    let side = if k % 2 == 0 { -4.5 } else { 4.5 };
    Vec3::new(
        side + (t * 1.3 + k as f32).sin() * 0.8,
        3.5 + (t * 2.0 + k as f32).cos() * 0.5,
        -6.0 - 5.0 * (k / 2) as f32,
    )
}

/// The street's twelve lamps at time 0: (index, light, lights the fog). The last four are
/// not flagged: they would light surfaces only.
pub fn lamps() -> Vec<(usize, brume_ecs::PointLight, bool)> {
    (0..12)
        .map(|k| {
            let light = brume_ecs::PointLight {
                position: lamp_position(k, 0.0),
                intensity: lamp_colour(k),
                range: Some(9.0),
                ..Default::default()
            };
            (k, light, k < 8)
        })
        .collect()
}

/// The low sun.
pub fn sun() -> brume_ecs::DirectionalLight {
    brume_ecs::DirectionalLight {
        direction_to_sun: Vec3::new(0.5, 0.25, -0.83).normalize(),
        illuminance: Vec3::new(1.2, 0.8, 0.5),
        ..Default::default()
    }
}

pub fn lamp_colour(k: usize) -> Vec3 {
    [
        Vec3::new(40.0, 12.0, 3.0),
        Vec3::new(4.0, 14.0, 40.0),
        Vec3::new(10.0, 40.0, 12.0),
        Vec3::new(35.0, 6.0, 30.0),
    ][k % 4]
}

/// An ECS world the renderer drives.
pub trait App {
    /// The world's entity key.
    type Key: Copy + Eq + std::hash::Hash + std::fmt::Debug;
    /// Advances the simulation to `frame` and gathers; false when done.
    fn step(&mut self, frame: u32) -> bool;
    /// The bridge's gathered scene.
    fn gathered(&mut self) -> &mut GatheredScene<Self::Key>;
}

/// Renders one frame per [`App::step`], then writes the last composite to `out`.
pub fn run(out: &std::path::Path, app: &mut impl App) -> Result<(), Box<dyn std::error::Error>> {
    let device: Arc<Device> = Device::new_validated()?;
    let geometry = street();
    let host = Host::new(&HostDesc {
        device: &device,
        geometry: &geometry,
        size: SIZE,
        shadow_resolution: 1024,
        light_shadow_faces: 0,
        light_shadow_resolution: 64,
    })?;
    let mut fog: Option<FogPlugin> = None;
    let mut ring = FramesInFlight::new(&device, device.graphics_queue().family, 2)?;
    let mut frame = 0;
    let mut uploaded = 0usize;
    while app.step(frame) {
        let g = app.gathered();
        if !g.has_camera() {
            return Err("no valid FogCamera in the world".into());
        }
        let (scene, ranges) = g.frame();
        uploaded += ranges.iter().map(|r| r.len()).sum::<usize>();
        let fog = match &mut fog {
            Some(f) => f,
            None => fog.insert(FogPlugin::new(&FogPluginDesc {
                device: &device,
                settings: &scene.settings,
                scene: Some(scene),
                output_size: SIZE,
                frames_in_flight: 2,
                sun_atlas: Some(host.sun_atlas_desc()),
                debug_outputs: false,
            })?),
        };
        let cmd = ring.begin()?;
        let mut exec = Executor::new(&device, cmd, None, "graphics");
        let shadows = host.record(&mut exec, scene)?;
        let mut inputs = host.frame_inputs(&shadows, ring.serials()?.into());
        inputs.light_changes = LightChanges::Ranges(ranges);
        fog.record(&mut exec, scene, &inputs)?;
        ring.submit(device.graphics_queue())?;
        g.mark_uploaded();
        frame += 1;
    }
    ring.wait_all()?;
    let bytes = host.final_color().read_back(&device, vk::ImageLayout::GENERAL)?;
    let srgb = |v: f32| {
        let v = if v.is_finite() { v.max(0.0) / (1.0 + v.max(0.0)) } else { 1.0 };
        let s = if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0 + 0.5) as u8
    };
    let rgb: Vec<u8> = bytes
        .chunks_exact(16)
        .flat_map(|c| {
            (0..3).map(move |i| f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]]))
        })
        .map(srgb)
        .collect();
    let mut encoder =
        png::Encoder::new(std::io::BufWriter::new(std::fs::File::create(out)?), SIZE[0], SIZE[1]);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&rgb)?;
    let log = device.validation_log();
    println!(
        "{frame} frames, {uploaded} light slots uploaded in all, {} validation errors; wrote {}",
        log.error_count(),
        out.display()
    );
    if log.error_count() > 0 {
        return Err(format!("validation errors: {:?}", log.messages()).into());
    }
    Ok(())
}
