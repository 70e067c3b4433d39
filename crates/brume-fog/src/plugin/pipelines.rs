//! Every compute pass declared once: its shader, push constants, whether the plan's
//! variant specialises it, and how its work groups cover what it writes. The layouts come
//! from the SPIR-V itself (`brume_vk::spirv::reflect_bindings`), and descriptor sets are
//! written by the shader's variable names, so a binding number lives only in the HLSL.
//!
//! To add a pass: a [`Pass`] id, a line in [`PASSES`], a place in `FramePlan::for_scene`,
//! and its arm in the recorder (record.rs), which says what it binds. A pass reads and
//! writes only what its descriptor set names; the executor adds the barrier after it.
use super::resources::{LIGHT_PATH_DIRS, LIGHT_PATH_STEPS};
use crate::plan::{
    V_APPLY_FOG, V_CHROMATIC, V_EARLY_OUT, V_NEAR_LIGHTS, V_SUN_EDGES, V_SUN_ESM, V_SUN_PCF, V_SUN_SHADOWS,
    V_VIEW_MOVED, V_VOLUMES, V_VOLUME_PATHS, V_VOLUME_SOURCE, V_VOLUME_TEXTURES,
};
use crate::{FogError, Pass, Result};
use brume_shaders::ShaderSet;
use brume_vk::spirv::ReflectedBinding;
use brume_vk::{ComputePipeline, ComputePipelineDesc, DescriptorSet, Device, Resource};
use std::collections::HashMap;
use std::sync::Arc;

/// How a pass's 8×8 (or 64-wide) work groups cover what it writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Groups {
    /// The froxel grid's x and y, one group deep (a thread per column).
    Columns,
    /// The froxel grid's x and y, one group per slice.
    Froxels,
    /// The light clusters, 64 a group.
    Clusters,
    /// The ESM atlas.
    EsmAtlas,
    /// The extinction volume's x and y.
    ExtinctionGrid,
    /// The output pixels.
    Pixels,
    /// The light paths' table: its directions across, its steps times the light slots deep.
    LightPaths,
}

/// What the dispatch sizes are made from.
pub(crate) struct Extents {
    pub froxels: [u32; 3],
    pub clusters: u32,
    pub esm: [u32; 2],
    pub extinction_grid: [u32; 2],
    pub pixels: [u32; 2],
    /// Light slots this frame (the light paths' table).
    pub light_slots: u32,
}

impl Groups {
    /// The work groups for `e`.
    pub(crate) fn count(self, e: &Extents) -> [u32; 3] {
        let g8 = |[w, h]: [u32; 2]| [w.div_ceil(8), h.div_ceil(8), 1];
        let [x, y, z] = e.froxels;
        match self {
            Groups::Columns => g8([x, y]),
            Groups::Froxels => [x.div_ceil(8), y.div_ceil(8), z],
            Groups::Clusters => [e.clusters.div_ceil(64), 1, 1],
            Groups::EsmAtlas => g8(e.esm),
            Groups::ExtinctionGrid => g8(e.extinction_grid),
            Groups::Pixels => g8(e.pixels),
            Groups::LightPaths => {
                let [across, steps] = [LIGHT_PATH_DIRS, LIGHT_PATH_STEPS];
                [across.div_ceil(8), across.div_ceil(8), steps * e.light_slots]
            }
        }
    }
}

/// One compute pass's declaration.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PassDecl {
    pub pass: Pass,
    /// The entry point (`shaders_hlsl/<shader>.hlsl`).
    pub shader: &'static str,
    /// Push-constant bytes.
    pub push_bytes: u32,
    /// The bits of the plan's variant this shader is specialised by (one pipeline per
    /// key, specialization constant 0, `VARIANT` in fog_common.hlsli); 0: none.
    pub variant_bits: u32,
    /// With any of these bits of the variant on, the shader is specialised by every bit
    /// (apply: the near lights read the lights, shadows and media, the volume edges the
    /// volumes); 0: none.
    pub whole_variant_with: u32,
    /// Writes its storage images in whatever format the host's view has.
    pub any_storage_format: bool,
    /// A bit outside the plan that switches code in or out, every other `HAS` bit on
    /// (temporal's `V_VIEW_MOVED`): two pipelines, both made at creation; 0: none.
    pub switch_bit: u32,
    pub groups: Groups,
}

