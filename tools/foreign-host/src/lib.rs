//! A foreign host: an engine of its own, in plain ash, driving the Brume fog plugin.
//!
//! It creates its own instance (validation and synchronization validation on, its own
//! messenger counting errors, the leak report included), its own device with the features
//! Brume needs, and per frame in flight its own depth, colour and target images
//! (different images each slot), clears them, hands them to `FogPlugin::record` with
//! their layouts and last uses, copies the target out every frame (a cross-frame read),
//! resizes mid-run, and checks the composite against the closed form of a homogeneous
//! medium. It can record twice a frame (`records_per_frame`) and commit one [`Misuse`]
//! (misuse.rs) to show what the plugin refuses. Nothing from brume-host or brume-scene:
//! only `brume_vk::Device::from_raw`.
mod misuse;

pub use misuse::{CountingScopes, Misuse, MISUSE_FRAME};

use ash::vk;
use brume_fog::{
    glam::{Mat4, Vec3},
    Camera, Executor, FogPlugin, FogPluginDesc, FogScene, FogSettings, FrameInputs, FrameSerial,
    FrameShadows, HostImage, HostTarget, Medium, Sun,
};
use std::ffi::c_void;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Mutex;

/// Any failure of the example.
pub type Error = Box<dyn std::error::Error>;

/// How to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Output sizes before and after the resize.
    pub sizes: [[u32; 2]; 2],
    /// Frames at each size.
    pub frames_per_size: u32,
    /// Frames in flight (each with its own images).
    pub frames_in_flight: usize,
    /// Forward Z with a finite far plane (`perspective_rh`) instead of reversed-Z, infinite.
    pub forward_depth: bool,
    /// A sub-pixel TAA-style jitter of the projection, in pixels.
    pub jitter_px: [f32; 2],
    /// `record` calls per frame into the same target (a second view, a blit-then-record).
    pub records_per_frame: u32,
    /// A misuse to commit at frame [`MISUSE_FRAME`].
    pub misuse: Option<Misuse>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            sizes: [[160, 90], [224, 126]],
            frames_per_size: 4,
            frames_in_flight: 2,
            forward_depth: false,
            jitter_px: [0.0, 0.0],
            records_per_frame: 1,
            misuse: None,
        }
    }
}

/// What the run saw.
#[derive(Debug)]
pub struct Report {
    /// Device name.
    pub device: String,
    /// Frames recorded and submitted.
    pub frames: u32,
    /// Validation errors (the leak report included).
    pub validation_errors: u32,
    /// Their texts.
    pub validation_messages: Vec<String>,
    /// `Device::submit_and_wait` calls made by Brume over the whole run.
    pub blocking_submits: u64,
    /// The composite at the centre pixel of the last frame.
    pub centre: [f32; 3],
    /// Its closed form.
    pub expected: [f32; 3],
    /// Largest relative difference of the two.
    pub relative_error: f32,
    /// The errors `record` returned (the engine went on after each).
    pub fog_errors: Vec<String>,
    /// Scopes the plugin opened inside the `record` calls that failed (0: they recorded nothing).
    pub scopes_in_failed_records: u32,
    /// Profiler scopes that could not open (`Executor::take_scope_errors`).
    pub scope_errors: Vec<String>,
}

impl Report {
    /// No validation error, no blocking submit, the composite within 1% of the closed form.
    pub fn ok(&self) -> bool {
        self.validation_errors == 0 && self.blocking_submits == 0 && self.relative_error < 0.01
    }
}

static ERRORS: AtomicU32 = AtomicU32::new(0);
static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        ERRORS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the layer passes a valid callback-data struct for the call's duration.
        let text = unsafe { data.as_ref() }
            .and_then(|d| unsafe { d.message_as_c_str() })
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Ok(mut m) = MESSAGES.lock() {
            m.push(text);
        }
    }
    vk::FALSE
}

fn messenger_info() -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message))
}

