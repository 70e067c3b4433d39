//! The fog's pass in Bevy's `Core3d` schedule, after the main opaque pass and before
//! transparents: the view's colour and depth are handed to wgpu's tracker in the states
//! the fog uses them in, then the fog is recorded into a raw command buffer of its own
//! (wgpu forbids raw commands in an encoder it also encodes into) that Bevy submits in
//! order with its own. The rules it follows are in docs/bevy.md ("Synchronisation").
use crate::device;
use crate::extract::FogExtract;
use crate::frames::FrameClock;
use crate::light_shadows::{BevyFace, LightAtlas};
use crate::shadows::{self, BevyCascade, SunAtlas};
use bevy::pbr::{ExtractedDirectionalLight, LightEntity, PointAndSpotLightViewEntities, ShadowView};
use bevy::pbr::{ViewLightEntities, ViewShadowBindings};
use bevy::prelude::*;
use bevy::render::render_resource::TextureFormat;
use bevy::render::renderer::raw_vulkan_init::AdditionalVulkanFeatures;
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::sync_world::MainEntity;
use bevy::render::view::{ExtractedView, ViewDepthTexture, ViewTarget};
use brume_fog::{vk, Executor, FogPlugin, FogPluginDesc, FrameInputs, FrameShadows, HostImage, HostTarget};
use brume_fog::{Camera, LightChanges};
use std::sync::{Arc, Mutex};
use wgpu::hal::api::Vulkan;
use wgpu::{TextureTransition, TextureUses};

/// Frames the fog may record ahead of the GPU.
const FRAMES_IN_FLIGHT: u32 = 3;

/// The fog's renderer in the render world: made on the first frame that needs it.
#[derive(Resource, Default)]
pub struct FogRenderer {
    live: Mutex<Option<Live>>,
    /// Why the fog is off, once it failed to start (logged once).
    failed: Option<String>,
    /// Frames the fog was recorded into.
    pub frames: u64,
    /// The last error `record` returned, if any.
    pub last_error: Option<String>,
    /// Shadow-map faces of point and spot lights the last frame took from Bevy.
    pub light_shadow_faces: usize,
}

