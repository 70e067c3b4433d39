//! A headless Bevy app rendering into an image, for the example and the tests: no
//! window, no pipelined rendering (one `update` renders one frame), pipelines compiled
//! synchronously, Vulkan only, validation from `WGPU_VALIDATION` (Bevy's default).
use crate::BrumeFogPlugin;
use bevy::asset::RenderAssetUsages;
use bevy::camera::RenderTarget;
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, PollType, TextureDimension, TextureFormat, TextureUsages};
use bevy::render::renderer::RenderDevice;
use bevy::render::settings::{Backends, RenderCreation, WgpuSettings};
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::render::RenderPlugin;
use bevy::window::ExitCondition;
use std::sync::{Arc, Mutex};

/// The app and the image its camera renders into.
pub struct Headless {
    /// The Bevy app (finished and cleaned up: call [`Headless::frame`]).
    pub app: App,
    /// The render target.
    pub target: Handle<Image>,
}

impl Headless {
    /// An app with the fog plugin and Bevy's default plugins, and a `width`×`height`
    /// target of `format` (`Rgba16Float` keeps the linear composite).
    pub fn new(width: u32, height: u32, format: TextureFormat) -> Headless {
        Self::with_plugin_order(width, height, format, true)
    }

    /// [`Headless::new`], with the fog plugin added before Bevy's plugins (`fog_first`, as
    /// it must be) or after them (the mistake: the fog then stays off, saying why).
    pub fn with_plugin_order(width: u32, height: u32, format: TextureFormat, fog_first: bool) -> Headless {
        let mut app = App::new();
        let render = RenderPlugin {
            render_creation: RenderCreation::Automatic(Box::new(WgpuSettings {
                backends: Some(Backends::VULKAN),
                ..default()
            })),
            synchronous_pipeline_compilation: true,
            ..default()
        };
        let plugins = DefaultPlugins
            .set(WindowPlugin { primary_window: None, exit_condition: ExitCondition::DontExit, ..default() })
            .set(render)
            .disable::<bevy::render::pipelined_rendering::PipelinedRenderingPlugin>();
        // No event loop: a test thread has none, and a headless machine no display.
        #[cfg(feature = "window")]
        let plugins = plugins.disable::<bevy::winit::WinitPlugin>();
        if fog_first {
            app.add_plugins((BrumeFogPlugin, plugins));
        } else {
            app.add_plugins((plugins, BrumeFogPlugin));
        }
        let mut image = Image::new_uninit(
            Extent3d { width, height, depth_or_array_layers: 1 },
            TextureDimension::D2,
            format,
            RenderAssetUsages::RENDER_WORLD,
        );
        image.texture_descriptor.usage |=
            TextureUsages::RENDER_ATTACHMENT | TextureUsages::COPY_SRC | TextureUsages::TEXTURE_BINDING;
        let target = app.world_mut().resource_mut::<Assets<Image>>().add(image);
        app.finish();
        app.cleanup();
        Headless { app, target }
    }

    /// Spawns `scene` as Bevy entities into the app's world now (see
    /// [`crate::scene::spawn`]); returns the camera.
    pub fn spawn(&mut self, scene: &brume_scene::Scene, opts: crate::scene::SpawnOptions) -> Entity {
        let world = self.app.world_mut();
        let camera = world.resource_scope(|world, mut meshes: Mut<Assets<Mesh>>| {
            world.resource_scope(|world, mut materials: Mut<Assets<StandardMaterial>>| {
                crate::scene::spawn(&mut world.commands(), &mut meshes, &mut materials, scene, opts)
            })
        });
        world.flush();
        camera
    }

    /// The camera's render target.
    pub fn render_target(&self) -> RenderTarget {
        RenderTarget::Image(self.target.clone().into())
    }

    /// Runs one frame and waits for the GPU.
    pub fn frame(&mut self) {
        self.app.update();
        if let Some(d) = self.app.world().get_resource::<RenderDevice>() {
            let _ = d.wgpu_device().poll(PollType::Wait { submission_index: None, timeout: None });
        }
    }

    /// Renders frames until a screenshot of the target arrives (at most `max` frames).
    pub fn screenshot(&mut self, max: u32) -> Option<Image> {
        let got: Arc<Mutex<Option<Image>>> = Arc::default();
        let sink = got.clone();
        self.app.world_mut().spawn(Screenshot::image(self.target.clone())).observe(
            move |ev: On<ScreenshotCaptured>| {
                if let Ok(mut g) = sink.lock() {
                    *g = Some(ev.image.clone());
                }
            },
        );
        for _ in 0..max {
            self.frame();
            if let Some(image) = got.lock().ok().and_then(|mut g| g.take()) {
                return Some(image);
            }
        }
        None
    }
}