const fn decl(pass: Pass, shader: &'static str, groups: Groups) -> PassDecl {
    PassDecl {
        pass,
        shader,
        push_bytes: 0,
        variant_bits: 0,
        whole_variant_with: 0,
        any_storage_format: false,
        switch_bit: 0,
        groups,
    }
}

impl PassDecl {
    const fn push(mut self, bytes: u32) -> Self {
        self.push_bytes = bytes;
        self
    }
    const fn variant(mut self, bits: u32) -> Self {
        self.variant_bits = bits;
        self
    }
    const fn whole_variant_with(mut self, bit: u32) -> Self {
        self.whole_variant_with = bit;
        self
    }
    const fn switch(mut self, bit: u32) -> Self {
        // Its pipelines take every plan bit on, so a plan-specialised pass cannot have one.
        assert!(self.variant_bits == 0 && self.whole_variant_with == 0);
        self.switch_bit = bit;
        self
    }
    /// The bits of `variant` that pick this shader's pipeline.
    pub(crate) const fn key_bits(&self, variant: u32) -> u32 {
        if variant & self.whole_variant_with != 0 {
            variant
        } else {
            variant & (self.variant_bits | self.switch_bit)
        }
    }
    const fn any_storage_format(mut self) -> Self {
        self.any_storage_format = true;
        self
    }
}

/// Every compute pass (`fog_constants` records barriers and copies, no shader).
pub(crate) const PASSES: &[PassDecl] = &[
    decl(Pass::ShadowDownsample, "fog_shadow_downsample.cs", Groups::EsmAtlas),
    decl(Pass::ShadowBlurX, "fog_shadow_blur.cs", Groups::EsmAtlas).push(16),
    decl(Pass::ShadowBlurY, "fog_shadow_blur.cs", Groups::EsmAtlas).push(16),
    decl(Pass::ExtinctionVolume, "fog_extinction.cs", Groups::ExtinctionGrid),
    decl(Pass::DepthTiles, "fog_depth_tiles.cs", Groups::Columns).push(16),
    decl(Pass::LightBins, "fog_light_bins.cs", Groups::Clusters),
    decl(Pass::LightPaths, "fog_light_paths.cs", Groups::LightPaths)
        .variant(V_VOLUME_PATHS | V_VOLUME_TEXTURES),
    decl(Pass::DensityLighting, "fog_inject.cs", Groups::Columns).variant(!V_APPLY_FOG),
    decl(Pass::Temporal, "fog_temporal.cs", Groups::Froxels).switch(V_VIEW_MOVED),
    decl(Pass::Scatter, "fog_scatter.cs", Groups::Columns),
    decl(Pass::SunColumns, "fog_sun_columns.cs", Groups::Columns)
        .variant(V_EARLY_OUT | V_SUN_SHADOWS | V_SUN_PCF | V_SUN_ESM),
    decl(Pass::Apply, "fog_apply.cs", Groups::Pixels)
        .variant(
            V_APPLY_FOG
                | V_CHROMATIC
                | V_NEAR_LIGHTS
                | V_VOLUMES
                | V_SUN_EDGES
                | V_VOLUME_SOURCE
                | V_VOLUME_TEXTURES,
        )
        .whole_variant_with(V_NEAR_LIGHTS | V_VOLUMES | V_SUN_EDGES)
        .any_storage_format(),
    decl(Pass::RayMarch, "fog_raymarch.cs", Groups::Pixels).push(16).any_storage_format(),
];

/// The declaration of `pass`.
pub(crate) fn declaration(pass: Pass) -> Result<&'static PassDecl> {
    PASSES
        .iter()
        .find(|d| d.pass == pass)
        .ok_or_else(|| FogError::invalid("pass", format!("{pass} has no shader")))
}

/// A pass's pipeline and the names of its bindings.
pub(crate) struct FogPipeline {
    pub pipeline: ComputePipeline,
    bindings: Vec<ReflectedBinding>,
}

impl FogPipeline {
    fn new(device: &Arc<Device>, shaders: &ShaderSet, d: &PassDecl, variant: u32) -> Result<FogPipeline> {
        let mut spirv = shaders.spirv(d.shader).ok_or(FogError::MissingShader(d.shader))?;
        let bindings = brume_vk::spirv::reflect_bindings(&spirv)?;
        if d.any_storage_format {
            spirv = brume_vk::spirv::storage_images_without_format(&spirv)?;
        }
        let layout: Vec<_> = bindings.iter().map(|b| b.binding).collect();
        let specialization = if d.switch_bit != 0 {
            vec![(0, !d.switch_bit | (variant & d.switch_bit))]
        } else if d.variant_bits != 0 {
            vec![(0, variant)]
        } else {
            Vec::new()
        };
        let pipeline = ComputePipeline::new(
            device,
            &ComputePipelineDesc {
                name: d.shader,
                spirv: &spirv,
                bindings: &layout,
                push_constant_bytes: d.push_bytes,
                specialization: &specialization,
            },
        )?;
        Ok(FogPipeline { pipeline, bindings })
    }

