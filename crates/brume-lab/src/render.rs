//! `brume render`: the host, the fog plugin and N timed frames on a real device.
use crate::image_io::RgbImage;
use crate::soak::{MemoryReading, ProcessMemory};
use crate::Result;
use brume_fog::{Executor, FogPlugin, FogPluginDesc};
use brume_host::{AsyncFrame, AsyncFrames, Host, HostDesc};
use brume_profiler::{
    BudgetReport, Budgets, Calibration, GpuProfiler, PassStats, Summary, TraceRecorder, CALIBRATION_SCOPE,
};
use brume_scene::Scene;
use brume_vk::{vk, Device, DeviceDesc, FramesInFlight, Image, InstanceDesc};
use std::sync::Arc;

/// Passes the host records (the fog's are `brume_fog::Pass::scopes`).
pub const HOST_PASSES: &[&str] =
    &["host_constants", "sun_cascades", "light_shadows", "depth_prepass", "surface", "reference_copy"];

/// The scope around each frame's queue submission, and the one around the fog's passes.
pub const SUBMIT_SCOPE: &str = "graphics_submit";
/// The scope around everything `FogPlugin::record` records.
pub const FOG_SCOPE: &str = "fog";
/// The scope around the async path's compute-queue submission.
pub const COMPUTE_SUBMIT_SCOPE: &str = "compute_submit";

/// How to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Output width; default the scene's.
    pub width: Option<u32>,
    /// Output height; default the scene's.
    pub height: Option<u32>,
    /// Frames to render (≥ 1); timings are taken over the frames after the first.
    pub frames: u32,
    /// Validation and synchronization validation on (also on with `BRUME_VALIDATION=1`).
    pub validation: bool,
    /// Show a progress bar on stderr (indicatif; hidden when stderr is not a terminal).
    pub progress: bool,
    /// Texels per side of each of the host's sun cascades. Default 2048: the sun edges'
    /// shafts are as sharp as these (docs/sun-edges.md).
    pub shadow_resolution: u32,
    /// Texels per side of each light shadow face. Default 512.
    pub light_shadow_resolution: u32,
    /// Record every pass and shader path whatever the scene needs (the frame plan off).
    pub full_plan: bool,
    /// The lights' near field off (`FogPlugin::set_near_lights`): the froxels take every
    /// light whole, as the async path does.
    pub no_near_lights: bool,
    /// The sun edges off (`FogPlugin::set_sun_edges`): the apply blends the froxel columns
    /// as they are, as the async path does.
    pub no_sun_edges: bool,
    /// The light paths' table off (`FogPlugin::set_light_paths`): density + lighting takes
    /// the fog volumes' chords on every light path.
    pub no_light_paths: bool,
    /// Measure apply as an engine runs it (no S and T images, which are then not read
    /// back) against a plain copy of the host's colour image of the same size, timed as
    /// `reference_copy`.
    pub apply_benchmark: bool,
    /// Budget tables to check the medians against (default: AC4's, scaled by the
    /// calibration dispatch timed in each frame).
    pub budgets: Budgets,
    /// Render with the per-pixel ray march instead of the froxel passes.
    pub ray_march: Option<brume_fog::RayMarchSettings>,
    /// The fog's compute phase in its own command buffer on the compute queue (the
    /// graphics queue where there is none), with timeline semaphores: docs/async-compute.md.
    pub async_compute: bool,
    /// Shader modules in place of the built-in ones (`brume render --shaders DIR`
    /// compiles a shaders_hlsl/ folder at start, so a shader edit is timed without a
    /// rebuild). Default: the built-in modules.
    pub shaders: brume_fog::ShaderSet,
    /// Test hook (the stability suite): at this frame every history fetch of the temporal
    /// pass meets NaN (`FogPlugin::poison_next_history`).
    pub poison_history_at: Option<u32>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: None,
            height: None,
            frames: 1,
            validation: false,
            progress: false,
            shadow_resolution: 2048,
            light_shadow_resolution: 512,
            full_plan: false,
            no_near_lights: false,
            no_sun_edges: false,
            no_light_paths: false,
            apply_benchmark: false,
            budgets: Budgets::default(),
            ray_march: None,
            async_compute: false,
            shaders: brume_fog::ShaderSet::default(),
            poison_history_at: None,
        }
    }
}