impl FogRenderer {
    /// Why the fog is off, once it failed to start (it then stays off for the app's life).
    pub fn off_reason(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    /// Pipelines Brume created on Bevy's device so far (0 before the first fog frame).
    pub fn pipelines_created(&self) -> u64 {
        let live = self.live.lock().unwrap_or_else(|p| p.into_inner());
        live.as_ref().map(|l| l.device.pipelines_created()).unwrap_or(0)
    }
}

/// Fields drop in order: the fog (which waits for nothing itself) after the clock waited
/// for the GPU, the device wrapper last.
struct Live {
    clock: FrameClock,
    fog: FogPlugin,
    profiler: brume_profiler::GpuProfiler,
    lights: LightAtlas,
    /// Profiler frames recorded and not read yet: (fog serial, profiler frame).
    pending: Vec<(u64, u64)>,
    /// The sun atlas, when the sun casts Bevy's shadows.
    atlas: Option<SunAtlas>,
    resolution: [u32; 3],
    size: [u32; 2],
    device: Arc<brume_vk::Device>,
    /// Keeps wgpu's device (and so the VkDevice) alive while Brume's objects exist.
    _wgpu: wgpu::Device,
}

impl Drop for Live {
    fn drop(&mut self) {
        self.clock.wait_all();
    }
}

fn vk_format(f: TextureFormat) -> Option<vk::Format> {
    Some(match f {
        TextureFormat::Rgba16Float => vk::Format::R16G16B16A16_SFLOAT,
        TextureFormat::Rgba32Float => vk::Format::R32G32B32A32_SFLOAT,
        TextureFormat::Depth32Float => vk::Format::D32_SFLOAT,
        _ => return None,
    })
}

fn vk_usage(u: wgpu::TextureUsages) -> vk::ImageUsageFlags {
    let mut f = vk::ImageUsageFlags::empty();
    for (w, v) in [
        (wgpu::TextureUsages::COPY_SRC, vk::ImageUsageFlags::TRANSFER_SRC),
        (wgpu::TextureUsages::COPY_DST, vk::ImageUsageFlags::TRANSFER_DST),
        (wgpu::TextureUsages::TEXTURE_BINDING, vk::ImageUsageFlags::SAMPLED),
        (wgpu::TextureUsages::STORAGE_BINDING, vk::ImageUsageFlags::STORAGE),
    ] {
        if u.contains(w) {
            f |= v;
        }
    }
    f
}

/// A wgpu texture and view as the fog's [`HostImage`], in the layout wgpu-hal gives the
/// state it was transitioned to.
fn host_image(
    name: &str,
    texture: &wgpu::Texture,
    view: &wgpu::TextureView,
    layout: vk::ImageLayout,
    last_use: (vk::PipelineStageFlags2, vk::AccessFlags2),
) -> Result<HostImage, String> {
    let format = vk_format(texture.format())
        .ok_or_else(|| format!("{name}: format {:?} is not one the fog binds", texture.format()))?;
    if texture.sample_count() != 1 {
        return Err(format!(
            "{name}: has {} samples; put Msaa::Off on the fog camera",
            texture.sample_count()
        ));
    }
    // SAFETY: the handle is only copied; the view outlives this frame's submit (wgpu
    // tracks it through the transition recorded on Bevy's encoder).
    let raw = unsafe { view.as_hal::<Vulkan>().map(|v| v.raw_handle()) }
        .ok_or_else(|| format!("{name}: not a Vulkan view"))?;
    Ok(HostImage {
        view: raw,
        extent: [texture.width(), texture.height()],
        format,
        usage: vk_usage(texture.usage()),
        layout,
        last_use,
    })
}

fn start(
    render_device: &RenderDevice,
    features: Option<&AdditionalVulkanFeatures>,
    scene: &brume_fog::FogScene,
    size: [u32; 2],
    atlas_key: Option<(u32, u32)>,
) -> Result<Live, String> {
    if !device::has_features(features) {
        return Err("Bevy's device lacks synchronization2 / hostQueryReset: add BrumeFogPlugin before \
                    DefaultPlugins (it asks for them when the device is created)"
            .into());
    }
    let device = device::wrap(render_device)?;
    let clock = FrameClock::new(device.raw()).map_err(|e| format!("timeline semaphore: {e}"))?;
    let atlas = atlas_key
        .map(|(side, tiles)| SunAtlas::new(&device, side, tiles, FRAMES_IN_FLIGHT))
        .transpose()
        .map_err(|e| format!("sun atlas: {e}"))?;
    let fog = FogPlugin::new(&FogPluginDesc {
        device: &device,
        settings: &scene.settings,
        scene: Some(scene),
        output_size: size,
        frames_in_flight: FRAMES_IN_FLIGHT,
        sun_atlas: atlas.as_ref().map(|a| a.desc),
        debug_outputs: false,
    })
    .map_err(|e| e.to_string())?;
    let profiler = brume_profiler::GpuProfiler::new(&device, 64, FRAMES_IN_FLIGHT as usize)
        .map_err(|e| format!("profiler: {e}"))?;
    let lights = LightAtlas::new(&device, FRAMES_IN_FLIGHT).map_err(|e| format!("light atlas: {e}"))?;
    Ok(Live {
        clock,
        fog,
        profiler,
        lights,
        pending: Vec::new(),
        atlas,
        resolution: scene.settings.resolution,
        size,
        device,
        _wgpu: render_device.wgpu_device().clone(),
    })
}

/// The fog for the view that has it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fog_pass(
    view: ViewQuery<(
        &ExtractedView,
        &ViewTarget,
        &ViewDepthTexture,
        Option<&ViewShadowBindings>,
        Option<&ViewLightEntities>,
    )>,
    suns: Query<(Entity, &MainEntity, &ExtractedDirectionalLight)>,
    cascade_views: Query<&LightEntity>,
    light_face_lists: Query<(&MainEntity, &PointAndSpotLightViewEntities)>,
    face_views: Query<(&ShadowView, &ExtractedView, &LightEntity)>,
    mut extract: ResMut<FogExtract>,
    mut renderer: ResMut<FogRenderer>,
    timings: Res<crate::timings::FogTimings>,
    queue: Res<RenderQueue>,
    features: Option<Res<AdditionalVulkanFeatures>>,
    mut ctx: RenderContext,
) {
    if extract.view != Some(view.entity()) || renderer.failed.is_some() {
        return;
    }
    let view_entity = view.entity();
    let (extracted, target, depth, shadow_bindings, light_views) = view.into_inner();
    // The sun's cascades in Bevy's array: the layers of its cascade views, in order.
    let bevy_sun = (|| {
        let sun_main = extract.sun_entity?;
        let (sun, _, light) = suns.iter().find(|(_, m, l)| m.id() == sun_main && l.shadow_maps_enabled)?;
        let list = light.cascades.get(&view_entity)?;
        let bindings = shadow_bindings?;
        let base = light_views?.lights.iter().position(|e| {
            matches!(cascade_views.get(*e), Ok(LightEntity::Directional { light_entity, cascade_index: 0 }) if *light_entity == sun)
        })?;
        let bounds = &light.cascade_shadow_config.bounds;
        let cascades: Vec<BevyCascade> = list
            .iter()
            .zip(bounds)
            .take(4)
            .map(|(c, far)| BevyCascade { clip_from_world: c.clip_from_world, far: *far })
            .collect();
        (!cascades.is_empty()).then_some((bindings, base as u32, cascades))
    })();
    let atlas_key =
        bevy_sun.as_ref().map(|(b, _, c)| (b.directional_light_depth_texture.width(), c.len() as u32));
    let size = [extracted.viewport.z, extracted.viewport.w];
    // The camera: Bevy's matrices, in Vulkan's clip space.
    let camera = Camera::from_matrices(
        crate::convert::mat4(extracted.world_from_view.to_matrix().inverse()),
        crate::convert::vulkan_projection(extracted.clip_from_view),
    );
    let camera = match camera {
        Ok(c) => c,
        Err(e) => {
            warn_once!("brume-bevy: the fog camera: {e}");
            return;
        }
    };
    {
        let fog = extract.fog.clone();
        let exposure = extract.exposure();
        let p = extract.gathered.scene_mut_except_lights();
        *p.camera = camera;
        *p.settings = fog.settings;
        *p.medium = fog.medium;
        *p.ambient = fog.ambient * exposure;
    }
    let renderer = &mut *renderer;
    let mut live = renderer.live.lock().unwrap_or_else(|p| p.into_inner());
    if live.as_ref().is_some_and(|l| {
        l.resolution != extract.gathered.scene().settings.resolution
            || l.atlas.as_ref().map(SunAtlas::key) != atlas_key
    }) {
        *live = None;
    }
    if live.is_none() {
        match start(ctx.render_device(), features.as_deref(), extract.gathered.scene(), size, atlas_key) {
            Ok(l) => *live = Some(l),
            Err(e) => {
                error!("brume-bevy: the fog is off: {e}");
                renderer.failed = Some(e);
                return;
            }
        }
    }
    let Some(live) = live.as_mut() else { return };
    if live.size != size {
        if let Err(e) = live.fog.resize(size) {
            warn_once!("brume-bevy: resize to {size:?}: {e}");
            return;
        }
        live.size = size;
    }
    let Some(serial) = live.clock.next(FRAMES_IN_FLIGHT as u64) else {
        warn_once!("brume-bevy: the GPU is more than {FRAMES_IN_FLIGHT} frames behind; fog skipped");
        return;
    };
    // The profiler's finished frames (their pools are reused after FRAMES_IN_FLIGHT).
    let done = serial.completed;
    let (ready, later): (Vec<_>, Vec<_>) = live.pending.drain(..).partition(|(s, _)| *s <= done);
    live.pending = later;
    for (_, f) in ready {
        match live.profiler.resolve(f) {
            Ok(scopes) => timings.set(scopes.into_iter().map(|t| (t.name, t.gpu_ms)).collect()),
            Err(e) => warn_once!("brume-bevy: profiler: {e}"),
        }
    }
    // wgpu's tracker puts colour in STORAGE_READ_WRITE (GENERAL) and depth in RESOURCE
    // (DEPTH_STENCIL_READ_ONLY_OPTIMAL), with the barriers from the opaque pass.
    let color_tex: &wgpu::Texture = target.main_texture();
    let depth_tex: &wgpu::Texture = &depth.texture;
    let mut transitions = vec![
        TextureTransition { texture: color_tex, selector: None, state: TextureUses::STORAGE_READ_WRITE },
        TextureTransition { texture: depth_tex, selector: None, state: TextureUses::RESOURCE },
    ];
    // Shadowed point and spot lights: their faces, in the fog's order (+x −x +y −y +z −z;
    // Bevy's layers are +X −X +Y −Y −Z +Z), and each light's first face.
    let (faces, first_face) = light_faces(&extract, shadow_bindings, &light_face_lists, &face_views);
    renderer.light_shadow_faces = faces.len();
    if let Some(b) = shadow_bindings.filter(|_| bevy_sun.is_some() || !faces.is_empty()) {
        for t in [&b.directional_light_depth_texture, &b.point_light_depth_texture] {
            let t: &wgpu::Texture = t;
            transitions.push(TextureTransition { texture: t, selector: None, state: TextureUses::RESOURCE });
        }
    }
    ctx.command_encoder().transition_resources(std::iter::empty(), transitions.into_iter());
    let shader_rw = (
        vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::FRAGMENT_SHADER,
        vk::AccessFlags2::SHADER_READ | vk::AccessFlags2::SHADER_WRITE,
    );
    let inputs = (|| -> Result<(HostImage, HostImage), String> {
        let color =
            host_image("colour", color_tex, target.main_texture_view(), vk::ImageLayout::GENERAL, shader_rw)?;
        let depth = host_image(
            "depth",
            depth_tex,
            depth.view(),
            vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL,
            (vk::PipelineStageFlags2::FRAGMENT_SHADER, vk::AccessFlags2::SHADER_READ),
        )?;
        Ok((color, depth))
    })();
    let (color, depth_image) = match inputs {
        Ok(i) => i,
        Err(e) => {
            warn_once!("brume-bevy: {e}");
            return;
        }
    };
    if !faces.is_empty()
        && live.lights.must_grow(faces.len(), faces.iter().map(|f| f.size).max().unwrap_or(1))
    {
        // The old atlas goes: the frames that read it must be done.
        live.clock.wait_all();
    }
    let mut shadows = FrameShadows {
        cascades: bevy_sun.as_ref().map(|(_, _, c)| shadows::cascades(c)).unwrap_or_default(),
        ..Default::default()
    };
    // SAFETY: only the handle is copied; wgpu keeps the view alive (transitioned above).
    let sun_view = bevy_sun.as_ref().and_then(|(b, base, _)| unsafe {
        b.directional_light_depth_texture_view.as_hal::<Vulkan>().map(|v| (v.raw_handle(), *base))
    });
    let (scene, ranges) = extract.gathered.frame();
    // From here on the frame is recorded (or its record fails): its profiler frame opens
    // and is always ended below.
    if let Err(e) = live.profiler.begin_frame() {
        warn_once!("brume-bevy: profiler: {e}");
    }
    let mut encoder = ctx.render_device().wgpu_device().create_command_encoder(&Default::default());
    // SAFETY: the raw command buffer is recording; the fog leaves colour and depth in the
    // layouts declared above, and wgpu keeps both alive until this frame's submit is done.
    let recorded = unsafe {
        encoder.as_hal_mut::<Vulkan, _, _>(|e| {
            let e = e.ok_or_else(|| "not a Vulkan encoder".to_string())?;
            let cmd = e.raw_handle();
            let mut light_atlas = None;
            if !faces.is_empty() {
                let (atlas, list) =
                    live.lights.record(cmd, &faces, serial.frame).map_err(|e| e.to_string())?;
                light_atlas = Some(atlas);
                shadows.lights = brume_fog::LightShadows { faces: list, first_face: first_face.clone() };
            }
            let mut sun_atlas = None;
            if let (Some(atlas), Some((view, base))) = (live.atlas.as_mut(), sun_view) {
                sun_atlas = Some(
                    atlas.record(&live.device, cmd, view, base, serial.frame).map_err(|e| e.to_string())?,
                );
            }
            let frame = FrameInputs {
                depth: depth_image,
                color,
                target: HostTarget { image: color, next_use: shader_rw },
                sun_atlas,
                light_atlas,
                shadows: &shadows,
                light_changes: LightChanges::Ranges(ranges),
                serial,
            };
            let mut exec = Executor::new(&live.device, cmd, Some(&mut live.profiler), "graphics");
            live.fog.record(&mut exec, scene, &frame).map_err(|e| e.to_string())
        })
    };
    ctx.add_command_buffer(encoder.finish());
    live.clock.signal_on_submit(&queue, serial.frame);
    match live.profiler.end_frame() {
        Ok(f) => live.pending.push((serial.frame, f)),
        Err(e) => warn_once!("brume-bevy: profiler: {e}"),
    }
    match recorded {
        Ok(()) => {
            extract.gathered.mark_uploaded();
            renderer.frames += 1;
            renderer.last_error = None;
        }
        Err(e) => {
            warn!("brume-bevy: the fog's record failed (frame left without fog): {e}");
            renderer.last_error = Some(e);
        }
    }
}