    /// A descriptor set with each resource written to the binding the shader names so.
    pub(crate) fn set(&self, resources: &[(&str, Resource)]) -> Result<DescriptorSet> {
        let mut indexed = Vec::with_capacity(resources.len());
        for (name, r) in resources {
            let Some(b) = self.bindings.iter().find(|b| b.name == *name) else {
                return Err(FogError::invalid(
                    "descriptor set",
                    format!("{} declares no resource named {name}", self.pipeline.name()),
                ));
            };
            indexed.push((b.binding.index, *r));
        }
        Ok(self.pipeline.descriptor_set(&indexed)?)
    }
}

/// The pipelines of every pass, made on first use: the fixed ones at creation, the
/// variant-specialised ones per variant key, the ray march when it is switched on.
pub(crate) struct Pipelines {
    device: Arc<Device>,
    /// Where the SPIR-V comes from: variants built later use the same modules.
    shaders: ShaderSet,
    built: HashMap<(&'static str, u32), FogPipeline>,
}

impl Pipelines {
    /// Builds every pass that is neither variant-specialised nor the ray march.
    pub(crate) fn new(device: &Arc<Device>, shaders: ShaderSet) -> Result<Pipelines> {
        let mut p = Pipelines { device: device.clone(), shaders, built: HashMap::new() };
        for d in PASSES.iter().filter(|d| d.variant_bits == 0 && d.pass != Pass::RayMarch) {
            p.prepare(d.pass, 0)?;
            if d.switch_bit != 0 {
                p.prepare(d.pass, d.switch_bit)?;
            }
        }
        Ok(p)
    }

    fn key(d: &PassDecl, variant: u32) -> (&'static str, u32) {
        (d.shader, d.key_bits(variant))
    }

    /// Builds `pass`'s pipeline for plan variant `variant` if it is not there yet; returns
    /// what it built: (shader, variant key, milliseconds).
    pub(crate) fn prepare(&mut self, pass: Pass, variant: u32) -> Result<Option<(&'static str, u32, f64)>> {
        let d = declaration(pass)?;
        let key = Self::key(d, variant);
        if self.built.contains_key(&key) {
            return Ok(None);
        }
        let t0 = std::time::Instant::now();
        let p = FogPipeline::new(&self.device, &self.shaders, d, key.1)?;
        self.built.insert(key, p);
        Ok(Some((key.0, key.1, t0.elapsed().as_secs_f64() * 1e3)))
    }

    /// The variant-specialised pipelines of `variant` (density + lighting, apply); returns
    /// what it built, as [`Pipelines::prepare`].
    pub(crate) fn prepare_variant(&mut self, variant: u32) -> Result<Vec<(&'static str, u32, f64)>> {
        let mut built = Vec::new();
        for d in PASSES.iter().filter(|d| d.variant_bits != 0) {
            built.extend(self.prepare(d.pass, variant)?);
        }
        Ok(built)
    }

    /// `pass`'s pipeline for `variant`, if built.
    pub(crate) fn get(&self, pass: Pass, variant: u32) -> Result<&FogPipeline> {
        let d = declaration(pass)?;
        self.built
            .get(&Self::key(d, variant))
            .ok_or_else(|| FogError::invalid("variant", format!("{pass}: pipeline not built")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_compute_pass_is_declared_once_with_a_shader_and_binding_0_is_the_constants() {
        for p in Pass::ALL.into_iter().filter(|p| *p != Pass::FogConstants) {
            assert_eq!(PASSES.iter().filter(|d| d.pass == p).count(), 1, "{p}");
        }
        for d in PASSES {
            let words = brume_shaders::spirv(d.shader).expect("built in");
            let b = brume_vk::spirv::reflect_bindings(&words).expect("reflects");
            assert!(
                b.iter().any(|b| b.name == "fog_constants"
                    && b.binding == brume_vk::Binding::new(0, brume_vk::BindingKind::StorageBuffer)),
                "{}: {b:?}",
                d.shader
            );
        }
    }
}