/// The engine's own Vulkan objects.
struct Gpu {
    _entry: ash::Entry,
    instance: ash::Instance,
    debug: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    physical: vk::PhysicalDevice,
    device: ash::Device,
    family: u32,
    queue: vk::Queue,
    memory: vk::PhysicalDeviceMemoryProperties,
}

impl Gpu {
    fn new() -> Result<Gpu, Error> {
        // SAFETY: loading the system Vulkan loader.
        let entry = unsafe { ash::Entry::load() }?;
        let app =
            vk::ApplicationInfo::default().application_name(c"foreign host").api_version(vk::API_VERSION_1_3);
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        let exts = [ash::ext::debug_utils::NAME.as_ptr(), ash::ext::validation_features::NAME.as_ptr()];
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let mut chained = messenger_info();
        let info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts)
            .push_next(&mut chained)
            .push_next(&mut features);
        // SAFETY: every pointer in `info` outlives the call.
        let instance = unsafe { entry.create_instance(&info, None) }?;
        let debug = ash::ext::debug_utils::Instance::new(&entry, &instance);
        // SAFETY: valid instance.
        let messenger = unsafe { debug.create_debug_utils_messenger(&messenger_info(), None) }?;
        // SAFETY: valid instance.
        let physical =
            *unsafe { instance.enumerate_physical_devices() }?.first().ok_or("no Vulkan device")?;
        // SAFETY: valid physical device.
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE))
            .ok_or("no graphics + compute queue family")? as u32;
        let priorities = [1.0];
        let queues =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
        // What Brume needs (brume_vk::Device::REQUIRED).
        let mut f12 =
            vk::PhysicalDeviceVulkan12Features::default().timeline_semaphore(true).host_query_reset(true);
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default().synchronization2(true);
        let base = vk::PhysicalDeviceFeatures::default().shader_storage_image_write_without_format(true);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&base)
            .push_next(&mut f12)
            .push_next(&mut f13);
        // SAFETY: valid physical device and create-info.
        let device = unsafe { instance.create_device(physical, &info, None) }?;
        // SAFETY: the family was created with one queue.
        let queue = unsafe { device.get_device_queue(family, 0) };
        // SAFETY: valid physical device.
        let memory = unsafe { instance.get_physical_device_memory_properties(physical) };
        Ok(Gpu { _entry: entry, instance, debug, messenger, physical, device, family, queue, memory })
    }

    fn memory_type(&self, bits: u32, flags: vk::MemoryPropertyFlags) -> Result<u32, Error> {
        (0..self.memory.memory_type_count)
            .find(|&i| {
                bits & (1 << i) != 0 && self.memory.memory_types[i as usize].property_flags.contains(flags)
            })
            .ok_or_else(|| "no suitable memory type".into())
    }
}

/// An image with its memory, a view and the create info it was made from.
struct OwnImage {
    image: vk::Image,
    memory: vk::DeviceMemory,
    view: vk::ImageView,
    info: vk::ImageCreateInfo<'static>,
}

impl OwnImage {
    fn new(
        gpu: &Gpu,
        [w, h]: [u32; 2],
        format: vk::Format,
        usage: vk::ImageUsageFlags,
    ) -> Result<OwnImage, Error> {
        let d = &gpu.device;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: w, height: h, depth: 1 })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create-info; every object is destroyed in `destroy`.
        unsafe {
            let image = d.create_image(&info, None)?;
            let req = d.get_image_memory_requirements(image);
            let alloc = vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(
                gpu.memory_type(req.memory_type_bits, vk::MemoryPropertyFlags::DEVICE_LOCAL)?,
            );
            let memory = d.allocate_memory(&alloc, None)?;
            d.bind_image_memory(image, memory, 0)?;
            let view = d.create_image_view(
                &vk::ImageViewCreateInfo::default()
                    .image(image)
                    .view_type(vk::ImageViewType::TYPE_2D)
                    .format(format)
                    .subresource_range(range(format)),
                None,
            )?;
            Ok(OwnImage { image, memory, view, info })
        }
    }

    fn destroy(&self, gpu: &Gpu) {
        // SAFETY: the GPU no longer uses the image (the caller waited for its frames).
        unsafe {
            gpu.device.destroy_image_view(self.view, None);
            gpu.device.destroy_image(self.image, None);
            gpu.device.free_memory(self.memory, None);
        }
    }

    fn host_image(
        &self,
        name: &str,
        layout: vk::ImageLayout,
        last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
    ) -> Result<HostImage, Error> {
        Ok(HostImage::from_create_info(name, self.view, &self.info, layout, last_use)?)
    }

    fn format(&self) -> vk::Format {
        self.info.format
    }

    fn extent(&self) -> [u32; 2] {
        [self.info.extent.width, self.info.extent.height]
    }
}

