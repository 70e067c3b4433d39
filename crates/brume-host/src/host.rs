//! The host renderer's resources and frame.
use brume_fog::{
    Executor, FogConstants, FogError, FogScene, FrameInputs, FrameSerial, FrameShadows, HostImage,
    HostTarget, ShadowCascades, SunAtlasDesc,
};
use brume_scene::Geometry;
use brume_vk::{
    barrier, vk, Binding, BindingKind, Buffer, DepthDesc, DescriptorSet, Device, GraphicsPipeline,
    GraphicsPipelineDesc, Image, ImageDesc, Resource, VertexLayout,
};
use glam::Vec3;
use std::sync::Arc;

type Result<T> = std::result::Result<T, FogError>;

/// How to create a [`Host`].
pub struct HostDesc<'a> {
    /// The device.
    pub device: &'a Arc<Device>,
    /// Opaque geometry to draw.
    pub geometry: &'a Geometry,
    /// Output size, pixels.
    pub size: [u32; 2],
    /// Texels per side of each sun cascade. Default 1024.
    pub shadow_resolution: u32,
    /// Light shadow-map faces to reserve ([`crate::light_shadows::face_count`] of the
    /// scenes to be drawn; 0: none).
    pub light_shadow_faces: u32,
    /// Texels per side of each light shadow face. Default 512.
    pub light_shadow_resolution: u32,
}

const DEPTH: vk::Format = vk::Format::D32_SFLOAT;
// RGBA32F: a bright sun on a white wall must not overflow RGBA16F (65504).
const COLOR: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
const DEPTH_READ: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
const DEPTH_WRITE: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
// The constants as a storage buffer: lavapipe's uniform folding leaks (fog_common.hlsli).
const SURFACE_BINDINGS: &[Binding] =
    &[Binding::new(0, BindingKind::StorageBuffer), Binding::new(1, BindingKind::SampledImage)];

/// Depth prepass, sun cascades and surface shading into an offscreen target.
pub struct Host {
    device: Arc<Device>,
    vertices: Option<(Buffer, u32)>,
    bounds: (Vec3, Vec3),
    depth: Image,
    color: Image,
    /// Where the fog writes its composite (RGBA32F storage image, GENERAL).
    final_color: Image,
    shadow_atlas: Image,
    shadow_resolution: u32,
    /// The lights' faces, and their tile size.
    light_atlas: Option<(Image, u32)>,
    constants: Buffer,
    shadow: GraphicsPipeline,
    prepass: GraphicsPipeline,
    surface: GraphicsPipeline,
    surface_set: DescriptorSet,
    size: [u32; 2],
}

fn shader(shaders: &brume_shaders::ShaderSet, name: &'static str) -> Result<Vec<u32>> {
    shaders.spirv(name).ok_or(FogError::MissingShader(name))
}

fn vertex_layout() -> VertexLayout {
    VertexLayout {
        stride: 36,
        attributes: vec![
            (0, vk::Format::R32G32B32_SFLOAT, 0),
            (1, vk::Format::R32G32B32_SFLOAT, 12),
            (2, vk::Format::R32G32B32_SFLOAT, 24),
        ],
    }
}

/// A depth-only pipeline (no pixel shader, no bindings, no culling) over the host's vertices.
fn depth_only(
    device: &Arc<Device>,
    name: &str,
    vertex: &[u32],
    compare: vk::CompareOp,
    push: u32,
) -> Result<GraphicsPipeline> {
    Ok(GraphicsPipeline::new(
        device,
        &GraphicsPipelineDesc {
            name,
            vertex,
            pixel: None,
            vertex_layout: vertex_layout(),
            color_formats: &[],
            depth: Some(DepthDesc { format: DEPTH, compare, write: true }),
            cull: vk::CullModeFlags::NONE,
            bindings: &[],
            push_constant_bytes: push,
        },
    )?)
}

fn rows_bytes(rows: &[[f32; 4]]) -> Vec<u8> {
    rows.iter().flatten().flat_map(|f| f.to_le_bytes()).collect()
}

impl Host {
    /// Uploads the geometry and creates targets and pipelines (built-in shaders).
    pub fn new(desc: &HostDesc) -> Result<Host> {
        Host::with_shaders(desc, &brume_shaders::ShaderSet::default())
    }

