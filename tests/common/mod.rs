//! Helpers shared by the integration tests: scenes from text, validated renders.
use brume_cli::render::{render, RenderOptions, RenderResult};
use brume_scene::Scene;
use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scene from TOML text (relative paths resolve against assets/scenes/). The tests'
/// own scenes are exact frames: temporal reprojection off unless the text sets
/// `temporal` (it is on by default in a scene file; docs/temporal.md).
pub fn scene(text: &str) -> Scene {
    let mut s = Scene::parse(text, &root().join("assets/scenes/test.toml")).expect("test scene parses");
    if !text.contains("temporal") {
        s.fog.settings.temporal = None;
    }
    s
}

/// An asset scene as one exact frame (temporal reprojection off), at `width`×`height`.
pub fn exact_asset(name: &str, width: u32, height: u32) -> Scene {
    let mut s =
        Scene::load(&root().join("assets/scenes").join(name)).expect("asset scene").with_size(width, height);
    s.fog.settings.temporal = None;
    s
}

/// Renders with validation and synchronization validation on; fails on any error.
pub fn render_validated(scene: &Scene, width: u32, height: u32, frames: u32) -> RenderResult {
    let r = render(
        scene,
        &RenderOptions {
            width: Some(width),
            height: Some(height),
            frames,
            validation: true,
            ..Default::default()
        },
    )
    .expect("render succeeds");
    assert!(r.validation, "validation was not enabled");
    assert_eq!(r.validation_errors, 0, "validation errors during the render");
    r
}

/// Relative RMSE of `a` against `b` (all channels), and the maximum relative error where
/// |b| > `floor`.
pub fn errors(a: &[[f32; 3]], b: &[[f64; 3]], floor: f64) -> (f64, f64) {
    let mut sq = 0.0;
    let mut mean = 0.0;
    let mut max_rel: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            let d = x[c] as f64 - y[c];
            sq += d * d;
            mean += y[c].abs();
            if y[c].abs() > floor {
                max_rel = max_rel.max(d.abs() / y[c].abs());
            }
        }
    }
    let n = (a.len() * 3) as f64;
    ((sq / n).sqrt() / (mean / n), max_rel)
}

/// A host and a fog plugin without a window, validation on, that render frame after frame
/// of whatever scene they are handed (moving cameras, changed textures) and read back S.
pub struct HeadlessFog {
    /// The device (validation and synchronization validation on).
    pub device: std::sync::Arc<brume_vk::Device>,
    host: brume_host::Host,
    fog: brume_fog::FogPlugin,
    ring: brume_vk::FramesInFlight,
}

impl HeadlessFog {
    /// For `scene`'s geometry and settings at `size`, with `in_flight` frames in flight.
    pub fn new(scene: &Scene, size: [u32; 2], in_flight: usize) -> HeadlessFog {
        HeadlessFog::with_shaders(scene, size, in_flight, &brume_fog::ShaderSet::default())
    }

    /// As [`HeadlessFog::new`], the host and the plugin made with `shaders`.
    pub fn with_shaders(
        scene: &Scene,
        size: [u32; 2],
        in_flight: usize,
        shaders: &brume_fog::ShaderSet,
    ) -> HeadlessFog {
        let device = brume_vk::Device::new_validated().expect("device");
        let desc = brume_host::HostDesc {
            device: &device,
            geometry: &scene.geometry,
            size,
            // As `render`'s defaults, so the two are comparable.
            shadow_resolution: 1024,
            light_shadow_faces: brume_host::light_shadows::face_count(&scene.fog),
            light_shadow_resolution: 512,
        };
        let host = brume_host::Host::with_shaders(&desc, shaders).expect("host");
        let fog = brume_fog::FogPlugin::with_shaders(
            &brume_fog::FogPluginDesc {
                device: &device,
                settings: &scene.fog.settings,
                scene: Some(&scene.fog),
                output_size: size,
                frames_in_flight: in_flight as u32,
                sun_atlas: Some(host.sun_atlas_desc()),
                debug_outputs: true,
            },
            shaders.clone(),
        )
        .expect("plugin");
        let ring =
            brume_vk::FramesInFlight::new(&device, device.graphics_queue().family, in_flight).expect("ring");
        HeadlessFog { device, host, fog, ring }
    }

    /// Records and submits one frame of `scene` (no wait).
    pub fn submit(&mut self, scene: &brume_fog::FogScene) {
        let cmd = self.ring.begin().expect("begin");
        let mut exec = brume_fog::Executor::new(&self.device, cmd, None, "graphics");
        let shadows = self.host.record(&mut exec, scene).expect("host");
        let serial = self.ring.serials().expect("serial").into();
        self.fog.record(&mut exec, scene, &self.host.frame_inputs(&shadows, serial)).expect("fog");
        self.ring.submit(self.device.graphics_queue()).expect("submit");
    }

    /// Waits for every frame and reads back the last frame's S.
    pub fn inscatter(&mut self) -> brume_cli::image_io::RgbImage {
        self.ring.wait_all().expect("wait");
        let (s, _) = self.fog.debug_outputs().expect("debug outputs");
        brume_cli::render::read_rgb(s, &self.device).expect("read back")
    }

    /// Drops everything and fails on any validation error.
    pub fn finish(self) {
        let log = self.device.validation_log();
        let HeadlessFog { device, host, fog, ring } = self;
        drop(ring);
        drop(fog);
        drop(host);
        drop(device);
        assert_eq!(log.error_count(), 0, "{:?}", log.messages());
    }
}
