//! The descriptor sets that bind this frame's host images (depth, colour, target, shadow
//! atlases) beside the plugin's own resources. They are kept until the engine says their
//! frame has completed (`FogPlugin::sets_in_flight`, by frame serial). A name here is the shader's variable
//! name; a name the shader does not declare is an error, not a silent gap.
use super::resources::GENERAL;
use super::FogPlugin;
use crate::{FrameInputs, FramePlan, HostImage, Pass, Result};
use brume_vk::{DescriptorSet, Resource};

/// The per-frame sets of the froxel passes.
pub(crate) struct FrameSets {
    pub tiles: DescriptorSet,
    pub downsample: Option<DescriptorSet>,
    pub inject: DescriptorSet,
    /// The sun columns' (when the plan runs them).
    pub sun_columns: Option<DescriptorSet>,
    /// The light paths' (when the plan runs them).
    pub light_paths: Option<DescriptorSet>,
    pub apply: DescriptorSet,
}

fn view(i: &HostImage) -> Resource<'_> {
    Resource::View(i.view, i.layout)
}

impl FogPlugin {
    /// The sets for slot `slot`'s frame with `plan`'s variant; the ESM downsample's only
    /// when the plan runs it.
    pub(super) fn frame_sets(
        &self,
        inputs: &FrameInputs,
        plan: &FramePlan,
        slot: usize,
    ) -> Result<FrameSets> {
        let (use_esm, variant) = (plan.runs(Pass::ShadowDownsample), plan.variant);
        let r = &self.res;
        let constants = Resource::Buffer(&r.slots[slot].constants);
        let stand_in = Resource::Image(&r.stand_in, GENERAL);
        let sun_raw = inputs.sun_atlas.as_ref().map(view).unwrap_or(stand_in);
        let light_atlas = inputs.light_atlas.as_ref().map(view).unwrap_or(stand_in);
        let esm = r.esm.as_ref().map(|e| Resource::Image(&e.a, GENERAL)).unwrap_or(stand_in);
        let downsample = match (use_esm, r.esm.as_ref()) {
            (true, Some(e)) => Some(self.pipelines.get(Pass::ShadowDownsample, 0)?.set(&[
                ("fog_constants", constants),
                ("cascades", sun_raw),
                ("out_esm", Resource::Image(&e.a, GENERAL)),
            ])?),
            _ => None,
        };
        let (v, m) = (&r.volumes, &r.media);
        let inject = self.pipelines.get(Pass::DensityLighting, variant)?.set(&[
            ("fog_constants", constants),
            ("light_table", r.lights.read()),
            ("esm_atlas", esm),
            ("linear_clamp", Resource::Sampler(&r.sampler)),
            ("out_source", Resource::Image(&v.source, GENERAL)),
            ("out_extinction", Resource::Image(&v.extinction, GENERAL)),
            ("light_face_table", r.light_faces.read()),
            ("light_shadow_atlas", light_atlas),
            ("sun_cascades", sun_raw),
            ("bin_counts", r.bins.0.read()),
            ("bin_lights", r.bins.1.read()),
            ("tile_depth", Resource::Image(&r.tile_depth.1, GENERAL)),
            ("fog_volume_table", m.volumes.read()),
            ("density_texels", m.texels.read()),
            ("grid_sigma", Resource::Image(&m.grid.0, GENERAL)),
            ("grid_sun_depth", Resource::Image(&m.grid.1, GENERAL)),
            ("light_paths", r.light_paths.as_ref().map_or(&r.stand_in_buffer, |(t, _)| t).read()),
        ])?;
        let light_paths = match (plan.runs(Pass::LightPaths), r.light_paths.as_ref()) {
            (true, Some((table, _))) => Some(self.pipelines.get(Pass::LightPaths, variant)?.set(&[
                ("fog_constants", constants),
                ("light_table", r.lights.read()),
                ("fog_volume_table", m.volumes.read()),
                ("density_texels", m.texels.read()),
                ("out_light_paths", table.write()),
            ])?),
            _ => None,
        };
        let tiles = self.pipelines.get(Pass::DepthTiles, 0)?.set(&[
            ("fog_constants", constants),
            ("scene_depth", view(&inputs.depth)),
            ("column_depth", Resource::Image(&r.tile_depth.0, GENERAL)),
            ("tile_depth", Resource::Image(&r.tile_depth.1, GENERAL)),
        ])?;
        let sun_columns = if plan.runs(Pass::SunColumns) {
            Some(self.pipelines.get(Pass::SunColumns, variant)?.set(&[
                ("fog_constants", constants),
                ("esm_atlas", esm),
                ("sun_cascades", sun_raw),
                ("tile_depth", Resource::Image(&r.tile_depth.1, GENERAL)),
                ("out_sun_columns", r.sun_columns.as_ref().unwrap_or(&r.stand_in_buffer).write()),
            ])?)
        } else {
            None
        };
        let (s, t) = self.debug_or_stand_ins();
        let blended = self.blended_volumes(plan);
        let apply = self.pipelines.get(Pass::Apply, variant)?.set(&[
            ("fog_constants", constants),
            ("q_volume", Resource::Image(&r.slots[slot].q, GENERAL)),
            ("tau_volume", Resource::Image(&r.slots[slot].tau, GENERAL)),
            ("linear_clamp", Resource::Sampler(&r.sampler)),
            ("scene_depth", view(&inputs.depth)),
            ("scene_color", view(&inputs.color)),
            ("out_final", view(&inputs.target.image)),
            ("out_inscatter", s),
            ("out_transmittance", t),
            // The near lights (fog_near_lights.hlsli): what density + lighting reads of
            // the lights and the medium.
            ("light_table", r.lights.read()),
            ("near_bin_counts", r.bins.0.read()),
            ("near_bin_lights", r.bins.1.read()),
            ("light_face_table", r.light_faces.read()),
            ("light_shadow_atlas", light_atlas),
            ("fog_volume_table", m.volumes.read()),
            ("density_texels", m.texels.read()),
            ("grid_sigma", Resource::Image(&m.grid.0, GENERAL)),
            // The sun edges (fog_sun_edges.hlsli): the sun's shadow and dimming per pixel.
            ("grid_sun_depth", Resource::Image(&m.grid.1, GENERAL)),
            ("esm_atlas", esm),
            ("sun_cascades", sun_raw),
            ("sun_columns", r.sun_columns.as_ref().unwrap_or(&r.stand_in_buffer).read()),
            // The volume edges' local source (fog_volume_edges.hlsli): the frame's J and
            // sigma_t as scatter read them (blended under temporal reprojection).
            ("source_volume", Resource::Image(blended.0, GENERAL)),
            ("extinction_volume", Resource::Image(blended.1, GENERAL)),
        ])?;
        Ok(FrameSets { downsample, inject, sun_columns, light_paths, apply, tiles })
    }