/// One timed pass.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PassTiming {
    /// Pass name.
    pub name: String,
    /// Queue it ran on.
    pub queue: String,
    /// `"host"`, `"fog"` or `"profiler"` (the calibration dispatch).
    pub owner: String,
    /// Milliseconds over the timed frames.
    pub gpu_ms: Summary,
    /// Its budget row's time on this device (the row covers this and the row's other
    /// passes), when the budget table has one.
    pub budget_ms: Option<f64>,
}

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderResult {
    /// Device name.
    pub device: String,
    /// In-scattered radiance S per pixel.
    pub inscatter: RgbImage,
    /// Transmittance T per pixel.
    pub transmittance: RgbImage,
    /// The composite surface·T + S.
    pub final_color: RgbImage,
    /// Per-pass GPU times.
    pub passes: Vec<PassTiming>,
    /// Per-frame sum of the fog's passes.
    pub total_gpu_ms: Option<Summary>,
    /// Per-frame sum of the host's passes.
    pub host_gpu_ms: Option<Summary>,
    /// Frames the timings cover.
    pub timed_frames: usize,
    /// Validation errors reported (0 without validation).
    pub validation_errors: u32,
    /// Whether validation was on.
    pub validation: bool,
    /// The last frame's plan: passes, variant names, and what was left out and why.
    pub plan: PlanReport,
    /// Pipelines created during the timed frames (after the first): 0 once warm.
    pub pipelines_created_after_warm_up: u64,
    /// Pipelines the plugin built inside a `record` (none: the scene was named at
    /// creation): shader, variant, ms, frame.
    pub hitches: Vec<brume_fog::Hitch>,
    /// CPU time of `FogPlugin::record` (plan, checks, descriptor sets, recording), µs,
    /// median over the timed frames.
    pub record_cpu_us: f64,
    /// The calibration dispatch's median time on this device, ms.
    pub calibration_ms: Option<f64>,
    /// The medians against the budget table for this device (none without a table or a
    /// calibration).
    pub budget: Option<BudgetReport>,
    /// Every timed frame's scopes (nested: the submission, the fog, its passes), for
    /// `--trace`.
    pub trace: TraceRecorder,
    /// Memory after frame [`MEMORY_WARM_FRAME`] (or the first frame of a shorter render)
    /// and at the end: the process, the device allocator, the plugin.
    pub memory: Option<(MemoryReading, MemoryReading)>,
}

/// The frame after which `render` takes its first memory reading (the issue's "between
/// 60 and 300 frames").
pub const MEMORY_WARM_FRAME: u32 = 60;

/// A frame plan as timings.json shows it.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PlanReport {
    /// Passes the fog recorded.
    pub passes: Vec<String>,
    /// Shader paths compiled in (variant bits by name; `all` when unspecialised).
    pub variants: Vec<String>,
    /// (what, why) of everything left out.
    pub omitted: Vec<(String, String)>,
}

impl PlanReport {
    fn of(plan: &brume_fog::FramePlan) -> PlanReport {
        PlanReport {
            passes: plan.passes.iter().map(|p| p.to_string()).collect(),
            variants: if plan.full {
                vec!["all".into()]
            } else {
                plan.variant_names().iter().map(|v| v.to_string()).collect()
            },
            omitted: plan.omitted.iter().map(|o| (o.what.to_string(), o.why.clone())).collect(),
        }
    }
}

/// An RGBA32F image (in GENERAL layout) read back as RGB.
pub fn read_rgb(image: &Image, device: &Arc<Device>) -> Result<RgbImage> {
    let bytes = image.read_back(device, vk::ImageLayout::GENERAL)?;
    let [w, h, _] = image.extent();
    let pixels = bytes
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect();
    Ok(RgbImage { width: w, height: h, pixels })
}

/// Renders `scene` and reads back the outputs. The device is created and destroyed here,
/// so the validation count includes the leak report.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<RenderResult> {
    let width = opts.width.unwrap_or(scene.width);
    let height = opts.height.unwrap_or(scene.height);
    brume_fog::check_output_size([width, height])?;
    let scene = scene.clone().with_size(width, height);
    scene.fog.validate()?;
    brume_fog::check_budgets(&opts.budgets, "the render's budget tables")?;
    let mut instance = InstanceDesc::default();
    if opts.validation {
        instance.validation = true;
        instance.sync_validation = true;
    }
    let validation = instance.validation;
    let device = Device::new(&DeviceDesc { instance, device_name: None, extensions: Vec::new() })?;
    let log = device.validation_log();
    let result = render_on(&device, &scene, opts);
    let name = device.name().to_string();
    drop(device);
    let mut r = result?;
    r.device = name;
    r.validation = validation;
    r.validation_errors = log.error_count();
    Ok(r)
}

