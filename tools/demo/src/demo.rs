//! `brume demo`: a window (winit) with a Vulkan swapchain, the host renderer and the fog,
//! and a free-fly camera: WASD to move, Q/E down/up, the right mouse button held to look,
//! the wheel for speed. The egui overlay ([`crate::demo_ui`]: the GPU profiler per pass
//! against its budget, the frame plan, live fog controls) toggles with F1. Resize and
//! minimise are handled. `--screenshot PATH --frames N` renders N frames, saves the last
//! one and exits (for automation).
use crate::demo_ui::DemoUi;
use crate::shader_reload::{Reload, ShaderWatcher};
use brume_fog::glam::Vec3;
use brume_fog::{Executor, FogPlugin, FogPluginDesc};
use brume_host::{Host, HostDesc};
use brume_lab::image_io::{tonemap, write_png};
use brume_lab::{LabError, Result};
use brume_profiler::GpuProfiler;
use brume_scene::Scene;
use brume_vk::{barrier, vk, BinarySemaphore, Device, DeviceDesc, FramesInFlight, InstanceDesc, Swapchain};
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;
use winit::application::ApplicationHandler;
use winit::event::{DeviceEvent, ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

/// How to run the demo.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// The scene (TOML, with OBJ or glTF geometry).
    pub scene: Scene,
    /// Window size, pixels.
    pub size: [u32; 2],
    /// Save the last frame here and exit after `frames`.
    pub screenshot: Option<PathBuf>,
    /// Save the last frame as shown in the window (overlay included) here.
    pub window_screenshot: Option<PathBuf>,
    /// Frames to render before exiting (default: until the window closes).
    pub frames: Option<u32>,
    /// Validation and synchronization validation on.
    pub validation: bool,
    /// Watch this shaders_hlsl/ folder and reload the fog's shaders when it changes.
    pub shader_dir: Option<PathBuf>,
    /// Fly along this scene's motion instead of by the keys: frame k shows its
    /// `fog_at(k)` (`brume demo --fly PATH`).
    pub flight: Option<Scene>,
}

/// What a demo run did.
#[derive(Clone, Debug, Default)]
pub struct DemoResult {
    /// Frames presented.
    pub frames: u32,
    /// Validation errors (0 without validation).
    pub validation_errors: u32,
    /// Vertices the overlay drew in the last frame.
    pub overlay_vertices: usize,
    /// Metres between the camera's first and last positions (flown or by the keys).
    pub flown_m: f32,
}

const IN_FLIGHT: usize = 2;

/// Frames between two calibration dispatches.
const CALIBRATION_EVERY: u64 = 16;

struct Gpu {
    // The UI goes first: it holds image views of the swapchain's images.
    ui: DemoUi,
    device: Arc<Device>,
    swapchain: Swapchain,
    host: Host,
    fog: FogPlugin,
    ring: FramesInFlight,
    acquired: Vec<BinarySemaphore>,
    rendered: Vec<BinarySemaphore>,
    profiler: GpuProfiler,
    /// The budget scaling rule's calibration dispatch, timed every few frames so the
    /// overlay scales the budgets as `brume render` does.
    calibration: brume_profiler::Calibration,
    /// Frames recorded so far, and the first not yet read back from the profiler.
    recorded: u64,
    resolved: u64,
    /// Live shader reload: the watcher, when it last looked, and the last good modules
    /// (what the host and the plugin are made with).
    watcher: Option<ShaderWatcher>,
    polled: std::time::Instant,
    good_shaders: brume_shaders::ShaderSet,
}

struct Demo {
    opts: DemoOptions,
    window: Option<Window>,
    gpu: Option<Gpu>,
    error: Option<LabError>,
    result: DemoResult,
    keys: HashSet<KeyCode>,
    looking: bool,
    yaw_pitch: (f32, f32),
    speed: f32,
    last: std::time::Instant,
    resized: bool,
    /// Where the camera was on the first frame.
    first_position: Vec3,
}

