//! Descriptor layouts declared beside each shader, and descriptor sets.
use crate::{Buffer, Device, Error, Image, Result, Sampler, TexelView};
use ash::vk;
use std::sync::Arc;

/// What a binding holds; matches the HLSL declaration (`cbuffer`/`ConstantBuffer`,
/// `StructuredBuffer`/`RWStructuredBuffer`, `Buffer<T>`, `Texture*`, `RWTexture*`, `SamplerState`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    /// Uniform buffer.
    UniformBuffer,
    /// Storage buffer.
    StorageBuffer,
    /// Uniform texel buffer (`Buffer<T>`): a buffer read through a [`TexelView`].
    UniformTexelBuffer,
    /// Sampled image (separate from its sampler).
    SampledImage,
    /// Storage image.
    StorageImage,
    /// Sampler.
    Sampler,
}

impl BindingKind {
    fn vk(self) -> vk::DescriptorType {
        match self {
            BindingKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
            BindingKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
            BindingKind::UniformTexelBuffer => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            BindingKind::SampledImage => vk::DescriptorType::SAMPLED_IMAGE,
            BindingKind::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
            BindingKind::Sampler => vk::DescriptorType::SAMPLER,
        }
    }
}

/// One binding of descriptor set 0: `[[vk::binding(index, 0)]]` in the shader.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    /// Binding index.
    pub index: u32,
    /// What it holds.
    pub kind: BindingKind,
}

impl Binding {
    /// Shorthand.
    pub const fn new(index: u32, kind: BindingKind) -> Binding {
        Binding { index, kind }
    }
}

pub(crate) fn create_set_layout(
    device: &Device,
    bindings: &[Binding],
    stages: vk::ShaderStageFlags,
) -> Result<vk::DescriptorSetLayout> {
    let raw: Vec<vk::DescriptorSetLayoutBinding> = bindings
        .iter()
        .map(|b| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b.index)
                .descriptor_type(b.kind.vk())
                .descriptor_count(1)
                .stage_flags(stages)
        })
        .collect();
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&raw);
    // SAFETY: valid device.
    Ok(unsafe { device.raw.create_descriptor_set_layout(&info, None) }?)
}

/// A resource bound to one binding.
#[derive(Clone, Copy)]
pub enum Resource<'a> {
    /// A whole buffer (uniform or storage).
    Buffer(&'a Buffer),
    /// An image view in the given layout (sampled or storage).
    Image(&'a Image, vk::ImageLayout),
    /// A raw view (e.g. a host's depth view) in the given layout.
    View(vk::ImageView, vk::ImageLayout),
    /// A sampler.
    Sampler(&'a Sampler),
    /// A buffer's texel view (uniform texel buffer).
    Texels(&'a TexelView),
}

/// A descriptor set (set 0 of one pipeline) with its own pool; destroyed on drop.
pub struct DescriptorSet {
    device: Arc<Device>,
    pool: vk::DescriptorPool,
    raw: vk::DescriptorSet,
    bindings: Vec<Binding>,
}

impl DescriptorSet {
    /// Allocates a set for `layout` (whose bindings are `bindings`) and writes `resources`.
    pub(crate) fn new(
        device: &Arc<Device>,
        layout: vk::DescriptorSetLayout,
        bindings: &[Binding],
        resources: &[(u32, Resource)],
    ) -> Result<DescriptorSet> {
        let sizes: Vec<vk::DescriptorPoolSize> = bindings
            .iter()
            .map(|b| vk::DescriptorPoolSize { ty: b.kind.vk(), descriptor_count: 1 })
            .collect();
        let info = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        // SAFETY: valid device.
        let pool = unsafe { device.raw.create_descriptor_pool(&info, None) }?;
        let layouts = [layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        // SAFETY: pool sized for this layout.
        let raw = match unsafe { device.raw.allocate_descriptor_sets(&alloc) } {
            Ok(s) => s[0],
            Err(e) => {
                // SAFETY: nothing in use.
                unsafe { device.raw.destroy_descriptor_pool(pool, None) };
                return Err(e.into());
            }
        };
        let set = DescriptorSet { device: device.clone(), pool, raw, bindings: bindings.to_vec() };
        set.write(resources)?;
        Ok(set)
    }

    /// The raw handle.
    pub fn raw(&self) -> vk::DescriptorSet {
        self.raw
    }

    /// (Re)writes bindings. Every binding of the layout must be written before use.
    pub fn write(&self, resources: &[(u32, Resource)]) -> Result<()> {
        let mut buffers = Vec::new();
        let mut images = Vec::new();
        let mut texels = Vec::new();
        for (index, res) in resources {
            let binding = self
                .bindings
                .iter()
                .find(|b| b.index == *index)
                .ok_or_else(|| Error::Invalid(format!("no binding {index} in this layout")))?;
            match (binding.kind, res) {
                (BindingKind::UniformBuffer | BindingKind::StorageBuffer, Resource::Buffer(b)) => buffers
                    .push((
                        *binding,
                        vk::DescriptorBufferInfo { buffer: b.raw(), offset: 0, range: vk::WHOLE_SIZE },
                    )),
                (BindingKind::SampledImage | BindingKind::StorageImage, Resource::Image(i, layout)) => images
                    .push((
                        *binding,
                        vk::DescriptorImageInfo {
                            sampler: vk::Sampler::null(),
                            image_view: i.view(),
                            image_layout: *layout,
                        },
                    )),
                (BindingKind::SampledImage | BindingKind::StorageImage, Resource::View(v, layout)) => images
                    .push((
                        *binding,
                        vk::DescriptorImageInfo {
                            sampler: vk::Sampler::null(),
                            image_view: *v,
                            image_layout: *layout,
                        },
                    )),
                (BindingKind::Sampler, Resource::Sampler(s)) => images.push((
                    *binding,
                    vk::DescriptorImageInfo {
                        sampler: s.raw(),
                        image_view: vk::ImageView::null(),
                        image_layout: vk::ImageLayout::UNDEFINED,
                    },
                )),
                (BindingKind::UniformTexelBuffer, Resource::Texels(t)) => texels.push((*binding, t.raw())),
                (kind, _) => {
                    return Err(Error::Invalid(format!(
                        "binding {index} is a {kind:?}; the resource given does not fit"
                    )))
                }
            }
        }
        let mut writes = Vec::new();
        for (b, info) in &buffers {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(self.raw)
                    .dst_binding(b.index)
                    .descriptor_type(b.kind.vk())
                    .buffer_info(std::slice::from_ref(info)),
            );
        }
        for (b, info) in &images {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(self.raw)
                    .dst_binding(b.index)
                    .descriptor_type(b.kind.vk())
                    .image_info(std::slice::from_ref(info)),
            );
        }
        for (b, view) in &texels {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(self.raw)
                    .dst_binding(b.index)
                    .descriptor_type(b.kind.vk())
                    .texel_buffer_view(std::slice::from_ref(view)),
            );
        }
        // SAFETY: every referenced object is live; the set is not in use by pending work
        // (callers write sets before recording).
        unsafe { self.device.raw.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees no pending use; destroying the pool frees the set.
        unsafe { self.device.raw.destroy_descriptor_pool(self.pool, None) };
    }
}
