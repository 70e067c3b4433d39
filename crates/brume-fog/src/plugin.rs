//! The fog plugin: its resources, pipelines and the frame it records.
use crate::{
    Executor, FogConstants, FogError, FogScene, FogSettings, FrameShadows, GpuLight, Result, ShadowCascades,
    SunShadowFilter, MAX_LIGHT_SHADOW_FACES,
};
use brume_vk::{
    barrier, vk, Binding, BindingKind as K, Buffer, BufferDesc, ComputePipeline, ComputePipelineDesc,
    DescriptorSet, Device, Image, ImageDesc, MemoryLocation, Resource, Sampler, SamplerDesc,
};
use std::sync::Arc;

/// Most atmosphere-flagged local lights per frame (the light buffer is written with
/// vkCmdUpdateBuffer, which takes at most 64 KiB).
pub const MAX_LIGHTS: usize = 1024;

/// What the plugin reads from the host.
#[derive(Clone, Debug)]
pub struct HostInputs {
    /// The host's depth (reversed-Z, infinite far: d = near / view depth), sampled.
    pub depth_view: vk::ImageView,
    /// Layout the depth is in while the fog reads it.
    pub depth_layout: vk::ImageLayout,
    /// The host's shaded surfaces (linear radiance), sampled.
    pub color_view: vk::ImageView,
    /// Layout of the colour while the fog reads it.
    pub color_layout: vk::ImageLayout,
    /// The sun cascades' depth atlas (cascades side by side), its size in texels and layout.
    pub shadow_atlas: Option<(vk::ImageView, [u32; 2], vk::ImageLayout)>,
    /// How many square cascade tiles the atlas holds side by side (1..=4).
    pub shadow_tiles: u32,
    /// The local lights' shadow atlas (D32, reversed-Z tiles), its size and layout.
    pub light_shadow_atlas: Option<(vk::ImageView, [u32; 2], vk::ImageLayout)>,
}

/// How to create a [`FogPlugin`].
pub struct FogPluginDesc<'a> {
    /// The host's device.
    pub device: &'a Arc<Device>,
    /// Volume settings (the resolution is fixed for the plugin's lifetime).
    pub settings: &'a FogSettings,
    /// Output size in pixels.
    pub output_size: [u32; 2],
}

const DOWNSAMPLE: &[Binding] =
    &[Binding::new(0, K::UniformBuffer), Binding::new(1, K::SampledImage), Binding::new(2, K::StorageImage)];
const BLUR: &[Binding] = DOWNSAMPLE;
const INJECT: &[Binding] = &[
    Binding::new(0, K::UniformBuffer),
    Binding::new(1, K::StorageBuffer),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::Sampler),
    Binding::new(4, K::StorageImage),
    Binding::new(5, K::StorageImage),
    Binding::new(6, K::StorageBuffer),
    Binding::new(7, K::SampledImage),
    Binding::new(8, K::SampledImage),
];
const SCATTER: &[Binding] = &[
    Binding::new(0, K::UniformBuffer),
    Binding::new(1, K::SampledImage),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::StorageImage),
    Binding::new(4, K::StorageImage),
];
const APPLY: &[Binding] = &[
    Binding::new(0, K::UniformBuffer),
    Binding::new(1, K::SampledImage),
    Binding::new(2, K::SampledImage),
    Binding::new(3, K::Sampler),
    Binding::new(4, K::SampledImage),
    Binding::new(5, K::SampledImage),
    Binding::new(6, K::StorageImage),
    Binding::new(7, K::StorageImage),
    Binding::new(8, K::StorageImage),
];

fn pipeline(
    device: &Arc<Device>,
    shader: &'static str,
    bindings: &[Binding],
    push: u32,
) -> Result<ComputePipeline> {
    let spirv = brume_shaders::spirv(shader).ok_or(FogError::MissingShader(shader))?;
    Ok(ComputePipeline::new(
        device,
        &ComputePipelineDesc {
            name: shader,
            spirv: &spirv,
            bindings,
            push_constant_bytes: push,
            specialization: &[],
        },
    )?)
}

struct Pipelines {
    downsample: ComputePipeline,
    blur: ComputePipeline,
    inject: ComputePipeline,
    scatter: ComputePipeline,
    apply: ComputePipeline,
}