fn err(e: impl std::fmt::Display) -> LabError {
    LabError::Other(format!("demo: {e}"))
}

impl Demo {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attrs = Window::default_attributes()
            .with_title("Brume")
            .with_inner_size(winit::dpi::PhysicalSize::new(self.opts.size[0], self.opts.size[1]));
        let window = event_loop.create_window(attrs).map_err(err)?;
        let display = window.display_handle().map_err(err)?.as_raw();
        let handle = window.window_handle().map_err(err)?.as_raw();
        let extensions = ash_window::enumerate_required_extensions(display)
            .map_err(err)?
            .iter()
            // SAFETY: ash-window returns static NUL-terminated names.
            .map(|p| unsafe { std::ffi::CStr::from_ptr(*p) }.to_owned())
            .collect();
        let mut instance = InstanceDesc { extensions, ..Default::default() };
        if self.opts.validation {
            instance.validation = true;
            instance.sync_validation = true;
        }
        let device = Device::new(&DeviceDesc {
            instance,
            device_name: None,
            extensions: vec![Swapchain::EXTENSION.to_owned()],
        })?;
        let inst = device.instance();
        // SAFETY: the window outlives the surface (the swapchain is dropped first).
        let surface = unsafe { ash_window::create_surface(inst.entry(), inst.raw(), display, handle, None) }
            .map_err(err)?;
        let size = window.inner_size();
        let swapchain = Swapchain::new(&device, surface, [size.width.max(1), size.height.max(1)])?;
        let (host, fog) = self.renderer(&device, swapchain.extent())?;
        let acquired =
            (0..IN_FLIGHT).map(|_| BinarySemaphore::new(&device)).collect::<brume_vk::Result<_>>()?;
        let rendered = (0..swapchain.image_count())
            .map(|_| BinarySemaphore::new(&device))
            .collect::<brume_vk::Result<_>>()?;
        let ring = FramesInFlight::new(&device, device.graphics_queue().family, IN_FLIGHT)?;
        let ui = DemoUi::new(&device, &window, swapchain.format(), IN_FLIGHT)?;
        let profiler = GpuProfiler::new(&device, 48, IN_FLIGHT)?;
        let calibration = brume_profiler::Calibration::new(&device)?;
        self.gpu = Some(Gpu {
            ui,
            device,
            swapchain,
            host,
            fog,
            ring,
            acquired,
            rendered,
            profiler,
            calibration,
            recorded: 0,
            resolved: 0,
            watcher: self.opts.shader_dir.as_deref().map(ShaderWatcher::new),
            polled: std::time::Instant::now(),
            good_shaders: brume_shaders::ShaderSet::default(),
        });
        self.window = Some(window);
        Ok(())
    }

    fn renderer(&mut self, device: &Arc<Device>, size: [u32; 2]) -> Result<(Host, FogPlugin)> {
        self.opts.scene.fog.camera.aspect = size[0] as f32 / size[1] as f32;
        let fog_scene = &self.opts.scene.fog;
        let shaders = self.gpu.as_ref().map(|g| g.good_shaders.clone()).unwrap_or_default();
        let host = Host::with_shaders(
            &HostDesc {
                device,
                geometry: &self.opts.scene.geometry,
                size,
                shadow_resolution: 1024,
                light_shadow_faces: brume_host::light_shadows::face_count(fog_scene),
                light_shadow_resolution: 256,
            },
            &shaders,
        )?;
        let fog = fog_plugin(device, fog_scene, &host, size, &shaders)?;
        Ok((host, fog))
    }

    /// Live shader reload: twice a second, look for edited shaders; when they all compile,
    /// make the fog plugin again from them (its last frame's variant built up front), and
    /// keep the old plugin and modules if that fails. The overlay shows what happened.
    fn reload_shaders(&mut self) -> Result<()> {
        let scene = &self.opts.scene.fog;
        let Some(gpu) = self.gpu.as_mut() else { return Ok(()) };
        if gpu.polled.elapsed() < std::time::Duration::from_millis(500) {
            return Ok(());
        }
        gpu.polled = std::time::Instant::now();
        let Some(reload) = gpu.watcher.as_mut().and_then(|w| w.poll()) else { return Ok(()) };
        match reload {
            Reload::Failed(e) => gpu.ui.shader_status = Some((false, e)),
            Reload::Compiled(shaders) => {
                gpu.ring.wait_all()?;
                let variant = gpu.fog.last_plan().map(|p| p.variant);
                let made = fog_plugin(&gpu.device, scene, &gpu.host, gpu.swapchain.extent(), &shaders)
                    .and_then(|mut f| {
                        if let Some(v) = variant {
                            f.prepare_variant(v)?;
                        }
                        Ok(f)
                    });
                match made {
                    Ok(fog) => {
                        gpu.fog = fog;
                        let n = shaders.len();
                        gpu.good_shaders = shaders;
                        gpu.ui.shader_status = Some((true, format!("reloaded {n} shaders")));
                    }
                    // The old plugin and the last good set stay.
                    Err(e) => {
                        gpu.ui.shader_status =
                            Some((false, format!("the new shaders do not make pipelines: {e}")));
                    }
                }
            }
        }
        Ok(())
    }

    /// Moves the camera by the keys held, for the time since the last frame.
    fn fly(&mut self) {
        let dt = self.last.elapsed().as_secs_f32().min(0.1);
        self.last = std::time::Instant::now();
        if let Some(flight) = &self.opts.flight {
            // The pose and the lights only: the aspect is the window's, the settings the
            // overlay's.
            let at = flight.fog_at(self.result.frames);
            let fog = &mut self.opts.scene.fog;
            (fog.camera.position, fog.camera.look_at, fog.camera.up) =
                (at.camera.position, at.camera.look_at, at.camera.up);
            fog.lights = at.lights;
            self.result.flown_m = (fog.camera.position - self.first_position).length();
            return;
        }
        let cam = &mut self.opts.scene.fog.camera;
        let (yaw, pitch) = self.yaw_pitch;
        let fwd = Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), -yaw.cos() * pitch.cos());
        let right = fwd.cross(Vec3::Y).normalize_or_zero();
        let mut v = Vec3::ZERO;
        for (key, dir) in [
            (KeyCode::KeyW, fwd),
            (KeyCode::KeyS, -fwd),
            (KeyCode::KeyD, right),
            (KeyCode::KeyA, -right),
            (KeyCode::KeyE, Vec3::Y),
            (KeyCode::KeyQ, -Vec3::Y),
        ] {
            if self.keys.contains(&key) {
                v += dir;
            }
        }
        cam.position += v * self.speed * dt;
        cam.look_at = cam.position + fwd;
        self.result.flown_m = (cam.position - self.first_position).length();
    }

    fn frame(&mut self) -> Result<bool> {
        let Some(window) = &self.window else { return Ok(true) };
        let size = window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(true); // minimised
        }
        if self.resized {
            self.resized = false;
            let extent = {
                let Some(gpu) = self.gpu.as_mut() else { return Ok(true) };
                gpu.ring.wait_all()?;
                gpu.ui.swapchain_recreated();
                gpu.swapchain.recreate([size.width, size.height])?;
                gpu.swapchain.extent()
            };
            let device = self.gpu.as_ref().map(|g| g.device.clone()).ok_or_else(|| err("no device"))?;
            let (host, fog) = self.renderer(&device, extent)?;
            if let Some(gpu) = self.gpu.as_mut() {
                gpu.host = host;
                gpu.fog = fog;
            }
        }
        self.fly();
        self.reload_shaders()?;
        let scene = self.opts.scene.fog.clone();
        let Some(gpu) = self.gpu.as_mut() else { return Ok(true) };
        let Some(window) = self.window.as_ref() else { return Ok(true) };
        let cmd = gpu.ring.begin()?;
        // The frame this slot ran before has finished: its timestamps go to the overlay.
        while gpu.resolved + IN_FLIGHT as u64 <= gpu.recorded {
            if let Some(timings) = gpu.profiler.try_resolve(gpu.resolved)? {
                gpu.ui.add_frame(&timings, gpu.fog.last_plan());
                gpu.ui.memory = Some((gpu.fog.device_memory(), gpu.device.memory_usage()?));
                gpu.ui.hitches = gpu
                    .fog
                    .hitches()
                    .iter()
                    .map(|h| (format!("{} variant {:#x}, frame {}", h.shader, h.variant, h.frame), h.ms))
                    .collect();
            }
            gpu.resolved += 1;
        }
        let slot = (gpu.ring.frame().1) % IN_FLIGHT;
        let Some(index) = gpu.swapchain.acquire(gpu.acquired[slot].raw())? else {
            gpu.ring.submit(gpu.device.graphics_queue())?;
            self.resized = true;
            return Ok(true);
        };
        let device = gpu.device.clone();
        gpu.profiler.begin_frame()?;
        {
            let mut exec = Executor::new(&device, cmd, Some(&mut gpu.profiler), "graphics");
            let shadows = gpu.host.record(&mut exec, &scene)?;
            let serial = gpu.ring.serials()?.into();
            gpu.fog.record(&mut exec, &scene, &gpu.host.frame_inputs(&shadows, serial))?;
            // Every 16th frame: the calibration's cost is one streamed volume, not nothing.
            if gpu.recorded % CALIBRATION_EVERY == 0 {
                let calibration = &mut gpu.calibration;
                exec.scoped(brume_profiler::CALIBRATION_SCOPE, |cmd| {
                    calibration.record(cmd);
                    Ok(())
                })?;
            }
        }
        gpu.profiler.end_frame()?;
        gpu.recorded += 1;
        let image = gpu.swapchain.image(index);
        blit(&device, cmd, gpu.host.final_color(), image, gpu.swapchain.extent());
        let change = gpu.ui.record(
            window,
            cmd,
            image,
            gpu.swapchain.extent(),
            gpu.recorded,
            &mut self.opts.scene.fog,
        )?;
        if change.rebuild {
            self.resized = true; // makes the host and the fog again, with the new settings
        }
        let last = self.opts.frames.is_some_and(|n| self.result.frames + 1 >= n);
        let capture = match (&self.opts.window_screenshot, last) {
            (Some(_), true) => {
                Some(capture_window(&device, cmd, image, gpu.swapchain.extent(), gpu.swapchain.readable())?)
            }
            _ => None,
        };
        gpu.ring.submit_with(
            device.graphics_queue(),
            &[(gpu.acquired[slot].raw(), vk::PipelineStageFlags2::BLIT)],
            &[gpu.rendered[index as usize].raw()],
        )?;
        if !gpu.swapchain.present(index, gpu.rendered[index as usize].raw())? {
            self.resized = true;
        }
        self.result.frames += 1;
        self.result.overlay_vertices = gpu.ui.last_vertices;
        if self.opts.frames.is_some_and(|n| self.result.frames >= n) {
            gpu.ring.wait_all()?;
            if let Some(path) = &self.opts.screenshot {
                let image = brume_lab::render::read_rgb(gpu.host.final_color(), &device)?;
                write_png(path, &image, tonemap)?;
            }
            if let (Some(path), Some(buffer)) = (&self.opts.window_screenshot, capture) {
                let [w, h] = gpu.swapchain.extent();
                let bgra = buffer.read()?;
                let bgr =
                    matches!(gpu.swapchain.format(), vk::Format::B8G8R8A8_SRGB | vk::Format::B8G8R8A8_UNORM);
                let rgb: Vec<u8> = bgra
                    .chunks_exact(4)
                    .flat_map(|p| if bgr { [p[2], p[1], p[0]] } else { [p[0], p[1], p[2]] })
                    .collect();
                brume_lab::image_io::write_png_rgb8(path, w, h, &rgb)?;
            }
            return Ok(false);
        }
        Ok(true)
    }
}