fn range(format: vk::Format) -> vk::ImageSubresourceRange {
    let aspect = if format == vk::Format::D32_SFLOAT {
        vk::ImageAspectFlags::DEPTH
    } else {
        vk::ImageAspectFlags::COLOR
    };
    vk::ImageSubresourceRange::default().aspect_mask(aspect).level_count(1).layer_count(1)
}

fn transition(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    image: &OwnImage,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let barrier = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)
        .old_layout(layouts.0)
        .new_layout(layouts.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image.image)
        .subresource_range(range(image.format()))];
    // SAFETY: cmd is recording.
    unsafe {
        gpu.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&barrier))
    };
}

/// One frame slot's images and the buffer its target is copied into, and two images
/// only a misuse hands in: a target without STORAGE usage, a depth of another size.
struct Slot {
    depth: OwnImage,
    color: OwnImage,
    target: OwnImage,
    plain_target: OwnImage,
    big_depth: OwnImage,
    readback: vk::Buffer,
    readback_memory: vk::DeviceMemory,
}

const TARGET_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
const CLEAR_COLOR: [f32; 4] = [0.1, 0.2, 0.3, 1.0];
const NEAR: f32 = 0.1;
const WALL: f32 = 20.0;

impl Slot {
    fn new(gpu: &Gpu, size: [u32; 2]) -> Result<Slot, Error> {
        let sampled = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        let depth = OwnImage::new(gpu, size, vk::Format::D32_SFLOAT, sampled)?;
        let color = OwnImage::new(gpu, size, vk::Format::R16G16B16A16_SFLOAT, sampled)?;
        let target = OwnImage::new(
            gpu,
            size,
            TARGET_FORMAT,
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC,
        )?;
        let plain_target = OwnImage::new(gpu, size, TARGET_FORMAT, vk::ImageUsageFlags::SAMPLED)?;
        let big_depth = OwnImage::new(gpu, [2 * size[0], 2 * size[1]], vk::Format::D32_SFLOAT, sampled)?;
        let bytes = size[0] as u64 * size[1] as u64 * 8;
        let d = &gpu.device;
        // SAFETY: valid device; destroyed in `destroy`.
        unsafe {
            let readback = d.create_buffer(
                &vk::BufferCreateInfo::default().size(bytes).usage(vk::BufferUsageFlags::TRANSFER_DST),
                None,
            )?;
            let req = d.get_buffer_memory_requirements(readback);
            let flags = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
            let alloc = vk::MemoryAllocateInfo::default()
                .allocation_size(req.size)
                .memory_type_index(gpu.memory_type(req.memory_type_bits, flags)?);
            let readback_memory = d.allocate_memory(&alloc, None)?;
            d.bind_buffer_memory(readback, readback_memory, 0)?;
            Ok(Slot { depth, color, target, plain_target, big_depth, readback, readback_memory })
        }
    }

    fn destroy(&self, gpu: &Gpu) {
        self.depth.destroy(gpu);
        self.color.destroy(gpu);
        self.target.destroy(gpu);
        self.plain_target.destroy(gpu);
        self.big_depth.destroy(gpu);
        // SAFETY: no frame in flight uses it.
        unsafe {
            gpu.device.destroy_buffer(self.readback, None);
            gpu.device.free_memory(self.readback_memory, None);
        }
    }

