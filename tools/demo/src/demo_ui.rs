//! The demo's egui layer: input through egui-winit, the profiler overlay
//! (`brume_profiler::overlay`) and the live fog controls, drawn by egui-ash-renderer
//! straight into the swapchain image (dynamic rendering, loading what the blit put there).
//! F1 shows and hides it. Data flow: window events → [`DemoUi::on_event`]; each frame the
//! profiler's resolved timings → [`DemoUi::add_frame`]; [`DemoUi::record`] runs the UI on
//! the scene (the controls edit it in place) and records its draw.
use brume_fog::{FogScene, FramePlan, Integration};
use brume_lab::{LabError, Result};
use brume_profiler::overlay::{PlanView, ProfilerOverlay};
use brume_profiler::{Budgets, LiveStats, ScopeTiming};
use brume_vk::{vk, Device};
use std::sync::Arc;
use winit::window::Window;

/// What the controls changed that the demo must act on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UiChange {
    /// The froxel resolution (or another creation setting): the fog plugin is made again.
    pub rebuild: bool,
}

/// Froxel resolutions the controls offer.
const RESOLUTIONS: [[u32; 3]; 4] = [[80, 45, 32], [160, 90, 64], [160, 90, 128], [240, 135, 96]];

/// The egui state, renderer and overlay data of the demo window.
pub struct DemoUi {
    ctx: egui::Context,
    input: egui_winit::State,
    renderer: egui_ash_renderer::Renderer<egui_ash_renderer::allocator::DefaultAllocator>,
    device: Arc<Device>,
    pool: vk::CommandPool,
    /// One view per swapchain image, made when the swapchain is.
    views: Vec<(vk::Image, vk::ImageView)>,
    format: vk::Format,
    /// Textures egui freed, with the frame they were freed in: destroyed once no frame in
    /// flight can still draw with them.
    to_free: Vec<(u64, Vec<egui::TextureId>)>,
    stats: LiveStats,
    budgets: Budgets,
    /// The calibration dispatch's last time on this device, ms: the budgets' scale, by
    /// the same rule as `brume render` (none until it was timed once).
    calibration_ms: Option<f64>,
    plan: PlanView,
    /// Shown (F1 toggles).
    pub visible: bool,
    /// Vertices egui drew in the last frame.
    pub last_vertices: usize,
    /// The last live shader reload: (it worked, what happened).
    pub shader_status: Option<(bool, String)>,
    /// The fog's device memory and the device allocator's, as of the last resolved frame.
    pub memory: Option<(brume_fog::FogMemory, brume_vk::MemoryUsage)>,
    /// The plugin's hitches (pipelines built inside frames): (shader and variant, ms).
    pub hitches: Vec<(String, f64)>,
}

fn err(e: impl std::fmt::Display) -> LabError {
    LabError::Other(format!("demo overlay: {e}"))
}

