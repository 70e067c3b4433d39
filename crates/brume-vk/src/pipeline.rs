//! Compute and graphics pipelines from SPIR-V, with specialization constants.
use crate::descriptor::create_set_layout;
use crate::{Binding, DescriptorSet, Device, Error, Resource, Result};
use ash::vk;
use std::sync::Arc;

/// How to create a [`ComputePipeline`].
pub struct ComputePipelineDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// SPIR-V words; entry point `main`.
    pub spirv: &'a [u32],
    /// Descriptor set 0, as declared in the shader.
    pub bindings: &'a [Binding],
    /// Push-constant block size in bytes (0: none).
    pub push_constant_bytes: u32,
    /// Specialization constants: (constant_id, 32-bit value).
    pub specialization: &'a [(u32, u32)],
}

/// Layout state shared by both pipeline kinds.
struct Layout {
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    bindings: Vec<Binding>,
    push_bytes: u32,
    stages: vk::ShaderStageFlags,
}

fn create_layout(
    device: &Device,
    bindings: &[Binding],
    push_bytes: u32,
    stages: vk::ShaderStageFlags,
) -> Result<Layout> {
    let set_layout = create_set_layout(device, bindings, stages)?;
    let ranges = [vk::PushConstantRange { stage_flags: stages, offset: 0, size: push_bytes }];
    let set_layouts = [set_layout];
    let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
    if push_bytes > 0 {
        info = info.push_constant_ranges(&ranges);
    }
    // SAFETY: valid device.
    match unsafe { device.raw.create_pipeline_layout(&info, None) } {
        Ok(layout) => Ok(Layout { set_layout, layout, bindings: bindings.to_vec(), push_bytes, stages }),
        Err(e) => {
            // SAFETY: unused.
            unsafe { device.raw.destroy_descriptor_set_layout(set_layout, None) };
            Err(e.into())
        }
    }
}

fn create_module(device: &Device, spirv: &[u32], name: &str) -> Result<vk::ShaderModule> {
    if spirv.first() != Some(&0x0723_0203) {
        return Err(Error::Invalid(format!("shader for {name:?} is not SPIR-V")));
    }
    let info = vk::ShaderModuleCreateInfo::default().code(spirv);
    // SAFETY: valid device; the code is checked for the magic number.
    Ok(unsafe { device.raw.create_shader_module(&info, None) }?)
}

struct Specialization {
    entries: Vec<vk::SpecializationMapEntry>,
    data: Vec<u8>,
}

impl Specialization {
    fn new(constants: &[(u32, u32)]) -> Self {
        let entries = constants
            .iter()
            .enumerate()
            .map(|(i, (id, _))| vk::SpecializationMapEntry {
                constant_id: *id,
                offset: 4 * i as u32,
                size: 4,
            })
            .collect();
        Specialization { entries, data: constants.iter().flat_map(|(_, v)| v.to_le_bytes()).collect() }
    }
    fn info(&self) -> vk::SpecializationInfo<'_> {
        vk::SpecializationInfo::default().map_entries(&self.entries).data(&self.data)
    }
}

macro_rules! pipeline_common {
    ($t:ty) => {
        impl $t {
            /// The raw pipeline.
            pub fn raw(&self) -> vk::Pipeline {
                self.pipeline
            }
            /// The pipeline layout.
            pub fn layout(&self) -> vk::PipelineLayout {
                self.layout.layout
            }
            /// A descriptor set for this pipeline's set 0, with `resources` written.
            pub fn descriptor_set(&self, resources: &[(u32, Resource)]) -> Result<DescriptorSet> {
                DescriptorSet::new(&self.device, self.layout.set_layout, &self.layout.bindings, resources)
            }
            /// Records push constants (`data.len()` must equal the declared size).
            pub fn push(&self, cmd: vk::CommandBuffer, data: &[u8]) -> Result<()> {
                if data.len() as u32 != self.layout.push_bytes {
                    return Err(Error::Invalid(format!(
                        "{}: push constants of {} bytes, the layout declares {}",
                        self.name,
                        data.len(),
                        self.layout.push_bytes
                    )));
                }
                // SAFETY: cmd is recording; size checked.
                unsafe {
                    self.device.raw.cmd_push_constants(cmd, self.layout.layout, self.layout.stages, 0, data)
                };
                Ok(())
            }
            /// The push-constant bytes the layout declares.
            pub fn push_bytes(&self) -> u32 {
                self.layout.push_bytes
            }
            /// The debug name.
            pub fn name(&self) -> &str {
                &self.name
            }
        }
        impl Drop for $t {
            fn drop(&mut self) {
                // SAFETY: the owner guarantees no pending use.
                unsafe {
                    self.device.raw.destroy_pipeline(self.pipeline, None);
                    self.device.raw.destroy_pipeline_layout(self.layout.layout, None);
                    self.device.raw.destroy_descriptor_set_layout(self.layout.set_layout, None);
                }
            }
        }
    };
}