struct Volumes {
    source: Image,
    extinction: Image,
    q: Image,
    tau: Image,
}

struct Outputs {
    final_color: Image,
    inscatter: Image,
    transmittance: Image,
}

struct Shadow {
    esm_a: Image,
    /// Kept alive: the horizontal blur writes it and the vertical blur reads it.
    _esm_b: Image,
    downsample: DescriptorSet,
    blur_x: DescriptorSet,
    blur_y: DescriptorSet,
    tile_width: u32,
    tiles: u32,
}

struct Sets {
    inject: DescriptorSet,
    scatter: DescriptorSet,
    apply: DescriptorSet,
    shadow: Option<Shadow>,
}

/// The fog plugin. Create it from the host's device, give it the host's views with
/// [`FogPlugin::set_host_inputs`], then call [`FogPlugin::record`] every frame.
pub struct FogPlugin {
    device: Arc<Device>,
    settings: FogSettings,
    output_size: [u32; 2],
    pipelines: Pipelines,
    constants: Buffer,
    lights: Buffer,
    light_faces: Buffer,
    light_atlas_size: [u32; 2],
    sampler: Sampler,
    volumes: Volumes,
    outputs: Outputs,
    /// 1×1 stand-in for the ESM atlas when the host has no sun shadows.
    no_shadow: Image,
    sets: Option<Sets>,
}

fn storage_image(device: &Arc<Device>, name: &str, extent: [u32; 3], format: vk::Format) -> Result<Image> {
    let usage =
        vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
    Ok(Image::new(device, &ImageDesc { name, extent, format, usage })?)
}

fn to_general(device: &Arc<Device>, images: &[&Image]) -> Result<()> {
    device.submit_and_wait(|cmd| {
        for image in images {
            barrier::image(
                device,
                cmd,
                image,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
                (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE),
                (
                    vk::PipelineStageFlags2::ALL_COMMANDS,
                    vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE,
                ),
            );
        }
        Ok(())
    })?;
    Ok(())
}

impl FogPlugin {
    /// Creates pipelines and volumes.
    pub fn new(desc: &FogPluginDesc) -> Result<FogPlugin> {
        desc.settings.validate()?;
        crate::check_output_size(desc.output_size)?;
        let [w, h] = desc.output_size;
        let device = desc.device;
        let pipelines = Pipelines {
            downsample: pipeline(device, "fog_shadow_downsample.cs", DOWNSAMPLE, 0)?,
            blur: pipeline(device, "fog_shadow_blur.cs", BLUR, 16)?,
            inject: pipeline(device, "fog_inject.cs", INJECT, 0)?,
            scatter: pipeline(device, "fog_scatter.cs", SCATTER, 0)?,
            apply: pipeline(device, "fog_apply.cs", APPLY, 0)?,
        };
        let constants = FogConstants::create_buffer(device, "fog constants")?;
        let lights = Buffer::new(
            device,
            &BufferDesc {
                name: "fog lights",
                size: (MAX_LIGHTS * std::mem::size_of::<GpuLight>()) as u64,
                usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuOnly,
            },
        )?;
        let light_faces = Buffer::new(
            device,
            &BufferDesc {
                name: "fog light shadow faces",
                size: (MAX_LIGHT_SHADOW_FACES * 80) as u64,
                usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuOnly,
            },
        )?;
        let sampler = Sampler::new(
            device,
            &SamplerDesc {
                name: "fog linear clamp",
                linear: true,
                address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            },
        )?;
        let r = desc.settings.resolution;
        let f32x4 = vk::Format::R32G32B32A32_SFLOAT;
        let volumes = Volumes {
            source: storage_image(device, "fog source J", r, f32x4)?,
            extinction: storage_image(device, "fog extinction", r, f32x4)?,
            q: storage_image(device, "fog scatter q", r, f32x4)?,
            tau: storage_image(device, "fog scatter tau", r, f32x4)?,
        };
        let outputs = Outputs {
            final_color: storage_image(device, "fog final", [w, h, 1], f32x4)?,
            inscatter: storage_image(device, "fog inscatter", [w, h, 1], f32x4)?,
            transmittance: storage_image(device, "fog transmittance", [w, h, 1], f32x4)?,
        };
        let no_shadow = storage_image(device, "fog no-shadow ESM", [1, 1, 1], vk::Format::R32_SFLOAT)?;
        to_general(
            device,
            &[
                &volumes.source,
                &volumes.extinction,
                &volumes.q,
                &volumes.tau,
                &outputs.final_color,
                &outputs.inscatter,
                &outputs.transmittance,
                &no_shadow,
            ],
        )?;
        Ok(FogPlugin {
            device: device.clone(),
            settings: desc.settings.clone(),
            output_size: desc.output_size,
            pipelines,
            constants,
            lights,
            light_faces,
            light_atlas_size: [0, 0],
            sampler,
            volumes,
            outputs,
            no_shadow,
            sets: None,
        })
    }