impl DemoUi {
    /// For `window`, drawing into swapchain images of `format`.
    pub fn new(
        device: &Arc<Device>,
        window: &Window,
        format: vk::Format,
        in_flight: usize,
    ) -> Result<DemoUi> {
        let ctx = egui::Context::default();
        let input = egui_winit::State::new(
            ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let srgb = matches!(format, vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB);
        let renderer = egui_ash_renderer::Renderer::with_default_allocator(
            device.instance().raw(),
            device.physical(),
            device.raw().clone(),
            egui_ash_renderer::RenderMode::DynamicRendering(egui_ash_renderer::DynamicRendering {
                color_attachment_format: format,
                depth_attachment_format: None,
                stencil_attachment_format: None,
            }),
            egui_ash_renderer::Options {
                in_flight_frames: in_flight,
                srgb_framebuffer: srgb,
                ..Default::default()
            },
        )
        .map_err(err)?;
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.graphics_queue().family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT | vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid device; destroyed in Drop.
        let pool = unsafe { device.raw().create_command_pool(&info, None) }.map_err(err)?;
        Ok(DemoUi {
            ctx,
            input,
            renderer,
            device: device.clone(),
            pool,
            views: Vec::new(),
            format,
            to_free: Vec::new(),
            stats: LiveStats::new(120),
            budgets: Budgets::default(),
            calibration_ms: None,
            plan: PlanView::default(),
            visible: true,
            last_vertices: 0,
            shader_status: None,
            memory: None,
            hitches: Vec::new(),
        })
    }

    /// A window event; true when egui used it (the camera should then ignore it).
    pub fn on_event(&mut self, window: &Window, event: &winit::event::WindowEvent) -> bool {
        self.visible && self.input.on_window_event(window, event).consumed
    }

    /// One resolved frame of the profiler and the plan it ran.
    pub fn add_frame(&mut self, timings: &[ScopeTiming], plan: Option<&FramePlan>) {
        self.stats.add_frame(timings);
        if let Some(t) = timings.iter().find(|t| t.name == brume_profiler::CALIBRATION_SCOPE) {
            self.calibration_ms = Some(t.gpu_ms);
        }
        if let Some(p) = plan {
            self.plan = PlanView {
                passes: p.passes.iter().map(|s| s.to_string()).collect(),
                omitted: p.omitted.iter().map(|o| (o.what.to_string(), o.why.clone())).collect(),
            };
        }
    }

    /// Forgets the views of the old swapchain images (call after waiting for the frames in
    /// flight, when the swapchain was made again).
    pub fn swapchain_recreated(&mut self) {
        for (_, view) in self.views.drain(..) {
            // SAFETY: no frame in flight uses it (the caller waited).
            unsafe { self.device.raw().destroy_image_view(view, None) };
        }
    }

    fn view(&mut self, image: vk::Image) -> Result<vk::ImageView> {
        if let Some((_, v)) = self.views.iter().find(|(i, _)| *i == image) {
            return Ok(*v);
        }
        let info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(self.format)
            .subresource_range(color_range());
        // SAFETY: a swapchain image of this device.
        let view = unsafe { self.device.raw().create_image_view(&info, None) }.map_err(err)?;
        self.views.push((image, view));
        Ok(view)
    }

    /// Runs the UI for frame `frame` (its controls edit `scene`) and records its draw into
    /// `image` (the swapchain image, in TRANSFER_DST_OPTIMAL after the blit), leaving it in
    /// PRESENT_SRC. Textures egui uploads go through their own submission first.
    pub fn record(
        &mut self,
        window: &Window,
        cmd: vk::CommandBuffer,
        image: vk::Image,
        extent: [u32; 2],
        frame: u64,
        scene: &mut FogScene,
    ) -> Result<UiChange> {
        let done = frame.saturating_sub(2);
        let (old, keep): (Vec<_>, Vec<_>) = self.to_free.drain(..).partition(|(f, _)| *f < done);
        self.to_free = keep;
        for id in old.into_iter().flat_map(|(_, ids)| ids) {
            self.renderer.free_texture(id).map_err(err)?;
        }
        let raw = self.input.take_egui_input(window);
        let mut change = UiChange::default();
        let visible = self.visible;
        let (stats, budgets, plan, status) = (&self.stats, &self.budgets, &self.plan, &self.shader_status);
        let calibration_ms = self.calibration_ms;
        let memory = self.memory;
        let hitches = &self.hitches;
        let device_name = self.device.name().to_string();
        let mut output = self.ctx.run_ui(raw, |ui| {
            if !visible {
                return;
            }
            egui::Window::new("Brume").default_width(380.0).show(ui.ctx(), |ui| {
                egui::CollapsingHeader::new("Fog").default_open(true).show(ui, |ui| {
                    change = controls(ui, scene);
                });
                if let Some((ok, text)) = status {
                    let colour =
                        if *ok { brume_profiler::overlay::WITHIN } else { brume_profiler::overlay::OVER };
                    ui.colored_label(colour, format!("shaders: {text}"));
                }
                egui::CollapsingHeader::new("GPU profiler").default_open(true).show(ui, |ui| {
                    let overlay = ProfilerOverlay {
                        stats,
                        // One rule with `brume render`: budgets scaled by the calibration
                        // dispatch timed on this device (no bars against them before that).
                        budget: budgets
                            .for_device(&device_name)
                            .and_then(|b| b.scale(calibration_ms).map(|s| (b, s))),
                        plan: Some(plan),
                        hitches,
                        enabled: true,
                    };
                    overlay.show(ui);
                });
                if let Some((fog, device)) = memory {
                    egui::CollapsingHeader::new("Device memory").default_open(false).show(ui, |ui| {
                        memory_view(ui, &fog, &device);
                    });
                }
            });
        });
        self.input.handle_platform_output(window, output.platform_output);
        let queue = self.device.graphics_queue().raw;
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.renderer.set_texture(queue, self.pool, *id, delta).map_err(err)?;
            }
        }
        let freed: Vec<egui::TextureId> = output.textures_delta.free.drain().collect();
        if !freed.is_empty() {
            self.to_free.push((frame, freed));
        }
        // Every delta is handled (egui checks that none is dropped unapplied).
        output.textures_delta.clear();
        let primitives = self.ctx.tessellate(output.shapes, output.pixels_per_point);
        self.last_vertices = primitives
            .iter()
            .map(|p| match &p.primitive {
                egui::epaint::Primitive::Mesh(m) => m.vertices.len(),
                egui::epaint::Primitive::Callback(_) => 0,
            })
            .sum();
        let view = self.view(image)?;
        let d = self.device.raw();
        let attachment = [vk::RenderingAttachmentInfo::default()
            .image_view(view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::LOAD)
            .store_op(vk::AttachmentStoreOp::STORE)];
        let vk_extent = vk::Extent2D { width: extent[0], height: extent[1] };
        let rendering = vk::RenderingInfo::default()
            .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent: vk_extent })
            .layer_count(1)
            .color_attachments(&attachment);
        let attached = (
            vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            vk::AccessFlags2::COLOR_ATTACHMENT_READ | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        );
        let attachment_layout = vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL;
        brume_vk::barrier::color_image(
            &self.device,
            cmd,
            image,
            (vk::ImageLayout::TRANSFER_DST_OPTIMAL, attachment_layout),
            (vk::PipelineStageFlags2::BLIT, vk::AccessFlags2::TRANSFER_WRITE),
            attached,
        );
        // SAFETY: recording into `cmd`; the image is the acquired swapchain image.
        unsafe { d.cmd_begin_rendering(cmd, &rendering) };
        let drawn = self.renderer.cmd_draw(cmd, vk_extent, output.pixels_per_point, &primitives).map_err(err);
        // SAFETY: as above.
        unsafe { d.cmd_end_rendering(cmd) };
        brume_vk::barrier::color_image(
            &self.device,
            cmd,
            image,
            (attachment_layout, vk::ImageLayout::PRESENT_SRC_KHR),
            (vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE),
            (vk::PipelineStageFlags2::BOTTOM_OF_PIPE, vk::AccessFlags2::NONE),
        );
        drawn?;
        Ok(change)
    }
}