fn render_on(device: &Arc<Device>, scene: &Scene, opts: &RenderOptions) -> Result<RenderResult> {
    let frames = opts.frames.max(1);
    let bar = crate::progress_bar(frames as u64, opts.progress, "frames");
    let size = [scene.width, scene.height];
    let host = Host::with_shaders(
        &HostDesc {
            device,
            geometry: &scene.geometry,
            size,
            shadow_resolution: opts.shadow_resolution,
            light_shadow_faces: brume_host::light_shadows::face_count(&scene.fog),
            light_shadow_resolution: opts.light_shadow_resolution,
        },
        &opts.shaders,
    )?;
    const IN_FLIGHT: usize = 2;
    let mut fog = FogPlugin::with_shaders(
        &FogPluginDesc {
            device,
            settings: &scene.fog.settings,
            scene: Some(&scene.fog),
            output_size: size,
            frames_in_flight: IN_FLIGHT as u32,
            sun_atlas: Some(host.sun_atlas_desc()),
            debug_outputs: !opts.apply_benchmark,
        },
        opts.shaders.clone(),
    )?;
    fog.force_full_plan(opts.full_plan);
    fog.set_near_lights(!opts.no_near_lights);
    fog.set_sun_edges(!opts.no_sun_edges);
    fog.set_light_paths(!opts.no_light_paths);
    fog.set_ray_march(opts.ray_march)?;
    let scratch = if opts.apply_benchmark {
        // (Sampled only because every brume-vk image gets a view.)
        let usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::SAMPLED;
        Some(Image::new(
            device,
            &brume_vk::ImageDesc::d2("reference copy", size[0], size[1], host.color().format(), usage),
        )?)
    } else {
        None
    };
    let mut warm_pipelines = 0;
    let mut record_us: Vec<f64> = Vec::new();
    let mut profiler = GpuProfiler::new(device, 48, IN_FLIGHT)?;
    let mut calibration = Calibration::new(device)?;
    let mut ring = if opts.async_compute {
        Ring::Async(AsyncFrames::new(device, IN_FLIGHT)?)
    } else {
        Ring::Inline(FramesInFlight::new(device, device.graphics_queue().family, IN_FLIGHT)?)
    };
    let mut stats = PassStats::default();
    let mut trace = TraceRecorder::default();
    let mut resolved = 0u64;
    let mut resolve_until = |profiler: &mut GpuProfiler,
                             ring: &Ring,
                             end: u64,
                             stats: &mut PassStats,
                             trace: &mut TraceRecorder|
     -> Result<()> {
        while resolved < end {
            ring.wait_frame(resolved)?;
            // The frame's fence has signalled: its timestamps must be available.
            let timings = profiler.try_resolve(resolved)?.ok_or_else(|| {
                crate::LabError::Other(format!("frame {resolved}: timestamps not available"))
            })?;
            if resolved > 0 || frames == 1 {
                stats.add_frame(&timings);
                trace.add_frame(resolved, &timings);
            }
            resolved += 1;
            bar.inc(1);
        }
        Ok(())
    };
    let warm_frame = MEMORY_WARM_FRAME.min(frames - 1) as u64;
    let mut warm_memory = None;
    for f in 0..frames as u64 {
        if f == 1 {
            warm_pipelines = device.pipelines_created();
        }
        if f == warm_frame {
            ProcessMemory::reset_peak();
            warm_memory = MemoryReading::take(f as u32, device, &fog);
        }
        if opts.poison_history_at == Some(f as u32) {
            fog.poison_next_history();
        }
        // The scene's motion (still unless the file keys it): frame f's camera and lights.
        let frame_fog = scene.fog_at(f as u32);
        let cmds = ring.begin()?;
        // The profiler slot this frame reuses belonged to frame f - IN_FLIGHT: read it first.
        resolve_until(
            &mut profiler,
            &ring,
            (f + 1).saturating_sub(IN_FLIGHT as u64),
            &mut stats,
            &mut trace,
        )?;
        profiler.begin_frame()?;
        if let Some(a) = cmds.1 {
            // The async path: shadows | fog compute (compute queue) | surfaces | apply.
            let mut fog_cpu = std::time::Duration::ZERO;
            let shadows = {
                let mut exec = Executor::new(device, a.shadows, Some(&mut profiler), "graphics");
                let submit = exec.open_scope(SUBMIT_SCOPE)?;
                let shadows = host.record_shadows(&mut exec, &frame_fog)?;
                exec.close_scope(submit);
                shadows
            };
            let inputs = host.frame_inputs(&shadows, ring.serial()?);
            {
                let mut exec = Executor::new(device, a.compute, Some(&mut profiler), "compute");
                let submit = exec.open_scope(COMPUTE_SUBMIT_SCOPE)?;
                let fog_scope = exec.open_scope(FOG_SCOPE)?;
                let t0 = std::time::Instant::now();
                fog.record_compute(&mut exec, &frame_fog, &inputs)?;
                fog_cpu += t0.elapsed();
                exec.close_scope(fog_scope);
                exec.close_scope(submit);
            }
            {
                let mut exec = Executor::new(device, a.surfaces, Some(&mut profiler), "graphics");
                let submit = exec.open_scope(SUBMIT_SCOPE)?;
                host.record_surfaces(&mut exec, &frame_fog)?;
                exec.close_scope(submit);
            }
            {
                let mut exec = Executor::new(device, a.apply, Some(&mut profiler), "graphics");
                let submit = exec.open_scope(SUBMIT_SCOPE)?;
                let fog_scope = exec.open_scope(FOG_SCOPE)?;
                let t0 = std::time::Instant::now();
                fog.record_apply(&mut exec, &inputs)?;
                fog_cpu += t0.elapsed();
                exec.close_scope(fog_scope);
                if f > 0 || frames == 1 {
                    record_us.push(fog_cpu.as_secs_f64() * 1e6);
                }
                exec.scoped(CALIBRATION_SCOPE, |cmd| {
                    calibration.record(cmd);
                    Ok(())
                })?;
                exec.close_scope(submit);
            }
        } else {
            let cmd = cmds.0;
            let mut exec = Executor::new(device, cmd, Some(&mut profiler), "graphics");
            let submit = exec.open_scope(SUBMIT_SCOPE)?;
            let shadows = host.record(&mut exec, &frame_fog)?;
            let inputs = host.frame_inputs(&shadows, ring.serial()?);
            let t0 = std::time::Instant::now();
            let fog_scope = exec.open_scope(FOG_SCOPE)?;
            fog.record(&mut exec, &frame_fog, &inputs)?;
            exec.close_scope(fog_scope);
            if f > 0 || frames == 1 {
                record_us.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            if let Some(dst) = &scratch {
                reference_copy(device, &mut exec, host.color(), dst)?;
            }
            // The budget scaling rule's calibration: the same run, the same queue.
            exec.scoped(CALIBRATION_SCOPE, |cmd| {
                calibration.record(cmd);
                Ok(())
            })?;
            exec.close_scope(submit);
        }
        profiler.end_frame()?;
        ring.submit(device)?;
    }
    resolve_until(&mut profiler, &ring, frames as u64, &mut stats, &mut trace)?;
    bar.finish_and_clear();
    ring.wait_all()?;
    let end_memory = MemoryReading::take(frames, device, &fog);
    let final_image = host.final_color();
    let empty = || RgbImage { width: 0, height: 0, pixels: Vec::new() };
    let (inscatter, transmittance) = match fog.debug_outputs() {
        Some((s_image, t_image)) => (read_rgb(s_image, device)?, read_rgb(t_image, device)?),
        None => (empty(), empty()),
    };
    let calibration_ms = stats.passes().iter().find(|p| p.0 == CALIBRATION_SCOPE).map(|p| p.2.median);
    let table = opts.budgets.for_device(device.name());
    let budget = table.and_then(|t| {
        let scale = t.scale(calibration_ms)?;
        let medians: Vec<(String, f64)> = stats.passes().into_iter().map(|(n, _, s)| (n, s.median)).collect();
        Some(t.check(scale, &medians))
    });
    let passes: Vec<PassTiming> = stats
        .passes()
        .into_iter()
        .map(|(name, queue, gpu_ms)| {
            // The fog's scopes are its passes' (brume_fog::Pass); the rest are the host's.
            let owner = if brume_fog::Pass::of_scope(&name).is_some() {
                "fog"
            } else if name == CALIBRATION_SCOPE {
                "profiler"
            } else {
                "host"
            };
            let budget_ms = match (table, &budget) {
                (Some(t), Some(b)) => b.budget_of(t, &name),
                _ => None,
            };
            PassTiming { name, queue, owner: owner.to_string(), gpu_ms, budget_ms }
        })
        .collect();
    let (host_series, fog_series) = per_frame_sums(&stats, &passes);
    Ok(RenderResult {
        device: String::new(),
        inscatter,
        transmittance,
        final_color: read_rgb(final_image, device)?,
        passes,
        total_gpu_ms: Summary::of(&fog_series),
        host_gpu_ms: Summary::of(&host_series),
        timed_frames: stats.frames(),
        validation_errors: 0,
        validation: false,
        plan: fog.last_plan().map(PlanReport::of).unwrap_or_default(),
        pipelines_created_after_warm_up: if frames > 1 {
            device.pipelines_created() - warm_pipelines
        } else {
            0
        },
        record_cpu_us: {
            record_us.sort_by(f64::total_cmp);
            record_us.get(record_us.len() / 2).copied().unwrap_or(0.0)
        },
        calibration_ms,
        budget,
        trace,
        memory: warm_memory.zip(end_memory),
        hitches: fog.hitches().to_vec(),
    })
}

/// The frame ring of either path.
/// The frames-in-flight ring `render` and the soak submit through.
pub(crate) enum Ring {
    Inline(FramesInFlight),
    Async(AsyncFrames),
}

impl Ring {
    /// The inline command buffer, or the async frame's four.
    pub(crate) fn begin(&mut self) -> Result<(vk::CommandBuffer, Option<AsyncFrame>)> {
        Ok(match self {
            Ring::Inline(r) => (r.begin()?, None),
            Ring::Async(r) => {
                let a = r.begin()?;
                (a.apply, Some(a))
            }
        })
    }

    /// The frame being recorded and the newest one the GPU finished, as the fog's serial.
    pub(crate) fn serial(&self) -> Result<brume_fog::FrameSerial> {
        let [frame, completed] = match self {
            Ring::Inline(r) => r.serials()?,
            Ring::Async(r) => r.serials()?,
        };
        Ok(brume_fog::FrameSerial::new(frame, completed))
    }

    pub(crate) fn submit(&mut self, device: &Device) -> Result<()> {
        match self {
            Ring::Inline(r) => {
                r.submit(device.graphics_queue())?;
            }
            Ring::Async(r) => {
                r.submit()?;
            }
        }
        Ok(())
    }

    pub(crate) fn wait_frame(&self, index: u64) -> Result<()> {
        match self {
            Ring::Inline(r) => r.wait_frame(index)?,
            Ring::Async(r) => r.wait_frame(index)?,
        }
        Ok(())
    }

    pub(crate) fn wait_all(&self) -> Result<()> {
        match self {
            Ring::Inline(r) => r.wait_all()?,
            Ring::Async(r) => r.wait_all()?,
        }
        Ok(())
    }
}

/// A plain copy of `src` (the host's colour, SHADER_READ_ONLY) into `dst`: what apply is
/// measured against.
fn reference_copy(device: &Arc<Device>, exec: &mut Executor, src: &Image, dst: &Image) -> Result<()> {
    use brume_vk::barrier;
    let ro = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
    let reads = (
        vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::FRAGMENT_SHADER,
        vk::AccessFlags2::SHADER_SAMPLED_READ,
    );
    let copy_read = (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ);
    let copy_write = (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE);
    exec.scoped("reference_copy", |cmd| {
        barrier::image(device, cmd, src, (ro, vk::ImageLayout::TRANSFER_SRC_OPTIMAL), reads, copy_read);
        barrier::image(
            device,
            cmd,
            dst,
            (vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_DST_OPTIMAL),
            copy_write,
            copy_write,
        );
        let [w, h, _] = src.extent();
        let layers =
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1);
        let region = vk::ImageCopy::default()
            .src_subresource(layers)
            .dst_subresource(layers)
            .extent(vk::Extent3D { width: w, height: h, depth: 1 });
        // SAFETY: recording; both images are in the layouts named.
        unsafe {
            device.raw().cmd_copy_image(
                cmd,
                src.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        barrier::image(device, cmd, src, (vk::ImageLayout::TRANSFER_SRC_OPTIMAL, ro), copy_read, reads);
        Ok(())
    })?;
    Ok(())
}

/// Per-frame sums of host and fog passes.
fn per_frame_sums(stats: &PassStats, passes: &[PassTiming]) -> (Vec<f64>, Vec<f64>) {
    let mut host = vec![0.0; stats.frames()];
    let mut fog = vec![0.0; stats.frames()];
    for p in passes {
        let series = stats.series(&p.name, &p.queue);
        let target = match p.owner.as_str() {
            "host" => &mut host,
            "fog" => &mut fog,
            _ => continue,
        };
        for (i, v) in series.iter().enumerate().take(target.len()) {
            target[i] += v;
        }
    }
    (host, fog)
}