/// A compute pipeline with its layout; destroyed on drop.
pub struct ComputePipeline {
    device: Arc<Device>,
    pipeline: vk::Pipeline,
    layout: Layout,
    name: String,
}

impl ComputePipeline {
    /// Creates the pipeline through the device's pipeline cache.
    pub fn new(device: &Arc<Device>, desc: &ComputePipelineDesc) -> Result<ComputePipeline> {
        let module = create_module(device, desc.spirv, desc.name)?;
        let layout = match create_layout(
            device,
            desc.bindings,
            desc.push_constant_bytes,
            vk::ShaderStageFlags::COMPUTE,
        ) {
            Ok(l) => l,
            Err(e) => {
                // SAFETY: unused module.
                unsafe { device.raw.destroy_shader_module(module, None) };
                return Err(e);
            }
        };
        device.count_pipeline();
        let spec = Specialization::new(desc.specialization);
        let spec_info = spec.info();
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec_info);
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout.layout)];
        // SAFETY: valid module and layout.
        let result = unsafe { device.raw.create_compute_pipelines(device.pipeline_cache(), &info, None) };
        // SAFETY: the module is no longer needed once the pipeline exists (or failed).
        unsafe { device.raw.destroy_shader_module(module, None) };
        let pipeline = match result {
            Ok(p) => p[0],
            Err((_, e)) => {
                // SAFETY: unused layout.
                unsafe {
                    device.raw.destroy_pipeline_layout(layout.layout, None);
                    device.raw.destroy_descriptor_set_layout(layout.set_layout, None);
                }
                return Err(e.into());
            }
        };
        device.set_name(pipeline, desc.name);
        Ok(ComputePipeline { device: device.clone(), pipeline, layout, name: desc.name.to_string() })
    }

    /// Binds the pipeline and `set`, and dispatches `groups` work groups.
    pub fn dispatch(&self, cmd: vk::CommandBuffer, set: &DescriptorSet, groups: [u32; 3]) {
        // SAFETY: cmd is recording; set was made for this layout.
        unsafe {
            self.device.raw.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipeline);
            self.device.raw.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout.layout,
                0,
                &[set.raw()],
                &[],
            );
            self.device.raw.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}
pipeline_common!(ComputePipeline);

/// Vertex input: one interleaved buffer.
#[derive(Clone, Debug)]
pub struct VertexLayout {
    /// Bytes per vertex.
    pub stride: u32,
    /// (location, format, byte offset) per attribute.
    pub attributes: Vec<(u32, vk::Format, u32)>,
}

/// Depth attachment state.
#[derive(Clone, Copy, Debug)]
pub struct DepthDesc {
    /// Depth format.
    pub format: vk::Format,
    /// Comparison.
    pub compare: vk::CompareOp,
    /// Whether depth is written.
    pub write: bool,
}

/// How to create a [`GraphicsPipeline`] (dynamic rendering; viewport and scissor dynamic).
pub struct GraphicsPipelineDesc<'a> {
    /// Debug name.
    pub name: &'a str,
    /// Vertex shader SPIR-V.
    pub vertex: &'a [u32],
    /// Pixel shader SPIR-V; `None` for depth-only passes.
    pub pixel: Option<&'a [u32]>,
    /// Vertex input.
    pub vertex_layout: VertexLayout,
    /// Colour attachment formats.
    pub color_formats: &'a [vk::Format],
    /// Depth attachment.
    pub depth: Option<DepthDesc>,
    /// Face culling.
    pub cull: vk::CullModeFlags,
    /// Descriptor set 0.
    pub bindings: &'a [Binding],
    /// Push-constant bytes (vertex and pixel stages).
    pub push_constant_bytes: u32,
}

/// A graphics pipeline with its layout; destroyed on drop.
pub struct GraphicsPipeline {
    device: Arc<Device>,
    pipeline: vk::Pipeline,
    layout: Layout,
    name: String,
}