/// Records a copy of the presented `image` (PRESENT_SRC, after the overlay) into a host
/// buffer, leaving it in PRESENT_SRC.
fn capture_window(
    device: &Arc<Device>,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    extent: [u32; 2],
    readable: bool,
) -> Result<brume_vk::Buffer> {
    if !readable {
        return Err(err("this surface's images cannot be read back (no TRANSFER_SRC usage)"));
    }
    let buffer = brume_vk::Buffer::new(
        device,
        &brume_vk::BufferDesc {
            name: "demo window screenshot",
            size: extent[0] as u64 * extent[1] as u64 * 4,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: brume_vk::MemoryLocation::GpuToCpu,
        },
    )?;
    let copy = (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ);
    let drawn = (vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE);
    let presented = (vk::PipelineStageFlags2::BOTTOM_OF_PIPE, vk::AccessFlags2::NONE);
    let region = vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
        )
        .image_extent(vk::Extent3D { width: extent[0], height: extent[1], depth: 1 });
    let (present, src) = (vk::ImageLayout::PRESENT_SRC_KHR, vk::ImageLayout::TRANSFER_SRC_OPTIMAL);
    barrier::color_image(device, cmd, image, (present, src), drawn, copy);
    // SAFETY: recording; the image is the acquired swapchain image, the buffer is ours.
    unsafe {
        device.raw().cmd_copy_image_to_buffer(
            cmd,
            image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            buffer.raw(),
            &[region],
        )
    };
    barrier::color_image(device, cmd, image, (src, present), copy, presented);
    barrier::memory(
        device,
        cmd,
        (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE),
        (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
    );
    Ok(buffer)
}