    /// The debug S and T images, or the stand-in where there are none.
    fn debug_or_stand_ins(&self) -> (Resource<'_>, Resource<'_>) {
        match &self.res.debug {
            Some((s, t)) => (Resource::Image(s, GENERAL), Resource::Image(t, GENERAL)),
            None => {
                let stand_in = Resource::Image(&self.res.stand_in, GENERAL);
                (stand_in, stand_in)
            }
        }
    }

    /// The ray march's set for this frame's host images.
    pub(super) fn march_set(
        &self,
        inputs: &FrameInputs,
        use_esm: bool,
        slot: usize,
    ) -> Result<DescriptorSet> {
        let r = &self.res;
        let stand_in = Resource::Image(&r.stand_in, GENERAL);
        let esm = match (use_esm, &r.esm) {
            (true, Some(e)) => Resource::Image(&e.a, GENERAL),
            _ => stand_in,
        };
        let (s, t) = self.debug_or_stand_ins();
        let m = &r.media;
        self.pipelines.get(Pass::RayMarch, 0)?.set(&[
            ("fog_constants", Resource::Buffer(&r.slots[slot].constants)),
            ("lights", r.lights.write()),
            ("esm_atlas", esm),
            ("linear_clamp", Resource::Sampler(&r.sampler)),
            ("light_face_table", r.light_faces.read()),
            ("light_shadow_atlas", inputs.light_atlas.as_ref().map(view).unwrap_or(stand_in)),
            ("sun_cascades", inputs.sun_atlas.as_ref().map(view).unwrap_or(stand_in)),
            ("scene_depth", view(&inputs.depth)),
            ("scene_color", view(&inputs.color)),
            ("out_final", view(&inputs.target.image)),
            ("out_inscatter", s),
            ("out_transmittance", t),
            ("fog_volume_table", m.volumes.read()),
            ("density_texels", m.texels.read()),
            ("grid_sigma", Resource::Image(&m.grid.0, GENERAL)),
            ("grid_sun_depth", Resource::Image(&m.grid.1, GENERAL)),
        ])
    }
}