impl GraphicsPipeline {
    /// Creates the pipeline through the device's pipeline cache.
    pub fn new(device: &Arc<Device>, desc: &GraphicsPipelineDesc) -> Result<GraphicsPipeline> {
        device.count_pipeline();
        let stages_flags = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let layout = create_layout(device, desc.bindings, desc.push_constant_bytes, stages_flags)?;
        let mut modules = Vec::new();
        let result = (|| {
            modules.push(create_module(device, desc.vertex, desc.name)?);
            if let Some(p) = desc.pixel {
                modules.push(create_module(device, p, desc.name)?);
            }
            let mut stages = vec![vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(modules[0])
                .name(c"main")];
            if modules.len() > 1 {
                stages.push(
                    vk::PipelineShaderStageCreateInfo::default()
                        .stage(vk::ShaderStageFlags::FRAGMENT)
                        .module(modules[1])
                        .name(c"main"),
                );
            }
            let bindings = [vk::VertexInputBindingDescription {
                binding: 0,
                stride: desc.vertex_layout.stride,
                input_rate: vk::VertexInputRate::VERTEX,
            }];
            let attrs: Vec<_> = desc
                .vertex_layout
                .attributes
                .iter()
                .map(|&(location, format, offset)| vk::VertexInputAttributeDescription {
                    location,
                    binding: 0,
                    format,
                    offset,
                })
                .collect();
            let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&bindings)
                .vertex_attribute_descriptions(&attrs);
            let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
                .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
            let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
            let raster = vk::PipelineRasterizationStateCreateInfo::default()
                .polygon_mode(vk::PolygonMode::FILL)
                .cull_mode(desc.cull)
                .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
                .line_width(1.0);
            let multisample = vk::PipelineMultisampleStateCreateInfo::default()
                .rasterization_samples(vk::SampleCountFlags::TYPE_1);
            let depth = desc.depth.map(|d| {
                vk::PipelineDepthStencilStateCreateInfo::default()
                    .depth_test_enable(true)
                    .depth_write_enable(d.write)
                    .depth_compare_op(d.compare)
            });
            let blend_attachments: Vec<_> = desc
                .color_formats
                .iter()
                .map(|_| {
                    vk::PipelineColorBlendAttachmentState::default()
                        .color_write_mask(vk::ColorComponentFlags::RGBA)
                })
                .collect();
            let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
            let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
            let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
            let mut rendering =
                vk::PipelineRenderingCreateInfo::default().color_attachment_formats(desc.color_formats);
            if let Some(d) = desc.depth {
                rendering = rendering.depth_attachment_format(d.format);
            }
            let mut info = vk::GraphicsPipelineCreateInfo::default()
                .stages(&stages)
                .vertex_input_state(&vertex_input)
                .input_assembly_state(&assembly)
                .viewport_state(&viewport)
                .rasterization_state(&raster)
                .multisample_state(&multisample)
                .color_blend_state(&blend)
                .dynamic_state(&dynamic)
                .layout(layout.layout)
                .push_next(&mut rendering);
            if let Some(d) = depth.as_ref() {
                info = info.depth_stencil_state(d);
            }
            // SAFETY: all referenced state lives until the call returns.
            unsafe { device.raw.create_graphics_pipelines(device.pipeline_cache(), &[info], None) }
                .map(|p| p[0])
                .map_err(|(_, e)| Error::from(e))
        })();
        for m in modules {
            // SAFETY: modules are not needed after creation.
            unsafe { device.raw.destroy_shader_module(m, None) };
        }
        match result {
            Ok(pipeline) => {
                device.set_name(pipeline, desc.name);
                Ok(GraphicsPipeline { device: device.clone(), pipeline, layout, name: desc.name.to_string() })
            }
            Err(e) => {
                // SAFETY: unused layout.
                unsafe {
                    device.raw.destroy_pipeline_layout(layout.layout, None);
                    device.raw.destroy_descriptor_set_layout(layout.set_layout, None);
                }
                Err(e)
            }
        }
    }

    /// Binds the pipeline and, when given, its descriptor set.
    pub fn bind(&self, cmd: vk::CommandBuffer, set: Option<&DescriptorSet>) {
        // SAFETY: cmd is recording inside a rendering scope.
        unsafe {
            self.device.raw.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            if let Some(s) = set {
                self.device.raw.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.layout.layout,
                    0,
                    &[s.raw()],
                    &[],
                );
            }
        }
    }
}
pipeline_common!(GraphicsPipeline);