/// The fog plugin for the demo's host at `size`.
fn fog_plugin(
    device: &Arc<Device>,
    scene: &brume_fog::FogScene,
    host: &Host,
    size: [u32; 2],
    shaders: &brume_shaders::ShaderSet,
) -> Result<FogPlugin> {
    Ok(FogPlugin::with_shaders(
        &FogPluginDesc {
            device,
            settings: &scene.settings,
            scene: Some(scene),
            output_size: size,
            frames_in_flight: IN_FLIGHT as u32,
            sun_atlas: Some(host.sun_atlas_desc()),
            debug_outputs: false,
        },
        shaders.clone(),
    )?)
}

/// The host's composite (RGBA32F, GENERAL) scaled into the swapchain image, left in
/// TRANSFER_DST_OPTIMAL for the overlay (which leaves it ready to present).
fn blit(device: &Device, cmd: vk::CommandBuffer, src: &brume_vk::Image, dst: vk::Image, extent: [u32; 2]) {
    // The image was acquired: the submit waits for that at BLIT.
    barrier::color_image(
        device,
        cmd,
        dst,
        (vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_DST_OPTIMAL),
        (vk::PipelineStageFlags2::BLIT, vk::AccessFlags2::NONE),
        (vk::PipelineStageFlags2::BLIT, vk::AccessFlags2::TRANSFER_WRITE),
    );
    barrier::memory(
        device,
        cmd,
        (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
        (vk::PipelineStageFlags2::BLIT, vk::AccessFlags2::TRANSFER_READ),
    );
    let [sw, sh, _] = src.extent();
    let layers =
        vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1);
    let region = vk::ImageBlit::default()
        .src_subresource(layers)
        .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: sw as i32, y: sh as i32, z: 1 }])
        .dst_subresource(layers)
        .dst_offsets([
            vk::Offset3D::default(),
            vk::Offset3D { x: extent[0] as i32, y: extent[1] as i32, z: 1 },
        ]);
    // SAFETY: both images in the layouts named.
    unsafe {
        device.raw().cmd_blit_image(
            cmd,
            src.raw(),
            vk::ImageLayout::GENERAL,
            dst,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &[region],
            vk::Filter::LINEAR,
        )
    };
    // The host's next write of its composite waits for copies (COPY) and compute: chain the
    // blit's read into that stage.
    barrier::memory(
        device,
        cmd,
        (vk::PipelineStageFlags2::BLIT, vk::AccessFlags2::NONE),
        (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::NONE),
    );
}