    /// Clears depth to a wall at view depth `WALL` and colour to `CLEAR_COLOR`, moves the
    /// target to GENERAL; the previous frame in this slot used them in the fog (sampled
    /// reads, storage writes) and in the copy. `misuse` changes the last transitions.
    fn prepare(&self, gpu: &Gpu, cmd: vk::CommandBuffer, wall_depth: f32, misuse: Option<Misuse>) {
        let d = &gpu.device;
        let fog_reads = (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_SAMPLED_READ);
        let clear = (vk::PipelineStageFlags2::CLEAR, vk::AccessFlags2::TRANSFER_WRITE);
        let dst = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
        for image in [&self.depth, &self.color] {
            transition(gpu, cmd, image, (vk::ImageLayout::UNDEFINED, dst), fog_reads, clear);
        }
        transition(
            gpu,
            cmd,
            &self.target,
            (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
            (
                vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::TRANSFER_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
            ),
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
        );
        // SAFETY: recording; the images are in TRANSFER_DST_OPTIMAL.
        unsafe {
            d.cmd_clear_depth_stencil_image(
                cmd,
                self.depth.image,
                dst,
                &vk::ClearDepthStencilValue { depth: wall_depth, stencil: 0 },
                &[range(self.depth.format())],
            );
            d.cmd_clear_color_image(
                cmd,
                self.color.image,
                dst,
                &vk::ClearColorValue { float32: CLEAR_COLOR },
                &[range(self.color.format())],
            );
        }
        // The host owns these transitions; it tells the fog the layouts and last uses.
        let none = (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE);
        let to = match misuse {
            Some(Misuse::TransitionEndsInNone) => none,
            Some(Misuse::TransitionEndsInAllCommands) => {
                (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::NONE)
            }
            _ => fog_reads,
        };
        let read = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        if misuse != Some(Misuse::DepthInAnotherLayout) {
            transition(gpu, cmd, &self.depth, (dst, read), clear, to);
        }
        transition(gpu, cmd, &self.color, (dst, read), clear, to);
    }

    /// The fog's inputs for this slot's images: `repeat` for a second record into the same
    /// target (its last use is then the fog's own write), `misuse` as committed.
    fn inputs<'a>(
        &self,
        shadows: &'a FrameShadows,
        serial: FrameSerial,
        repeat: bool,
        misuse: Option<Misuse>,
    ) -> Result<FrameInputs<'a>, Error> {
        let cleared = match misuse {
            // docs/host-integration.md's rule for a transition that ends in NONE.
            Some(Misuse::TransitionEndsInAllCommands) => {
                (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::NONE)
            }
            _ => (vk::PipelineStageFlags2::CLEAR, vk::AccessFlags2::TRANSFER_WRITE),
        };
        let read = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        let depth = match misuse {
            Some(Misuse::DepthOfAnotherSize) => &self.big_depth,
            _ => &self.depth,
        };
        let target = match misuse {
            Some(Misuse::TargetWithoutStorage) => &self.plain_target,
            _ => &self.target,
        };
        let target_last = if repeat {
            (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE)
        } else {
            (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE)
        };
        Ok(FrameInputs {
            light_changes: brume_fog::LightChanges::All,
            depth: depth.host_image("inputs.depth", read, cleared)?,
            color: self.color.host_image("inputs.color", read, cleared)?,
            target: HostTarget {
                image: target.host_image("inputs.target", vk::ImageLayout::GENERAL, target_last)?,
                next_use: (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ),
            },
            sun_atlas: None,
            light_atlas: None,
            shadows,
            serial,
        })
    }

    fn copy_out(&self, gpu: &Gpu, cmd: vk::CommandBuffer) {
        let [w, h] = self.target.extent();
        let region = vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
            )
            .image_extent(vk::Extent3D { width: w, height: h, depth: 1 });
        // SAFETY: recording; the fog's trailing barrier made the target readable by copies.
        unsafe {
            gpu.device.cmd_copy_image_to_buffer(
                cmd,
                self.target.image,
                vk::ImageLayout::GENERAL,
                self.readback,
                &[region],
            )
        };
        let barrier = [vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COPY)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ)];
        // SAFETY: recording.
        unsafe {
            gpu.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&barrier))
        };
    }

    /// Pixel (i, j) of the last copy, RGB.
    fn pixel(&self, gpu: &Gpu, i: u32, j: u32) -> Result<[f32; 3], Error> {
        let offset = (j as u64 * self.target.extent()[0] as u64 + i as u64) * 8;
        // SAFETY: host-coherent memory; the frame that wrote it has finished (fence waited).
        unsafe {
            let p = gpu.device.map_memory(self.readback_memory, offset, 8, vk::MemoryMapFlags::empty())?
                as *const u16;
            let px = [half(*p), half(*p.add(1)), half(*p.add(2))];
            gpu.device.unmap_memory(self.readback_memory);
            Ok(px)
        }
    }
}