impl Drop for DemoUi {
    fn drop(&mut self) {
        self.swapchain_recreated();
        // SAFETY: the demo waited for every frame before dropping the UI.
        unsafe { self.device.raw().destroy_command_pool(self.pool, None) };
    }
}

/// The fog's device memory by what it is for, against the whole device's (docs/memory.md).
fn memory_view(ui: &mut egui::Ui, fog: &brume_fog::FogMemory, device: &brume_vk::MemoryUsage) {
    let mb = |b: u64| format!("{:.2} MB", b as f64 / (1024.0 * 1024.0));
    egui::Grid::new("fog memory").striped(true).show(ui, |ui| {
        for (what, bytes) in [
            ("volumes", fog.volumes),
            ("history", fog.history),
            ("per frame", fog.per_frame),
            ("buffers", fog.buffers),
            ("debug S, T", fog.debug),
            ("retired", fog.retired),
            ("fog total", fog.total()),
        ] {
            ui.label(what);
            ui.label(mb(bytes));
            ui.end_row();
        }
        ui.label("descriptor sets");
        ui.label(fog.descriptor_sets.to_string());
        ui.end_row();
        ui.label("device (all)");
        ui.label(format!("{} in {} allocations", mb(device.allocated_bytes), device.allocations));
        ui.end_row();
    });
}

fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(1)
}

/// The live fog controls; they edit the scene in place.
fn controls(ui: &mut egui::Ui, scene: &mut FogScene) -> UiChange {
    let mut change = UiChange::default();
    let m = &mut scene.medium;
    // Density and albedo over the medium's grey σt; the colour ratio of σs is kept.
    let st = m.extinction();
    let mut density = st.max_element();
    let mut albedo = if density > 0.0 { (m.scattering.max_element() / density).clamp(0.0, 1.0) } else { 0.9 };
    let colour = if m.scattering.max_element() > 0.0 {
        m.scattering / m.scattering.max_element()
    } else {
        brume_fog::glam::Vec3::ONE
    };
    let d0 = (density, albedo);
    ui.add(egui::Slider::new(&mut density, 0.0..=0.5).logarithmic(true).text("extinction σt (1/m)"));
    ui.add(egui::Slider::new(&mut albedo, 0.0..=1.0).text("albedo σs/σt"));
    if (density, albedo) != d0 {
        m.scattering = colour * density * albedo;
        m.absorption = brume_fog::glam::Vec3::splat(density) - m.scattering;
        m.absorption = m.absorption.max(brume_fog::glam::Vec3::ZERO);
    }
    ui.add(egui::Slider::new(&mut m.anisotropy, -0.95..=0.95).text("phase g"));
    ui.add(egui::Slider::new(&mut m.noise.amplitude, 0.0..=1.0).text("noise amplitude"));
    if let Some(sun) = &mut scene.sun {
        let l = sun.direction_to_sun.normalize();
        let (mut azimuth, mut elevation) = (l.x.atan2(-l.z).to_degrees(), l.y.asin().to_degrees());
        let a0 = (azimuth, elevation);
        ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("sun azimuth (°)"));
        ui.add(egui::Slider::new(&mut elevation, -10.0..=90.0).text("sun elevation (°)"));
        if (azimuth, elevation) != a0 {
            let (a, e) = (azimuth.to_radians(), elevation.to_radians());
            sun.direction_to_sun = brume_fog::glam::Vec3::new(a.sin() * e.cos(), e.sin(), -a.cos() * e.cos());
        }
    }
    let s = &mut scene.settings;
    let mut temporal = s.temporal.is_some();
    ui.checkbox(&mut temporal, "temporal reprojection (0.9)");
    s.temporal = temporal.then_some(s.temporal.unwrap_or(0.9));
    let mut riemann = s.integration == Integration::Riemann;
    ui.checkbox(&mut riemann, "AC4's Riemann sum (instead of the exact slice integral)");
    s.integration = if riemann { Integration::Riemann } else { Integration::EnergyConserving };
    let before = s.resolution;
    egui::ComboBox::from_label("froxels")
        .selected_text(format!("{}×{}×{}", s.resolution[0], s.resolution[1], s.resolution[2]))
        .show_ui(ui, |ui| {
            for r in RESOLUTIONS {
                ui.selectable_value(&mut s.resolution, r, format!("{}×{}×{}", r[0], r[1], r[2]));
            }
        });
    change.rebuild = s.resolution != before;
    change
}