    /// Binds the host's views. Call before the first [`FogPlugin::record`] and whenever
    /// they change; the GPU must not be using the previous ones.
    pub fn set_host_inputs(&mut self, inputs: &HostInputs) -> Result<()> {
        let d = &self.device;
        let general = vk::ImageLayout::GENERAL;
        let shadow = match inputs.shadow_atlas {
            Some((view, [aw, ah], layout)) => {
                let tiles = inputs.shadow_tiles;
                // Even tile sizes: a 2x2 downsample block must never straddle two cascades.
                if !(1..=4).contains(&tiles)
                    || aw < 2 * tiles
                    || ah < 2
                    || !aw.is_multiple_of(tiles)
                    || !(aw / tiles).is_multiple_of(2)
                    || !ah.is_multiple_of(2)
                {
                    return Err(FogError::invalid(
                        "host.shadow_atlas",
                        format!("{aw}x{ah} does not hold {tiles} tiles of even size (1 to 4 tiles)"),
                    ));
                }
                let extent = [aw / 2, ah / 2, 1];
                let esm_a = storage_image(d, "fog ESM atlas", extent, vk::Format::R32_SFLOAT)?;
                let esm_b = storage_image(d, "fog ESM blur temp", extent, vk::Format::R32_SFLOAT)?;
                to_general(d, &[&esm_a, &esm_b])?;
                let c = Resource::Buffer(&self.constants);
                let downsample = self.pipelines.downsample.descriptor_set(&[
                    (0, c),
                    (1, Resource::View(view, layout)),
                    (2, Resource::Image(&esm_a, general)),
                ])?;
                let blur_x = self.pipelines.blur.descriptor_set(&[
                    (0, Resource::Buffer(&self.constants)),
                    (1, Resource::Image(&esm_a, general)),
                    (2, Resource::Image(&esm_b, general)),
                ])?;
                let blur_y = self.pipelines.blur.descriptor_set(&[
                    (0, Resource::Buffer(&self.constants)),
                    (1, Resource::Image(&esm_b, general)),
                    (2, Resource::Image(&esm_a, general)),
                ])?;
                Some(Shadow {
                    esm_a,
                    _esm_b: esm_b,
                    downsample,
                    blur_x,
                    blur_y,
                    tile_width: extent[0] / tiles,
                    tiles,
                })
            }
            _ => None,
        };
        let esm = shadow.as_ref().map(|s| &s.esm_a).unwrap_or(&self.no_shadow);
        let v = &self.volumes;
        let o = &self.outputs;
        let stand_in = Resource::Image(&self.no_shadow, general);
        let sun_raw =
            inputs.shadow_atlas.map(|(view, _, layout)| Resource::View(view, layout)).unwrap_or(stand_in);
        let light_atlas = inputs
            .light_shadow_atlas
            .map(|(view, _, layout)| Resource::View(view, layout))
            .unwrap_or(stand_in);
        let inject = self.pipelines.inject.descriptor_set(&[
            (0, Resource::Buffer(&self.constants)),
            (1, Resource::Buffer(&self.lights)),
            (2, Resource::Image(esm, general)),
            (3, Resource::Sampler(&self.sampler)),
            (4, Resource::Image(&v.source, general)),
            (5, Resource::Image(&v.extinction, general)),
            (6, Resource::Buffer(&self.light_faces)),
            (7, light_atlas),
            (8, sun_raw),
        ])?;
        let scatter = self.pipelines.scatter.descriptor_set(&[
            (0, Resource::Buffer(&self.constants)),
            (1, Resource::Image(&v.source, general)),
            (2, Resource::Image(&v.extinction, general)),
            (3, Resource::Image(&v.q, general)),
            (4, Resource::Image(&v.tau, general)),
        ])?;
        let apply = self.pipelines.apply.descriptor_set(&[
            (0, Resource::Buffer(&self.constants)),
            (1, Resource::Image(&v.q, general)),
            (2, Resource::Image(&v.tau, general)),
            (3, Resource::Sampler(&self.sampler)),
            (4, Resource::View(inputs.depth_view, inputs.depth_layout)),
            (5, Resource::View(inputs.color_view, inputs.color_layout)),
            (6, Resource::Image(&o.final_color, general)),
            (7, Resource::Image(&o.inscatter, general)),
            (8, Resource::Image(&o.transmittance, general)),
        ])?;
        self.light_atlas_size = inputs.light_shadow_atlas.map(|(_, size, _)| size).unwrap_or([0, 0]);
        self.sets = Some(Sets { inject, scatter, apply, shadow });
        Ok(())
    }