/// IEEE half → f32 (NaN stays NaN, infinities stay infinite).
fn half(h: u16) -> f32 {
    half::f16::from_bits(h).to_f32()
}

/// The engine's camera, as matrices: right-handed view, a perspective (reversed-Z infinite,
/// or forward-Z finite) with Vulkan's y down, optionally jittered like TAA does.
fn scene(size: [u32; 2], opts: &Options) -> Result<FogScene, Error> {
    let view = Mat4::look_at_rh(Vec3::new(0.0, 1.5, 0.0), Vec3::new(0.0, 1.5, -10.0), Vec3::Y);
    let (fov, aspect) = (60f32.to_radians(), size[0] as f32 / size[1] as f32);
    let mut proj = if opts.forward_depth {
        Mat4::perspective_rh(fov, aspect, NEAR, 500.0)
    } else {
        Mat4::perspective_infinite_reverse_rh(fov, aspect, NEAR)
    };
    proj.y_axis.y = -proj.y_axis.y;
    // Jitter: a clip-space translation of (2 j / size) per pixel, as TAA applies it.
    let jitter = Mat4::from_translation(Vec3::new(
        2.0 * opts.jitter_px[0] / size[0] as f32,
        2.0 * opts.jitter_px[1] / size[1] as f32,
        0.0,
    ));
    let proj = jitter * proj;
    Ok(FogScene {
        camera: Camera::from_matrices(view, proj)?,
        medium: Medium {
            scattering: Vec3::new(0.02, 0.03, 0.04),
            absorption: Vec3::splat(0.01),
            anisotropy: 0.3,
            ..Default::default()
        },
        sun: Some(Sun {
            direction_to_sun: Vec3::new(0.3, 0.5, -0.8).normalize(),
            illuminance: Vec3::splat(5.0),
            shadows: false,
            dimmed_by_medium: false,
        }),
        settings: FogSettings { resolution: [64, 36, 32], ..Default::default() },
        ..Default::default()
    })
}

/// The composite at pixel (i, j) in closed form: homogeneous medium, undimmed sun, a wall
/// at view depth `WALL` of colour `CLEAR_COLOR`.
fn closed_form(scene: &FogScene, i: u32, j: u32, [w, h]: [u32; 2]) -> [f32; 3] {
    let ray = scene.camera.pixel_ray(i, j, w, h);
    let (sec, dir) = (ray.length(), ray.normalize());
    let m = &scene.medium;
    let sun = scene.sun.as_ref().map(|s| (s.direction_to_sun, s.illuminance)).unwrap_or_default();
    let g = m.anisotropy;
    let cos = sun.0.dot(dir);
    let phase = (1.0 - g * g) / (4.0 * std::f32::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5));
    let t = WALL * sec;
    let st = m.extinction();
    std::array::from_fn(|c| {
        let tr = (-st[c] * t).exp();
        CLEAR_COLOR[c] * tr + sun.1[c] * phase * m.scattering[c] / st[c] * (1.0 - tr)
    })
}