    /// As [`Host::new`], with `shaders` in place of the built-in modules of the same names.
    pub fn with_shaders(desc: &HostDesc, shaders: &brume_shaders::ShaderSet) -> Result<Host> {
        let device = desc.device;
        let [w, h] = desc.size;
        // Even, so the fog's 2x2 shadow downsample never straddles two cascades.
        let n = desc.shadow_resolution.clamp(16, 4096) & !1;
        let triangles = desc.geometry.all_triangles();
        let vertices = if triangles.is_empty() {
            None
        } else {
            let mut data = Vec::with_capacity(triangles.len() * 3 * 36);
            for t in &triangles {
                let normal = t.normal();
                for v in t.v {
                    for f in [v.x, v.y, v.z, normal.x, normal.y, normal.z, t.albedo.x, t.albedo.y, t.albedo.z]
                    {
                        data.extend_from_slice(&f.to_le_bytes());
                    }
                }
            }
            Some((
                Buffer::with_data(device, "host vertices", vk::BufferUsageFlags::VERTEX_BUFFER, &data)?,
                triangles.len() as u32 * 3,
            ))
        };
        let bounds = desc.geometry.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        let sampled = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
        let depth = Image::new(
            device,
            &ImageDesc::d2(
                "host depth",
                w,
                h,
                DEPTH,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | sampled,
            ),
        )?;
        let color = Image::new(
            device,
            &ImageDesc::d2("host colour", w, h, COLOR, vk::ImageUsageFlags::COLOR_ATTACHMENT | sampled),
        )?;
        let final_color = Image::new(
            device,
            &ImageDesc::d2("host final", w, h, COLOR, vk::ImageUsageFlags::STORAGE | sampled),
        )?;
        let shadow_atlas = Image::new(
            device,
            &ImageDesc::d2(
                "host sun cascades",
                n * crate::cascades::COUNT as u32,
                n,
                DEPTH,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | sampled,
            ),
        )?;
        let faces = desc.light_shadow_faces.min(brume_fog::MAX_LIGHT_SHADOW_FACES as u32);
        let light_atlas = if faces == 0 {
            None
        } else {
            let tile = desc.light_shadow_resolution.clamp(16, 2048);
            let [aw, ah] = crate::light_shadows::atlas_size(faces, tile);
            let usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | sampled;
            Some((Image::new(device, &ImageDesc::d2("host light shadows", aw, ah, DEPTH, usage))?, tile))
        };
        let constants = FogConstants::create_buffer(device, "host constants")?;
        let (shadow_vs, mesh_vs, surface_ps) = (
            shader(shaders, "host_shadow.vs")?,
            shader(shaders, "host_mesh.vs")?,
            shader(shaders, "host_surface.ps")?,
        );
        let shadow = depth_only(device, "host shadow", &shadow_vs, vk::CompareOp::LESS, 48)?;
        let prepass = depth_only(device, "host depth prepass", &mesh_vs, vk::CompareOp::GREATER, 64)?;
        let surface = GraphicsPipeline::new(
            device,
            &GraphicsPipelineDesc {
                name: "host surface",
                vertex: &mesh_vs,
                pixel: Some(&surface_ps),
                vertex_layout: vertex_layout(),
                color_formats: &[COLOR],
                depth: Some(DepthDesc {
                    format: DEPTH,
                    compare: vk::CompareOp::GREATER_OR_EQUAL,
                    write: false,
                }),
                cull: vk::CullModeFlags::NONE,
                bindings: SURFACE_BINDINGS,
                push_constant_bytes: 64,
            },
        )?;
        let surface_set = surface.descriptor_set(&[
            (0, Resource::Buffer(&constants)),
            (1, Resource::Image(&shadow_atlas, DEPTH_READ)),
        ])?;
        Ok(Host {
            device: device.clone(),
            vertices,
            bounds,
            depth,
            color,
            final_color,
            shadow_atlas,
            shadow_resolution: n,
            light_atlas,
            constants,
            shadow,
            prepass,
            surface,
            surface_set,
            size: desc.size,
        })
    }

    /// The sun atlas the fog plugin should be created for.
    pub fn sun_atlas_desc(&self) -> SunAtlasDesc {
        let [aw, ah, _] = self.shadow_atlas.extent();
        SunAtlasDesc { size: [aw, ah], tiles: crate::cascades::COUNT as u32 }
    }