/// The faces of every gathered light that asked for shadows and that Bevy rendered this
/// frame, with each light slot's first face (`None`: unshadowed this frame).
fn light_faces(
    extract: &FogExtract,
    bindings: Option<&ViewShadowBindings>,
    light_views: &Query<(&MainEntity, &PointAndSpotLightViewEntities)>,
    face_views: &Query<(&ShadowView, &ExtractedView, &LightEntity)>,
) -> (Vec<BevyFace>, Vec<Option<u32>>) {
    let scene = extract.gathered.scene();
    let mut faces = Vec::new();
    let mut first = vec![None; scene.lights.len()];
    let Some(b) = bindings else { return (faces, first) };
    let point_size = b.point_light_depth_texture.width();
    let spot_size = b.directional_light_depth_texture.width();
    for (slot, light) in scene.lights.iter().enumerate() {
        if !light.shadows {
            continue;
        }
        let Some(owner) = extract.gathered.owner(slot as u32) else { continue };
        let Some((_, views)) = light_views.iter().find(|(m, _)| m.id() == owner) else { continue };
        let point = matches!(light.kind, brume_fog::LightKind::Point);
        let mut found: Vec<(usize, BevyFace)> = Vec::new();
        for v in views.iter() {
            let Ok((shadow, view, which)) = face_views.get(*v) else { continue };
            let (index, size) = match which {
                LightEntity::Point { face_index, .. } => (*face_index, point_size),
                LightEntity::Spot { .. } => (0, spot_size),
                LightEntity::Directional { .. } => continue,
            };
            let tv: &wgpu::TextureView = &shadow.depth_attachment.view;
            // SAFETY: the handle is only copied; Bevy's shadow pass uses the view this frame.
            let Some(raw) = (unsafe { tv.as_hal::<Vulkan>().map(|v| v.raw_handle()) }) else { continue };
            found.push((
                index,
                BevyFace {
                    view: raw,
                    size,
                    view_from_world: view.world_from_view.to_matrix().inverse(),
                    clip_from_view: view.clip_from_view,
                },
            ));
        }
        let order: &[usize] = if point { &[0, 1, 2, 3, 5, 4] } else { &[0] };
        if found.len() != order.len() {
            continue;
        }
        first[slot] = Some(faces.len() as u32);
        for want in order {
            if let Some(i) = found.iter().position(|(k, _)| k == want) {
                faces.push(found.swap_remove(i).1);
            }
        }
    }
    (faces, first)
}