/// Runs the whole example. One run at a time in a process: the validation messages are
/// counted in statics (concurrent calls wait for each other).
pub fn run(opts: &Options) -> Result<Report, Error> {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if let Ok(mut m) = MESSAGES.lock() {
        m.clear();
    }
    ERRORS.store(0, Ordering::Relaxed);
    let gpu = Gpu::new()?;
    let result = drive(&gpu, opts);
    // SAFETY: `drive` waited for all its work and dropped every Brume object.
    unsafe {
        gpu.device.destroy_device(None);
        gpu.debug.destroy_debug_utils_messenger(gpu.messenger, None);
        gpu.instance.destroy_instance(None);
    }
    let mut report = result?;
    report.validation_errors = ERRORS.load(Ordering::Relaxed);
    report.validation_messages = MESSAGES.lock().map(|m| m.clone()).unwrap_or_default();
    Ok(report)
}

fn drive(gpu: &Gpu, opts: &Options) -> Result<Report, Error> {
    let d = &gpu.device;
    // Brume on the engine's device: it creates only its allocator, cache and pool.
    let instance = brume_vk::Instance::from_raw(gpu._entry.clone(), gpu.instance.clone(), true);
    let device = brume_vk::Device::from_raw(brume_vk::ForeignDeviceDesc {
        instance,
        physical: gpu.physical,
        device: d.clone(),
        graphics: (gpu.family, 0),
        compute: None,
    })?;
    let n = opts.frames_in_flight.max(1);
    // SAFETY: valid device; destroyed below.
    let pool = unsafe {
        d.create_command_pool(
            &vk::CommandPoolCreateInfo::default()
                .queue_family_index(gpu.family)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
            None,
        )
    }?;
    // SAFETY: valid pool.
    let cmds = unsafe {
        d.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(n as u32),
        )
    }?;
    let mut fences = Vec::new();
    for _ in 0..n {
        // SAFETY: valid device.
        fences.push(unsafe {
            d.create_fence(&vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED), None)
        }?);
    }
    let result = frames(gpu, &device, opts, &cmds, &fences);
    // SAFETY: every frame has finished (waited in `frames`, or here on failure).
    unsafe {
        let _ = d.wait_for_fences(&fences, true, u64::MAX);
        for f in &fences {
            d.destroy_fence(*f, None);
        }
        d.destroy_command_pool(pool, None);
    }
    let mut report = result?;
    report.blocking_submits = device.blocking_submits();
    report.device = device.name().to_string();
    Ok(report)
}