    /// What the fog reads and writes this frame, after [`Host::record`] returned `shadows`;
    /// `serial` is the frame's (e.g. `FrameSerial::after_wait(n)` for a tool that waits for
    /// each frame, or its ring's serials).
    pub fn frame_inputs<'a>(&self, shadows: &'a FrameShadows, serial: FrameSerial) -> FrameInputs<'a> {
        let image = |i: &Image, layout, last_use| {
            let [w, h, _] = i.extent();
            HostImage {
                view: i.view(),
                extent: [w, h],
                format: i.format(),
                usage: i.usage(),
                layout,
                last_use,
            }
        };
        let depth_write = (
            vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
            vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
        );
        FrameInputs {
            light_changes: brume_fog::LightChanges::All,
            depth: image(&self.depth, DEPTH_READ, depth_write),
            color: image(
                &self.color,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                (vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE),
            ),
            target: HostTarget {
                // Moved to GENERAL by `record` (its previous contents discarded).
                image: image(
                    &self.final_color,
                    vk::ImageLayout::GENERAL,
                    (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE),
                ),
                next_use: (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ),
            },
            // Handed in only when cascades were rendered into it this frame.
            sun_atlas: (!shadows.cascades.cascades.is_empty())
                .then(|| image(&self.shadow_atlas, DEPTH_READ, depth_write)),
            light_atlas: self.light_atlas.as_ref().map(|(a, _)| image(a, DEPTH_READ, depth_write)),
            shadows,
            serial,
        }
    }

    /// The composite the fog wrote (RGBA32F, GENERAL) after the last recorded frame.
    pub fn final_color(&self) -> &Image {
        &self.final_color
    }

    /// Records the sun cascades, the light shadow faces, the depth prepass and the surface
    /// pass; returns the shadows for the fog. Leaves depth, colour and both atlases
    /// readable by compute and fragment shaders.
    pub fn record(&self, exec: &mut Executor, scene: &FogScene) -> Result<FrameShadows> {
        let shadows = self.record_shadows(exec, scene)?;
        self.record_surfaces(exec, scene)?;
        Ok(shadows)
    }

    /// The first half of [`Host::record`]: the host constants, the sun cascades and the
    /// light shadow faces (what the fog's compute phase waits for on the async path).
    pub fn record_shadows(&self, exec: &mut Executor, scene: &FogScene) -> Result<FrameShadows> {
        let d = &self.device;
        let sun_shadows = scene.sun.as_ref().filter(|s| s.shadows).filter(|_| self.vertices.is_some());
        let cascades = match sun_shadows {
            Some(sun) => {
                crate::cascades::fit(&scene.camera, scene.settings.far, sun.direction_to_sun, self.bounds)
            }
            None => ShadowCascades::default(),
        };
        let esm = [self.shadow_atlas.extent()[0] / 2, self.shadow_atlas.extent()[1] / 2];
        let constants = FogConstants::new(scene, self.size, &cascades, esm, 0);
        let (reads, depth_attach) = (sampled_reads(), depth_attachment());
        let cbuf = self.constants.raw();
        exec.scoped("host_constants", |cmd| {
            // SAFETY: recording; the constants are far below 64 KiB.
            unsafe { d.raw().cmd_update_buffer(cmd, cbuf, 0, &constants.bytes()) };
            barrier::memory(
                d,
                cmd,
                (
                    vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::CLEAR,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                // The surface shader reads the constants as a storage buffer (SURFACE_BINDINGS).
                (vk::PipelineStageFlags2::FRAGMENT_SHADER, vk::AccessFlags2::SHADER_STORAGE_READ),
            );
            Ok(())
        })?;
        if cascades.cascades.is_empty() {
            // No sun shadows this frame: no pass. The surface shader's descriptor still
            // names the atlas, so give it a valid (unread) layout.
            exec.scoped("host_constants", |cmd| {
                barrier::image(
                    d,
                    cmd,
                    &self.shadow_atlas,
                    (vk::ImageLayout::UNDEFINED, DEPTH_READ),
                    reads,
                    reads,
                );
                Ok(())
            })?;
        } else {
            exec.scoped("sun_cascades", |cmd| {
                barrier::image(
                    d,
                    cmd,
                    &self.shadow_atlas,
                    (vk::ImageLayout::UNDEFINED, DEPTH_WRITE),
                    reads,
                    depth_attach,
                );
                let n = self.shadow_resolution;
                let [aw, ah, _] = self.shadow_atlas.extent();
                self.begin_rendering(cmd, None, &self.shadow_atlas, 1.0, [aw, ah]);
                if let Some((vb, count)) = &self.vertices {
                    self.shadow.bind(cmd, None);
                    for (i, c) in cascades.cascades.iter().enumerate() {
                        self.viewport(cmd, [i as u32 * n, 0], [n, n]);
                        self.shadow.push(cmd, &rows_bytes(&c.rows))?;
                        self.draw(cmd, vb, *count);
                    }
                }
                // SAFETY: inside the rendering scope begun above.
                unsafe { d.raw().cmd_end_rendering(cmd) };
                barrier::image(d, cmd, &self.shadow_atlas, (DEPTH_WRITE, DEPTH_READ), depth_attach, reads);
                Ok(())
            })?;
        }
        let lights = match &self.light_atlas {
            Some((atlas, tile)) if self.vertices.is_some() => {
                let faces = crate::light_shadows::faces(scene, *tile);
                let [aw, ah, _] = atlas.extent();
                let fits = faces.faces.iter().all(|f| f.tile_origin[0] < aw && f.tile_origin[1] < ah);
                if !fits {
                    return Err(FogError::invalid(
                        "light shadows",
                        format!("{} faces do not fit the atlas made for fewer", faces.faces.len()),
                    ));
                }
                exec.scoped("light_shadows", |cmd| {
                    barrier::image(
                        d,
                        cmd,
                        atlas,
                        (vk::ImageLayout::UNDEFINED, DEPTH_WRITE),
                        reads,
                        depth_attach,
                    );
                    self.begin_rendering(cmd, None, atlas, 0.0, [aw, ah]);
                    if let Some((vb, count)) = &self.vertices {
                        self.prepass.bind(cmd, None);
                        for f in &faces.faces {
                            self.viewport(cmd, f.tile_origin, [f.tile_size, f.tile_size]);
                            self.prepass.push(cmd, &rows_bytes(&f.rows))?;
                            self.draw(cmd, vb, *count);
                        }
                    }
                    // SAFETY: inside the rendering scope begun above.
                    unsafe { d.raw().cmd_end_rendering(cmd) };
                    barrier::image(d, cmd, atlas, (DEPTH_WRITE, DEPTH_READ), depth_attach, reads);
                    Ok(())
                })?;
                faces
            }
            _ => brume_fog::LightShadows::default(),
        };
        Ok(FrameShadows { cascades, lights })
    }

    /// The second half of [`Host::record`]: the depth prepass and the surface pass (which
    /// reads the shadow atlas `record_shadows` wrote).
    pub fn record_surfaces(&self, exec: &mut Executor, scene: &FogScene) -> Result<()> {
        let d = &self.device;
        let (reads, depth_attach) = (sampled_reads(), depth_attachment());
        let color_attach =
            (vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT, vk::AccessFlags2::COLOR_ATTACHMENT_WRITE);
        let camera = rows_bytes(&scene.camera.clip_rows());
        exec.scoped("depth_prepass", |cmd| {
            barrier::image(
                d,
                cmd,
                &self.depth,
                (vk::ImageLayout::UNDEFINED, DEPTH_WRITE),
                reads,
                depth_attach,
            );
            self.begin_rendering(cmd, None, &self.depth, 0.0, self.size);
            if let Some((vb, count)) = &self.vertices {
                self.prepass.bind(cmd, None);
                self.viewport(cmd, [0, 0], self.size);
                self.prepass.push(cmd, &camera)?;
                self.draw(cmd, vb, *count);
            }
            // SAFETY: inside the rendering scope.
            unsafe { d.raw().cmd_end_rendering(cmd) };
            Ok(())
        })?;
        exec.scoped("surface", |cmd| {
            barrier::memory(d, cmd, depth_attach, depth_attach);
            barrier::image(
                d,
                cmd,
                &self.color,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
                reads,
                color_attach,
            );
            self.begin_rendering(cmd, Some((&self.color, scene.ambient)), &self.depth, 0.0, self.size);
            if let Some((vb, count)) = &self.vertices {
                self.surface.bind(cmd, Some(&self.surface_set));
                self.viewport(cmd, [0, 0], self.size);
                self.surface.push(cmd, &camera)?;
                self.draw(cmd, vb, *count);
            }
            // SAFETY: inside the rendering scope.
            unsafe { d.raw().cmd_end_rendering(cmd) };
            barrier::image(
                d,
                cmd,
                &self.color,
                (vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
                color_attach,
                reads,
            );
            barrier::image(d, cmd, &self.depth, (DEPTH_WRITE, DEPTH_READ), depth_attach, reads);
            // The fog's target: last frame's reads (copies, the fog's own writes) done,
            // contents discarded, ready for compute writes.
            barrier::image(
                d,
                cmd,
                &self.final_color,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
                (
                    vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::TRANSFER_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
                (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            );
            Ok(())
        })?;
        Ok(())
    }

    fn begin_rendering(
        &self,
        cmd: vk::CommandBuffer,
        color: Option<(&Image, Vec3)>,
        depth: &Image,
        clear_depth: f32,
        size: [u32; 2],
    ) {
        let depth_attachment = vk::RenderingAttachmentInfo::default()
            .image_view(depth.view())
            .image_layout(DEPTH_WRITE)
            .load_op(if color.is_some() { vk::AttachmentLoadOp::LOAD } else { vk::AttachmentLoadOp::CLEAR })
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue { depth: clear_depth, stencil: 0 },
            });
        let colors: Vec<vk::RenderingAttachmentInfo> = color
            .iter()
            .map(|(image, sky)| {
                vk::RenderingAttachmentInfo::default()
                    .image_view(image.view())
                    .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .load_op(vk::AttachmentLoadOp::CLEAR)
                    .store_op(vk::AttachmentStoreOp::STORE)
                    .clear_value(vk::ClearValue {
                        color: vk::ClearColorValue { float32: [sky.x, sky.y, sky.z, 1.0] },
                    })
            })
            .collect();
        let info = vk::RenderingInfo::default()
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D { width: size[0], height: size[1] },
            })
            .layer_count(1)
            .color_attachments(&colors)
            .depth_attachment(&depth_attachment);
        // SAFETY: cmd is recording; the attachments are in the layouts named.
        unsafe { self.device.raw().cmd_begin_rendering(cmd, &info) };
    }

    fn viewport(&self, cmd: vk::CommandBuffer, offset: [u32; 2], size: [u32; 2]) {
        let viewport = vk::Viewport {
            x: offset[0] as f32,
            y: offset[1] as f32,
            width: size[0] as f32,
            height: size[1] as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        let scissor = vk::Rect2D {
            offset: vk::Offset2D { x: offset[0] as i32, y: offset[1] as i32 },
            extent: vk::Extent2D { width: size[0], height: size[1] },
        };
        // SAFETY: recording, dynamic state declared by every host pipeline.
        unsafe {
            self.device.raw().cmd_set_viewport(cmd, 0, &[viewport]);
            self.device.raw().cmd_set_scissor(cmd, 0, &[scissor]);
        }
    }

    fn draw(&self, cmd: vk::CommandBuffer, vb: &Buffer, count: u32) {
        // SAFETY: recording inside a rendering scope with a bound pipeline.
        unsafe {
            self.device.raw().cmd_bind_vertex_buffers(cmd, 0, &[vb.raw()], &[0]);
            self.device.raw().cmd_draw(cmd, count, 1, 0, 0);
        }
    }

    /// The host's shaded surfaces (RGBA32F).
    pub fn color(&self) -> &Image {
        &self.color
    }
}

/// Sampled reads by compute (the fog) and fragment shaders (surfaces, transparents).
fn sampled_reads() -> (vk::PipelineStageFlags2, vk::AccessFlags2) {
    (
        vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::FRAGMENT_SHADER,
        vk::AccessFlags2::SHADER_SAMPLED_READ,
    )
}

/// Depth attachment reads and writes.
fn depth_attachment() -> (vk::PipelineStageFlags2, vk::AccessFlags2) {
    (
        vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
        vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
    )
}