impl ApplicationHandler for Demo {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_none() {
            if let Err(e) = self.start(event_loop) {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let input = matches!(
            event,
            WindowEvent::KeyboardInput { .. }
                | WindowEvent::MouseInput { .. }
                | WindowEvent::MouseWheel { .. }
        );
        if let (Some(gpu), Some(window)) = (self.gpu.as_mut(), self.window.as_ref()) {
            if gpu.ui.on_event(window, &event) && input {
                return; // egui took it (a slider, a text field)
            }
            if let WindowEvent::KeyboardInput { event: k, .. } = &event {
                if k.physical_key == PhysicalKey::Code(KeyCode::F1) && k.state == ElementState::Pressed {
                    gpu.ui.visible = !gpu.ui.visible;
                }
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(_) => self.resized = true,
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    if code == KeyCode::Escape {
                        event_loop.exit();
                    } else if event.state == ElementState::Pressed {
                        self.keys.insert(code);
                    } else {
                        self.keys.remove(&code);
                    }
                }
            }
            WindowEvent::MouseInput { state, button: MouseButton::Right, .. } => {
                self.looking = state == ElementState::Pressed;
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.speed = (self.speed * 1.2f32.powf(steps)).clamp(0.1, 200.0);
            }
            WindowEvent::RedrawRequested => match self.frame() {
                Ok(true) => {}
                Ok(false) => event_loop.exit(),
                Err(e) => {
                    self.error = Some(e);
                    event_loop.exit();
                }
            },
            _ => {}
        }
    }