fn frames(
    gpu: &Gpu,
    device: &std::sync::Arc<brume_vk::Device>,
    opts: &Options,
    cmds: &[vk::CommandBuffer],
    fences: &[vk::Fence],
) -> Result<Report, Error> {
    let d = &gpu.device;
    let n = cmds.len();
    let mut size = opts.sizes[0];
    let mut scene = scene(size, opts)?;
    let undercounted = opts.misuse == Some(Misuse::FramesInFlightUndercounted);
    let mut fog = FogPlugin::new(&FogPluginDesc {
        device,
        settings: &scene.settings,
        scene: Some(&scene),
        output_size: size,
        frames_in_flight: if undercounted { 1 } else { n as u32 },
        sun_atlas: None,
        debug_outputs: false,
    })?;
    let mut slots: Vec<Slot> = (0..n).map(|_| Slot::new(gpu, size)).collect::<Result<_, _>>()?;
    let shadows = FrameShadows::default();
    let total = opts.frames_per_size * 2;
    let mut last = 0;
    let (mut fog_errors, mut scope_errors, mut scopes_in_failed_records) = (Vec::new(), Vec::new(), 0);
    // The newest frame serial whose fence the engine has waited for; after an error the
    // undercounting engine waits for every frame before recording.
    let mut completed = 0u64;
    let mut wait_all = false;
    let mut scopes = CountingScopes::default();
    let run = (|| -> Result<(), Error> {
        for f in 0..total {
            if f == opts.frames_per_size {
                // Resize mid-run: the engine waits for its own frames before freeing its
                // images; the plugin only reallocates what depends on the output size.
                // SAFETY: valid fences.
                unsafe { d.wait_for_fences(fences, true, u64::MAX) }?;
                completed = f as u64;
                size = opts.sizes[1];
                for s in &slots {
                    s.destroy(gpu);
                }
                slots = (0..n).map(|_| Slot::new(gpu, size)).collect::<Result<_, _>>()?;
                scene = self::scene(size, opts)?;
                fog.resize(size)?;
            }
            let k = f as usize % n;
            let (cmd, fence, slot) = (cmds[k], fences[k], &slots[k]);
            let misuse = opts.misuse.filter(|_| f == MISUSE_FRAME);
            // SAFETY: the fences guard this slot's command buffer and images.
            unsafe {
                if wait_all {
                    d.wait_for_fences(fences, true, u64::MAX)?;
                    completed = f as u64;
                } else {
                    d.wait_for_fences(&[fence], true, u64::MAX)?;
                    completed = completed.max((f as u64 + 1).saturating_sub(n as u64));
                }
                d.reset_fences(&[fence])?;
                d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())?;
            }
            // The wall's depth value in the engine's own encoding: d = a + b / z.
            let e = scene.camera.depth_encoding();
            slot.prepare(gpu, cmd, e.a + e.b / WALL, misuse);
            let serial = FrameSerial::new(f as u64 + 1, completed);
            let records = match misuse {
                Some(Misuse::SeventeenRecordsInAFrame) => 17,
                _ => opts.records_per_frame.max(1),
            };
            let mut failed = false;
            for r in 0..records {
                let inputs = slot.inputs(&shadows, serial, r > 0, misuse)?;
                let before = scopes.begun;
                if misuse == Some(Misuse::ProfilerRefuses) && r == 0 {
                    scopes.refuse = Some(before + 3);
                }
                let mut exec = Executor::new(device, cmd, Some(&mut scopes), "graphics");
                let recorded = fog.record(&mut exec, &scene, &inputs);
                scope_errors.extend(exec.take_scope_errors().iter().map(|e| e.to_string()));
                if let Err(e) = recorded {
                    // An engine's reaction: note it, submit what it recorded itself, go on.
                    fog_errors.push(e.to_string());
                    scopes_in_failed_records += scopes.begun - before;
                    wait_all |= undercounted;
                    failed = true;
                }
            }
            if !failed {
                slot.copy_out(gpu, cmd);
                last = k;
            }
            let infos = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            // SAFETY: recorded above; the fence is signalled when it finishes.
            unsafe {
                d.end_command_buffer(cmd)?;
                d.queue_submit2(
                    gpu.queue,
                    &[vk::SubmitInfo2::default().command_buffer_infos(&infos)],
                    fence,
                )?;
            }
        }
        // SAFETY: valid fences.
        unsafe { d.wait_for_fences(fences, true, u64::MAX) }?;
        Ok(())
    })();
    let check = run.and_then(|_| {
        let (i, j) = (size[0] / 2, size[1] / 2);
        let centre = slots[last].pixel(gpu, i, j)?;
        let expected = closed_form(&scene, i, j, size);
        let relative_error =
            (0..3).map(|c| (centre[c] - expected[c]).abs() / expected[c]).fold(0.0, f32::max);
        Ok((centre, expected, relative_error))
    });
    // SAFETY: nothing is in flight any more (or the device is lost).
    unsafe {
        let _ = d.device_wait_idle();
    }
    drop(fog);
    for s in &slots {
        s.destroy(gpu);
    }
    let (centre, expected, relative_error) = check?;
    Ok(Report {
        device: String::new(),
        frames: total,
        validation_errors: 0,
        validation_messages: Vec::new(),
        blocking_submits: 0,
        centre,
        expected,
        relative_error,
        fog_errors,
        scopes_in_failed_records,
        scope_errors,
    })
}