    /// Records the fog for `scene` into the executor's command buffer: constants, shadow
    /// downsample + blur (when the sun casts shadows through the ESM filter), density +
    /// lighting, scatter, apply. The host's depth, colour and shadow maps must be written
    /// and made visible to compute and fragment reads before this.
    pub fn record(&mut self, exec: &mut Executor, scene: &FogScene, shadows: &FrameShadows) -> Result<()> {
        scene.validate()?;
        if scene.settings.resolution != self.settings.resolution {
            return Err(FogError::invalid(
                "settings.resolution",
                "differs from the plugin's; create a new plugin",
            ));
        }
        let sets = self
            .sets
            .as_ref()
            .ok_or_else(|| FogError::invalid("host inputs", "set_host_inputs was not called"))?;
        self.check_light_shadows(scene, shadows)?;
        let lights = GpuLight::gather(scene, &shadows.lights);
        if lights.len() > MAX_LIGHTS {
            return Err(FogError::invalid(
                "lights",
                format!("{} atmosphere lights, at most {MAX_LIGHTS}", lights.len()),
            ));
        }
        let cascades = &shadows.cascades;
        // A shadow-casting sun over a scene with nothing to cast shadows has no cascades:
        // it is simply unshadowed.
        let use_shadows = sets.shadow.is_some()
            && !cascades.cascades.is_empty()
            && scene.sun.as_ref().map(|s| s.shadows).unwrap_or(false);
        if let (true, Some(s)) = (use_shadows, sets.shadow.as_ref()) {
            if cascades.cascades.len() as u32 != s.tiles {
                return Err(FogError::invalid(
                    "cascades",
                    format!("{} cascades for an atlas of {} tiles", cascades.cascades.len(), s.tiles),
                ));
            }
        }
        let use_esm = use_shadows && scene.settings.sun_shadow_filter == SunShadowFilter::Esm;
        let no_cascades = ShadowCascades::default();
        let esm_size = sets.shadow.as_ref().map(|s| s.esm_a.extent()).map(|e| [e[0], e[1]]).unwrap_or([1, 1]);
        let constants = FogConstants::new(
            scene,
            self.output_size,
            if use_shadows { cascades } else { &no_cascades },
            esm_size,
            lights.len() as u32,
        );
        let faces: Vec<u8> = shadows
            .lights
            .faces
            .iter()
            .flat_map(|f| f.packed())
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let device = self.device.clone();
        let (cbuf, lbuf, fbuf) = (self.constants.raw(), self.lights.raw(), self.light_faces.raw());
        exec.scoped("fog_constants", |cmd| {
            // SAFETY: recording; sizes are multiples of 4 and below 64 KiB. Writing in the
            // command stream orders the update after the previous frame's reads.
            unsafe {
                device.raw().cmd_update_buffer(cmd, cbuf, 0, &constants.bytes());
                if !lights.is_empty() {
                    device.raw().cmd_update_buffer(cmd, lbuf, 0, &GpuLight::bytes(&lights));
                }
                if !faces.is_empty() {
                    device.raw().cmd_update_buffer(cmd, fbuf, 0, &faces);
                }
            }
            barrier::memory(
                &device,
                cmd,
                (
                    vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::CLEAR,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                (
                    vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::UNIFORM_READ | vk::AccessFlags2::SHADER_STORAGE_READ,
                ),
            );
            Ok(())
        })?;
        let groups = |n: u32, g: u32| n.div_ceil(g);
        if let (true, Some(s)) = (use_esm, sets.shadow.as_ref()) {
            let [ew, eh, _] = s.esm_a.extent();
            let g = [groups(ew, 8), groups(eh, 8), 1];
            let blur = |dx: i32, dy: i32| -> Vec<u8> {
                [dx.to_le_bytes(), dy.to_le_bytes(), s.tile_width.to_le_bytes(), 0u32.to_le_bytes()].concat()
            };
            exec.pass("shadow_downsample").compute(&self.pipelines.downsample, &s.downsample).dispatch(g)?;
            exec.pass("shadow_blur_x")
                .compute(&self.pipelines.blur, &s.blur_x)
                .push(&blur(1, 0))
                .dispatch(g)?;
            exec.pass("shadow_blur_y")
                .compute(&self.pipelines.blur, &s.blur_y)
                .push(&blur(0, 1))
                .dispatch(g)?;
        }
        let [x, y, z] = self.settings.resolution;
        let [w, h] = self.output_size;
        exec.pass("density_lighting").compute(&self.pipelines.inject, &sets.inject).dispatch([
            groups(x, 8),
            groups(y, 8),
            z,
        ])?;
        exec.pass("scatter").compute(&self.pipelines.scatter, &sets.scatter).dispatch([
            groups(x, 8),
            groups(y, 8),
            1,
        ])?;
        exec.pass("apply").compute(&self.pipelines.apply, &sets.apply).dispatch([
            groups(w, 8),
            groups(h, 8),
            1,
        ])?;
        Ok(())
    }

    /// Rejects light shadow faces the atlas or the buffer cannot hold, naming which.
    fn check_light_shadows(&self, scene: &FogScene, shadows: &FrameShadows) -> Result<()> {
        let ls = &shadows.lights;
        if ls.faces.len() > MAX_LIGHT_SHADOW_FACES {
            return Err(FogError::invalid(
                "light shadows",
                format!("{} faces, at most {MAX_LIGHT_SHADOW_FACES}", ls.faces.len()),
            ));
        }
        let [aw, ah] = self.light_atlas_size;
        for (i, f) in ls.faces.iter().enumerate() {
            let [x, y] = f.tile_origin;
            if f.tile_size == 0
                || x + f.tile_size > aw
                || y + f.tile_size > ah
                || !f.near.is_finite()
                || f.near <= 0.0
            {
                return Err(FogError::invalid(
                    format!("light shadows.faces[{i}]"),
                    format!("tile {x},{y} of {} texels is outside the {aw}x{ah} atlas", f.tile_size),
                ));
            }
        }
        for (i, first) in ls.first_face.iter().enumerate() {
            let (Some(first), Some(light)) = (first, scene.lights.get(i)) else { continue };
            let n = if matches!(light.kind, crate::LightKind::Point) { 6 } else { 1 };
            if *first as usize + n > ls.faces.len() {
                return Err(FogError::invalid(
                    format!("light shadows.first_face[{i}]"),
                    format!("faces {first}..{} of {}", *first as usize + n, ls.faces.len()),
                ));
            }
        }
        Ok(())
    }

    /// The scatter volume for the host's transparents: (q, tau), both RGBA32F 3D in
    /// GENERAL layout; see `shaders_hlsl/include/fog_apply.hlsli`.
    pub fn scatter_volume(&self) -> (&Image, &Image) {
        (&self.volumes.q, &self.volumes.tau)
    }

    /// The apply pass's outputs: (final composite, in-scatter S, transmittance T), RGBA32F
    /// 2D in GENERAL layout.
    pub fn outputs(&self) -> (&Image, &Image, &Image) {
        (&self.outputs.final_color, &self.outputs.inscatter, &self.outputs.transmittance)
    }

    /// The volume settings the plugin was made for.
    pub fn settings(&self) -> &FogSettings {
        &self.settings
    }
}