    fn device_event(&mut self, _: &ActiveEventLoop, _: winit::event::DeviceId, event: DeviceEvent) {
        if let (DeviceEvent::MouseMotion { delta }, true) = (event, self.looking) {
            let (yaw, pitch) = self.yaw_pitch;
            self.yaw_pitch =
                (yaw + delta.0 as f32 * 0.003, (pitch - delta.1 as f32 * 0.003).clamp(-1.5, 1.5));
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(w) = &self.window {
            w.request_redraw();
        }
    }
}

/// Runs the demo until the window closes (or `frames` are done).
pub fn run(opts: DemoOptions) -> Result<DemoResult> {
    let cam = &opts.scene.fog.camera;
    let opts_position = cam.position;
    let d = (cam.look_at - cam.position).normalize_or_zero();
    let yaw_pitch = (d.x.atan2(-d.z), d.y.asin());
    let event_loop = EventLoop::new().map_err(err)?;
    let mut demo = Demo {
        opts,
        window: None,
        gpu: None,
        error: None,
        result: DemoResult::default(),
        keys: HashSet::new(),
        looking: false,
        yaw_pitch,
        speed: 4.0,
        last: std::time::Instant::now(),
        resized: false,
        first_position: opts_position,
    };
    event_loop.run_app(&mut demo).map_err(err)?;
    let log = demo.gpu.as_ref().map(|g| g.device.validation_log());
    if let Some(gpu) = &demo.gpu {
        gpu.ring.wait_all()?;
    }
    // The swapchain and surface go before the window.
    drop(demo.gpu.take());
    drop(demo.window.take());
    if let Some(e) = demo.error {
        return Err(e);
    }
    demo.result.validation_errors = log.map(|l| l.error_count()).unwrap_or(0);
    Ok(demo.result)
}
