//! The frame plan: which passes run this frame and which shader paths they compile in,
//! each omission with its reason. The density + lighting and apply shaders take the
//! plan's [`FramePlan::variant`] as a specialization constant (`VARIANT` in
//! fog_common.hlsli), so a path the scene does not need is not in the pipeline at all;
//! the plugin builds each variant once and caches it by that key.
use crate::{FogScene, FogSettings, Pass, SunShadowFilter};

/// Sun term (direct sunlight in the fog).
pub const V_SUN: u32 = 1 << 0;
/// Sun shadow lookups (PCF or ESM).
pub const V_SUN_SHADOWS: u32 = 1 << 1;
/// The sun dimmed by the medium on its way in.
pub const V_SUN_DIMMED: u32 = 1 << 2;
/// The local-light loop.
pub const V_LIGHTS: u32 = 1 << 3;
/// Optical depth between each light and each node.
pub const V_LIGHT_DIMMING: u32 = 1 << 4;
/// Light shadow-map lookups.
pub const V_LIGHT_SHADOWS: u32 = 1 << 5;
/// Uniform sky (ambient) term.
pub const V_AMBIENT: u32 = 1 << 6;
/// Medium bounds (vacuum outside).
pub const V_BOUNDED: u32 = 1 << 7;
/// Exponential height falloff of the density.
pub const V_FALLOFF: u32 = 1 << 8;
/// Local lights through per-cluster lists (the `light_bins` pass) instead of one loop
/// over all of them.
pub const V_LIGHT_BINS: u32 = 1 << 9;
/// Cells beyond the farthest opaque depth of their column's neighbourhood are skipped
/// (the `depth_tiles` pass reduces the host's depth).
pub const V_EARLY_OUT: u32 = 1 << 10;
/// The sky's spherical harmonics (bands 1 and 2; band 0 folds into the ambient path).
pub const V_SKY_SH: u32 = 1 << 11;
/// Density noise on the global medium.
pub const V_NOISE: u32 = 1 << 12;
/// Local fog volumes (the loop over this frame's visible ones).
pub const V_VOLUMES: u32 = 1 << 13;
/// The extinction volume: the sun and the dimmed lights see density noise through it.
pub const V_MEDIA_GRID: u32 = 1 << 14;
/// The sun and the dimmed lights see the fog volumes through their chords in closed form
/// (`volumes_depth_along` in fog_media.hlsli).
pub const V_VOLUME_PATHS: u32 = 1 << 18;
/// Each light's near field per pixel, along the pixel's own ray, in the apply pass; the
/// froxels take only the far field (`near_radius` in fog_common.hlsli, docs/light-cores.md).
pub const V_NEAR_LIGHTS: u32 = 1 << 19;
/// The sun's shadow along each pixel's own ray re-weighs the four froxel columns the
/// apply blends where their in-scatter differs: sharp shafts (fog_sun_edges.hlsli,
/// docs/sun-edges.md).
pub const V_SUN_EDGES: u32 = 1 << 20;
/// The volume edges' in-scatter from the froxels' local source per unit extinction, read
/// along each pixel's own ray through the volumes it crosses (fog_volume_edges.hlsli,
/// docs/richer-media.md): the apply reads density + lighting's volumes.
pub const V_VOLUME_SOURCE: u32 = 1 << 21;
/// The closed-form path of density + lighting for cells of the global medium alone. Left
/// out under density noise, which varies every cell: each then takes the heterogeneous
/// path, and the closed form's code, which lavapipe would run masked in every cell, is
/// compiled out (docs/frame-plan.md, "What lavapipe pays for").
pub const V_CLOSED_FORM_CELLS: u32 = 1 << 22;
/// The fog volumes' density textures: some uploaded volume has one. Without it each
/// density evaluation (a chord's quadrature, a stratum's medium) has no trilinear fetch.
pub const V_VOLUME_TEXTURES: u32 = 1 << 23;
/// The sun's shadow through the percentage-closer lookup of the raw cascades
/// (`SunShadowFilter::Pcf`); with `V_SUN_ESM` off, the ESM lookup is compiled out. lavapipe
/// runs both sides of a branch, so a pipeline with both paid for both filters at every
/// sun node (docs/frame-plan.md, "What lavapipe pays for").
pub const V_SUN_PCF: u32 = 1 << 25;
/// The sun's shadow through the filtered exponential shadow map (`SunShadowFilter::Esm`).
pub const V_SUN_ESM: u32 = 1 << 26;
/// The lights' optical depth through the fog volumes from the `light_paths` pass's table,
/// one lookup per light and segment instead of every nearby volume's chord (with
/// `V_VOLUME_PATHS` and `V_LIGHT_DIMMING`, and at most [`LIGHT_PATH_SLOTS`] light slots).
pub const V_LIGHT_PATHS: u32 = 1 << 27;
/// The most light slots the light paths' table holds (2.25 MiB a slot); with more,
/// density and lighting take the volumes' chords (`LIGHT_PATH_DIRS`, `LIGHT_PATH_STEPS`
/// in fog_light_paths.hlsli).
pub const LIGHT_PATH_SLOTS: usize = 16;
/// Not a plan bit: temporal's own switch, on in a frame whose camera moved since the
/// history's (`V_VIEW_MOVED` in fog_common.hlsli). Its two pipelines are both made at
/// creation, so a camera that starts or stops moving builds nothing.
pub const V_VIEW_MOVED: u32 = 1 << 24;
/// The near field's radius in froxel column widths at the light's view depth
/// (`NEAR_COLUMNS` in fog_common.hlsli).
pub const NEAR_COLUMNS: f32 = 5.0;
/// A spot's near field reaches to where its cone is this many columns wide
/// (`NEAR_CONE_ACROSS` in fog_common.hlsli)...
pub const NEAR_CONE_ACROSS: f32 = 32.0;
/// ...and no further than this many columns (`NEAR_SPOT_COLUMNS`).
pub const NEAR_SPOT_COLUMNS: f32 = 40.0;

/// The near field's radius of `l` in column widths: the shader's near_radius.
pub fn near_columns(l: &crate::LocalLight) -> f32 {
    match l.kind {
        crate::LightKind::Spot { outer_angle_deg, .. } => (0.5 * NEAR_CONE_ACROSS
            / outer_angle_deg.to_radians().tan().max(1e-6))
        .clamp(NEAR_COLUMNS, NEAR_SPOT_COLUMNS),
        _ => NEAR_COLUMNS,
    }
}
/// The spot cone: some light slot is a spot (without it every light is a point light,
/// and the cone's test and its buffer loads are compiled out).
pub const V_SPOT_LIGHTS: u32 = 1 << 15;
/// Optical depths that differ between colour channels: the medium's extinction is not
/// grey, or noise or fog volumes can add their own. Without it every transmittance is
/// one `exp` of the red channel's depth (exact: the three channels are equal).
pub const V_CHROMATIC: u32 = 1 << 17;
/// From this many light slots the plan bins them (measured crossover, docs/frame-plan.md).
pub const LIGHT_BIN_CROSSOVER: usize = 2;
/// The apply pass composites the fog; without it, it copies the surface through.
pub const V_APPLY_FOG: u32 = 1 << 16;
/// Every path: what the shaders do without specialization.
pub const V_ALL: u32 = u32::MAX;

/// Names of the variant bits, for logs and timings.json.
pub const VARIANT_NAMES: &[(u32, &str)] = &[
    (V_SUN, "sun"),
    (V_SUN_SHADOWS, "sun_shadows"),
    (V_SUN_DIMMED, "sun_dimmed"),
    (V_LIGHTS, "lights"),
    (V_LIGHT_DIMMING, "light_dimming"),
    (V_LIGHT_SHADOWS, "light_shadows"),
    (V_AMBIENT, "ambient"),
    (V_BOUNDED, "bounded"),
    (V_FALLOFF, "height_falloff"),
    (V_LIGHT_BINS, "light_bins"),
    (V_EARLY_OUT, "early_out"),
    (V_SKY_SH, "sky_sh"),
    (V_NOISE, "noise"),
    (V_VOLUMES, "volumes"),
    (V_MEDIA_GRID, "media_grid"),
    (V_SPOT_LIGHTS, "spot_lights"),
    (V_CHROMATIC, "chromatic_extinction"),
    (V_APPLY_FOG, "apply_fog"),
    (V_VOLUME_PATHS, "volume_paths"),
    (V_NEAR_LIGHTS, "near_lights"),
    (V_SUN_EDGES, "sun_edges"),
    (V_VOLUME_SOURCE, "volume_source"),
    (V_CLOSED_FORM_CELLS, "closed_form_cells"),
    (V_VOLUME_TEXTURES, "volume_textures"),
    (V_SUN_PCF, "sun_pcf"),
    (V_SUN_ESM, "sun_esm"),
    (V_LIGHT_PATHS, "light_paths"),
];

/// Something the plan leaves out, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Omission {
    /// A pass name or a variant name.
    pub what: &'static str,
    /// Why the scene does not need it.
    pub why: String,
}

/// What a plan depends on besides the scene: what the host hands this frame and how the
/// plugin records it. Every variation of the plan is an input here; nothing edits a plan
/// after [`FramePlan::for_scene`] built it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanInputs {
    /// The host handed sun cascades (a non-empty `ShadowCascades` and an atlas) and the
    /// sun casts shadows.
    pub sun_cascades: bool,
    /// Some scene light has shadow faces this frame (and the host handed their atlas).
    pub light_shadow_faces: bool,
    /// The compute phase is recorded apart from the apply (async compute): this frame's
    /// depth does not exist yet when it starts, so there is no early out.
    pub async_compute: bool,
    /// The per-pixel ray march replaces the froxel passes (`FogPlugin::set_ray_march`).
    pub ray_march: bool,
    /// Every pass and path whatever the scene needs (`FogPlugin::force_full_plan`).
    pub full: bool,
    /// The lights' near field switched off (`FogPlugin::set_near_lights`).
    pub no_near_lights: bool,
    /// The sun edges switched off (`FogPlugin::set_sun_edges`).
    pub no_sun_edges: bool,
    /// The light paths' table switched off (`FogPlugin::set_light_paths`).
    pub no_light_paths: bool,
    /// Frames accumulated in the temporal history (0: none yet, or just reset).
    pub history_frames: u32,
}

/// Which passes run and which variant each uses.
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// Passes in recording order: what the recorder records, each once.
    pub passes: Vec<Pass>,
    /// The specialization key of density + lighting and apply (`V_*` bits).
    pub variant: u32,
    /// What was left out, with the reason.
    pub omitted: Vec<Omission>,
    /// This is [`FramePlan::full`]: every path, nothing left out.
    pub full: bool,
}

const ESM_PASSES: [Pass; 3] = [Pass::ShadowDownsample, Pass::ShadowBlurX, Pass::ShadowBlurY];

impl FramePlan {
    /// Every pass and path, and no early out: every cell computed. The reference for
    /// tests, and what `FogPlugin::force_full_plan` records. The ESM passes run with an
    /// ESM sun filter and cascades to filter (`sun_cascades`).
    pub fn full(settings: &FogSettings, sun_cascades: bool) -> FramePlan {
        let mut passes = vec![Pass::FogConstants];
        if sun_cascades && settings.sun_shadow_filter == SunShadowFilter::Esm {
            passes.extend(ESM_PASSES);
        }
        passes.extend([Pass::ExtinctionVolume, Pass::LightBins, Pass::DensityLighting]);
        if settings.temporal.is_some() {
            passes.push(Pass::Temporal);
        }
        passes.extend([Pass::Scatter, Pass::Apply]);
        FramePlan { passes, variant: V_ALL & !V_EARLY_OUT, omitted: Vec::new(), full: true }
    }

    /// The per-pixel ray march's plan: the constants, the ESM filter and the extinction
    /// volume it reads like the froxels do, then the march in place of everything else.
    pub fn ray_march(settings: &FogSettings, sun_cascades: bool) -> FramePlan {
        let mut p = FramePlan::full(settings, sun_cascades);
        p.passes
            .retain(|q| [Pass::FogConstants, Pass::ExtinctionVolume].contains(q) || ESM_PASSES.contains(q));
        p.passes.push(Pass::RayMarch);
        p
    }

    /// The plan for `scene` this frame, given `inputs`.
    pub fn for_scene(scene: &FogScene, settings: &FogSettings, inputs: &PlanInputs) -> FramePlan {
        let mut plan = if inputs.ray_march {
            FramePlan::ray_march(settings, inputs.sun_cascades)
        } else if inputs.full {
            FramePlan::full(settings, inputs.sun_cascades)
        } else {
            FramePlan::reduced(scene, settings, inputs)
        };
        if plan.full {
            // The full plan's apply reads the lights and the sun's cascades too, which the
            // next frame may rewrite: not under async, and not when switched off.
            if inputs.async_compute || inputs.no_near_lights {
                plan.variant &= !V_NEAR_LIGHTS;
            }
            if inputs.async_compute || inputs.no_sun_edges {
                plan.variant &= !V_SUN_EDGES;
            }
            if inputs.async_compute {
                plan.variant &= !V_VOLUME_SOURCE;
            }
        }
        // The full plan takes the light paths' table where it holds every slot; the ray
        // march, which has no density + lighting, never does.
        if plan.full
            && (scene.lights.len() > LIGHT_PATH_SLOTS
                || !plan.runs(Pass::DensityLighting)
                || inputs.no_light_paths)
        {
            plan.variant &= !V_LIGHT_PATHS;
        }
        if plan.variant & V_LIGHT_PATHS != 0 {
            if let Some(i) = plan.passes.iter().position(|p| *p == Pass::DensityLighting) {
                plan.passes.insert(i, Pass::LightPaths);
            }
        }
        // The sun edges read the sun columns' table, made in the compute phase.
        if plan.variant & V_SUN_EDGES != 0 {
            if let Some(i) = plan.passes.iter().position(|p| *p == Pass::Apply) {
                plan.passes.insert(i, Pass::SunColumns);
            }
        }
        if plan.runs(Pass::Temporal) && inputs.history_frames == 0 {
            plan.omitted.push(Omission {
                what: "reprojection",
                why: "no valid history yet: this frame starts it".into(),
            });
        }
        plan
    }

    /// Whether the plan records `pass`.
    pub fn runs(&self, pass: Pass) -> bool {
        self.passes.contains(&pass)
    }

    /// Only what `scene` needs, each omission with its reason.
    fn reduced(scene: &FogScene, settings: &FogSettings, inputs: &PlanInputs) -> FramePlan {
        let mut v = 0u32;
        let mut omitted = Vec::new();
        let mut omit = |what: &'static str, why: &str| omitted.push(Omission { what, why: why.to_string() });
        let m = &scene.medium;
        // The volumes in view first, then those between the view and the sun.
        let selection = crate::media::select(scene, true).0;
        let in_view = &selection.indices[..selection.visible];
        let volumes_on = !in_view.is_empty();
        let fog = m.extinction().max_element() > 0.0 || volumes_on;
        if !fog {
            omit("density_lighting", "no medium: sigma_t is 0 everywhere");
            omit("scatter", "no medium");
            omit("apply_fog", "no medium: apply copies the surface through");
            return FramePlan {
                passes: vec![Pass::FogConstants, Pass::Apply],
                variant: 0,
                omitted,
                full: false,
            };
        }
        v |= V_APPLY_FOG;
        let scatters = m.scattering.max_element() > 0.0
            || in_view.iter().any(|&i| scene.volumes[i].scattering.max_element() > 0.0);
        let noise_on = m.noise.is_on() && m.extinction().max_element() > 0.0;
        if noise_on {
            v |= V_NOISE;
            omit("closed_form_cells", "density noise varies every cell: each takes the heterogeneous path");
        } else {
            v |= V_CLOSED_FORM_CELLS;
            omit("noise", "no density noise");
        }
        if volumes_on {
            v |= V_VOLUMES;
            if inputs.async_compute {
                // The next frame's density + lighting rewrites its volumes while this
                // frame's apply would read them (docs/async-compute.md).
                omit("volume_source", "async compute: the apply cannot read density + lighting's volumes");
            } else {
                v |= V_VOLUME_SOURCE;
            }
        } else if scene.volumes.is_empty() {
            omit("volumes", "no fog volumes");
        } else {
            omit("volumes", "every fog volume is outside the view");
        }
        match &scene.sun {
            None => omit("sun", "no sun"),
            Some(s) if s.illuminance.max_element() <= 0.0 => omit("sun", "sun illuminance is 0"),
            Some(_) if !scatters => omit("sun", "the medium only absorbs"),
            Some(s) => {
                v |= V_SUN;
                if s.shadows && inputs.sun_cascades {
                    v |= V_SUN_SHADOWS;
                    v |= match settings.sun_shadow_filter {
                        SunShadowFilter::Pcf => V_SUN_PCF,
                        SunShadowFilter::Esm => V_SUN_ESM,
                    };
                    if inputs.async_compute {
                        // The next frame's shadows pass may rewrite the cascades while this
                        // frame's apply reads them (docs/async-compute.md).
                        omit("sun_edges", "async compute: the apply cannot read the sun's cascades");
                    } else if inputs.no_sun_edges {
                        omit("sun_edges", "switched off (FogPlugin::set_sun_edges)");
                    } else {
                        v |= V_SUN_EDGES;
                    }
                } else if s.shadows {
                    omit("sun_shadows", "no cascades: nothing casts a shadow");
                } else {
                    omit("sun_shadows", "the sun casts no shadows");
                }
                if s.dimmed_by_medium {
                    v |= V_SUN_DIMMED;
                } else {
                    omit("sun_dimmed", "the sun is not dimmed by the medium");
                }
            }
        }
        let volume = ViewVolume::new(scene, settings);
        let lights: Vec<_> = scene.lights.iter().filter(|l| volume.touches(l)).collect();
        if lights.is_empty() || !scatters {
            omit("lights", "no atmosphere light reaches the volume");
        } else {
            v |= V_LIGHTS;
            if lights.iter().any(|l| l.dimmed_by_medium) {
                v |= V_LIGHT_DIMMING;
            } else {
                omit("light_dimming", "no light is dimmed by the medium");
            }
            // The light buffer holds every slot of scene.lights (those outside the view
            // too): binning is what skips them per cluster.
            if scene.lights.len() >= LIGHT_BIN_CROSSOVER {
                v |= V_LIGHT_BINS;
            } else {
                omit("light_bins", "fewer light slots than the binning crossover: one plain loop");
            }
            // Every slot, not only those in view: without binning the loop visits them all.
            if scene.lights.iter().any(|l| matches!(l.kind, crate::LightKind::Spot { .. })) {
                v |= V_SPOT_LIGHTS;
            } else {
                omit("spot_lights", "no light is a spot");
            }
            if lights.iter().any(|l| l.shadows) && inputs.light_shadow_faces {
                v |= V_LIGHT_SHADOWS;
            } else {
                omit("light_shadows", "no light has a shadow map");
            }
            let near = lights.iter().any(|l| volume.near_field_touches(l, settings.resolution[0]));
            if inputs.async_compute {
                // The apply would read the light table, the shadow faces and the fog
                // volumes while the next frame's compute phase may be rewriting them.
                omit("near_lights", "async compute: the apply cannot read the light table");
            } else if inputs.no_near_lights {
                omit("near_lights", "switched off (FogPlugin::set_near_lights)");
            } else if near {
                v |= V_NEAR_LIGHTS;
            } else {
                omit("near_lights", "no light's near field is in view");
            }
        }
        // Noise or volumes anywhere that can shade the view (those toward the sun too).
        let shading = noise_on || !selection.indices.is_empty();
        let sigma_t = m.extinction();
        if shading || sigma_t.x != sigma_t.y || sigma_t.x != sigma_t.z {
            v |= V_CHROMATIC;
        } else {
            omit("chromatic_extinction", "grey extinction and no noise or volume: one exp per transmittance");
        }
        let dimmed = v & (V_SUN_DIMMED | V_LIGHT_DIMMING) != 0;
        if noise_on && dimmed {
            v |= V_MEDIA_GRID;
        } else if !noise_on {
            omit("extinction_volume", "no density noise to dim the sun or lights through");
        } else {
            omit("extinction_volume", "neither the sun nor a light is dimmed by the medium");
        }
        if selection.indices.iter().any(|&i| scene.volumes[i].density.is_some()) {
            v |= V_VOLUME_TEXTURES;
        } else if !selection.indices.is_empty() {
            omit("volume_textures", "no fog volume has a density texture");
        }
        if !selection.indices.is_empty() && dimmed {
            v |= V_VOLUME_PATHS;
        } else if selection.indices.is_empty() {
            omit("volume_paths", "no fog volume in view or between it and the sun");
        } else {
            omit("volume_paths", "neither the sun nor a light is dimmed by the medium");
        }
        if v & V_VOLUME_PATHS != 0 && v & V_LIGHT_DIMMING != 0 {
            if inputs.no_light_paths {
                omit("light_paths", "switched off (FogPlugin::set_light_paths)");
            } else if scene.lights.len() <= LIGHT_PATH_SLOTS {
                v |= V_LIGHT_PATHS;
            } else {
                omit("light_paths", "more light slots than its table holds: the volumes' chords per cell");
            }
        } else {
            omit("light_paths", "no dimmed light's path crosses a fog volume");
        }
        if scene.ambient.max_element() > 0.0 && scatters {
            v |= V_AMBIENT;
        } else {
            omit("ambient", "ambient radiance is 0");
        }
        if scene.sky_sh.iter().any(|c| *c != glam::Vec3::ZERO) && scatters {
            v |= V_SKY_SH;
        } else {
            omit("sky_sh", "no sky spherical harmonics");
        }
        if m.bounds.is_some() {
            v |= V_BOUNDED;
        } else {
            omit("bounded", "the medium is unbounded");
        }
        if m.height_falloff != 0.0 {
            v |= V_FALLOFF;
        } else {
            omit("height_falloff", "no height falloff");
        }
        // Early out (the host always hands its depth): on lavapipe a cell costs about as
        // much as the tile-depth load and the two stores that skipping it still needs, so
        // it pays only where cells are expensive: lights or shadow lookups.
        // Under temporal reprojection a skipped cell is marked so in the history (coverage
        // 0): the reprojection averages over computed cells only, and a cell that comes
        // into view starts its own history (fog_temporal.cs).
        if v & (V_LIGHTS | V_SUN_SHADOWS | V_LIGHT_SHADOWS) != 0 {
            if inputs.async_compute {
                omit(
                    "early_out",
                    "async compute: this frame's depth is not ready when the compute phase starts",
                );
            } else {
                v |= V_EARLY_OUT;
            }
        } else {
            omit("early_out", "cells are cheap here: skipping one costs as much as computing it");
        }
        let mut passes = vec![Pass::FogConstants];
        let esm = v & V_SUN_SHADOWS != 0 && settings.sun_shadow_filter == SunShadowFilter::Esm;
        if esm {
            passes.extend(ESM_PASSES);
        } else {
            omit(
                "shadow_downsample",
                if v & V_SUN_SHADOWS == 0 { "no sun shadows" } else { "PCF reads the raw cascades" },
            );
        }
        if v & V_MEDIA_GRID != 0 {
            passes.push(Pass::ExtinctionVolume);
        }
        if v & V_EARLY_OUT != 0 {
            passes.push(Pass::DepthTiles);
        }
        // The light bins also list each column's near lights (the apply reads those).
        if v & (V_LIGHT_BINS | V_NEAR_LIGHTS) != 0 {
            passes.push(Pass::LightBins);
        }
        passes.push(Pass::DensityLighting);
        if settings.temporal.is_some() {
            passes.push(Pass::Temporal);
        } else {
            omit("temporal", "temporal reprojection is off");
        }
        passes.extend([Pass::Scatter, Pass::Apply]);
        FramePlan { passes, variant: v, omitted, full: false }
    }

    /// The names of the variant bits that are on.
    pub fn variant_names(&self) -> Vec<&'static str> {
        VARIANT_NAMES.iter().filter(|(bit, _)| self.variant & bit != 0).map(|(_, n)| *n).collect()
    }
}

/// The view frustum out to the fog range, as planes (inward normals through the eye, and
/// the fog range), for culling lights by their range sphere.
#[derive(Clone, Debug)]
pub struct ViewVolume {
    eye: glam::Vec3,
    fwd: glam::Vec3,
    sides: [glam::Vec3; 4],
    far: f32,
    /// The near plane (m) and tan(fov_x / 2), for the lights' near fields.
    near: f32,
    tan_x: f32,
}

impl ViewVolume {
    /// The volume `scene`'s camera sees out to `settings.far`.
    pub fn new(scene: &FogScene, settings: &FogSettings) -> ViewVolume {
        let c = &scene.camera;
        let (right, up, fwd) = c.basis();
        let (tx, ty) = c.tan_half_fov();
        let (ox, oy) = (c.offset[0], c.offset[1]);
        let side = |axis: glam::Vec3, other: glam::Vec3, t: f32, o: f32, sign: f32| {
            let edge = fwd + axis * (o + sign * t);
            let n = other.cross(edge).normalize_or_zero();
            if n.dot(fwd + axis * o) < 0.0 {
                -n
            } else {
                n
            }
        };
        ViewVolume {
            eye: c.position,
            fwd,
            sides: [
                side(right, up, tx, ox, 1.0),
                side(right, up, tx, ox, -1.0),
                side(up, right, ty, oy, 1.0),
                side(up, right, ty, oy, -1.0),
            ],
            far: settings.far,
            near: c.near,
            tan_x: tx,
        }
    }

    /// Whether a light lights the fog and its near field (the sphere of [`near_columns`]
    /// froxel column widths at its view depth, of `columns` across) reaches this volume.
    pub fn near_field_touches(&self, l: &crate::LocalLight, columns: u32) -> bool {
        if !l.lights_fog() {
            return false;
        }
        let p = l.position - self.eye;
        let z = p.dot(self.fwd);
        // The shader's near_radius: the near plane's column width for a light behind it.
        let radius = near_columns(l) * 2.0 * z.max(self.near) * self.tan_x / columns.max(1) as f32;
        z > -radius && z < self.far + radius && self.sides.iter().all(|n| p.dot(*n) > -radius)
    }

    /// Whether a light lights the fog and its range sphere reaches this volume (lights
    /// without a range always do).
    pub fn touches(&self, l: &crate::LocalLight) -> bool {
        if !l.lights_fog() {
            return false;
        }
        let Some(range) = l.range else { return true };
        let p = l.position - self.eye;
        let z = p.dot(self.fwd);
        z > -range && z < self.far + range && self.sides.iter().all(|n| p.dot(*n) > -range)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Aabb, LocalLight, Medium, Sun};
    use glam::Vec3;

    /// A medium and nothing else; temporal off, so each plan lists only the scene's passes
    /// (the temporal ones are checked on their own).
    fn fog() -> FogScene {
        let mut s = FogScene {
            medium: Medium { scattering: Vec3::splat(0.02), ..Default::default() },
            ..Default::default()
        };
        s.settings.temporal = None;
        s
    }

    fn plan(s: &FogScene, cascades: bool) -> FramePlan {
        FramePlan::for_scene(
            s,
            &s.settings,
            &PlanInputs {
                sun_cascades: cascades,
                light_shadow_faces: true,
                history_frames: 1,
                ..Default::default()
            },
        )
    }

    #[test]
    fn the_variant_bits_match_fog_common_hlsli() {
        let hlsl = include_str!("../../../shaders_hlsl/include/fog_common.hlsli");
        let bit = |name: &str| -> u32 {
            let line = hlsl
                .lines()
                .find(|l| l.split_whitespace().nth(1) == Some(name) && l.starts_with("#define"))
                .unwrap_or_else(|| panic!("{name} not defined in fog_common.hlsli"));
            line.split_whitespace()
                .nth(2)
                .and_then(|v| v.trim_end_matches('u').parse().ok())
                .expect("a number")
        };
        for (name, value) in [
            ("V_SUN", V_SUN),
            ("V_SUN_SHADOWS", V_SUN_SHADOWS),
            ("V_SUN_DIMMED", V_SUN_DIMMED),
            ("V_LIGHTS", V_LIGHTS),
            ("V_LIGHT_DIMMING", V_LIGHT_DIMMING),
            ("V_LIGHT_SHADOWS", V_LIGHT_SHADOWS),
            ("V_AMBIENT", V_AMBIENT),
            ("V_BOUNDED", V_BOUNDED),
            ("V_FALLOFF", V_FALLOFF),
            ("V_SKY_SH", V_SKY_SH),
            ("V_NOISE", V_NOISE),
            ("V_VOLUMES", V_VOLUMES),
            ("V_MEDIA_GRID", V_MEDIA_GRID),
            ("V_SPOT_LIGHTS", V_SPOT_LIGHTS),
            ("V_CHROMATIC", V_CHROMATIC),
            ("V_LIGHT_BINS", V_LIGHT_BINS),
            ("V_EARLY_OUT", V_EARLY_OUT),
            ("V_APPLY_FOG", V_APPLY_FOG),
            ("V_VOLUME_PATHS", V_VOLUME_PATHS),
            ("V_NEAR_LIGHTS", V_NEAR_LIGHTS),
            ("V_SUN_EDGES", V_SUN_EDGES),
            ("V_VOLUME_SOURCE", V_VOLUME_SOURCE),
            ("V_CLOSED_FORM_CELLS", V_CLOSED_FORM_CELLS),
            ("V_VOLUME_TEXTURES", V_VOLUME_TEXTURES),
            ("V_VIEW_MOVED", V_VIEW_MOVED),
            ("V_SUN_PCF", V_SUN_PCF),
            ("V_SUN_ESM", V_SUN_ESM),
            ("V_LIGHT_PATHS", V_LIGHT_PATHS),
        ] {
            assert_eq!(bit(name), value, "{name}");
        }
        let define = |name: &str| {
            hlsl.lines()
                .find_map(|l| l.strip_prefix(&format!("#define {name} ")))
                .and_then(|v| v.trim().parse::<f32>().ok())
        };
        assert_eq!(define("NEAR_COLUMNS"), Some(NEAR_COLUMNS), "NEAR_COLUMNS in fog_common.hlsli");
        assert_eq!(define("NEAR_CONE_ACROSS"), Some(NEAR_CONE_ACROSS));
        assert_eq!(define("NEAR_SPOT_COLUMNS"), Some(NEAR_SPOT_COLUMNS));
    }

    #[test]
    fn a_light_gets_its_near_field_only_where_it_is_in_view_and_not_under_async() {
        let mut s = fog();
        s.camera.look_at = Vec3::new(0.0, 0.0, -1.0);
        s.lights.push(LocalLight {
            position: Vec3::new(0.0, 0.0, -5.0),
            range: Some(30.0),
            ..Default::default()
        });
        assert_ne!(plan(&s, false).variant & V_NEAR_LIGHTS, 0);
        // Behind the camera: its range still reaches the view, its near field does not.
        s.lights[0].position = Vec3::new(0.0, 0.0, 5.0);
        let behind = plan(&s, false);
        assert_ne!(behind.variant & V_LIGHTS, 0);
        assert_eq!(behind.variant & V_NEAR_LIGHTS, 0);
        assert!(behind.omitted.iter().any(|o| o.what == "near_lights" && o.why.contains("in view")));
        s.lights[0].position = Vec3::new(0.0, 0.0, -5.0);
        let inputs = PlanInputs { async_compute: true, history_frames: 1, ..Default::default() };
        let a = FramePlan::for_scene(&s, &s.settings, &inputs);
        assert_eq!(a.variant & V_NEAR_LIGHTS, 0);
        assert!(a.omitted.iter().any(|o| o.what == "near_lights" && o.why.contains("async")));
    }

    #[test]
    fn an_empty_scene_runs_no_fog_pass_and_apply_copies() {
        let p = plan(&FogScene::default(), false);
        assert_eq!(p.passes, [Pass::FogConstants, Pass::Apply]);
        assert_eq!(p.variant, 0);
        assert!(p.omitted.iter().any(|o| o.what == "density_lighting"));
    }

    #[test]
    fn a_sun_without_shadows_runs_no_shadow_pass_and_no_light_loop() {
        let mut s = fog();
        s.sun = Some(Sun { shadows: false, dimmed_by_medium: false, ..Default::default() });
        s.settings.sun_shadow_filter = SunShadowFilter::Esm;
        let p = plan(&s, true);
        assert_eq!(p.passes, [Pass::FogConstants, Pass::DensityLighting, Pass::Scatter, Pass::Apply]);
        assert_eq!(p.variant_names(), ["sun", "apply_fog", "closed_form_cells"]);
        for what in ["sun_shadows", "lights", "ambient", "shadow_downsample", "bounded", "height_falloff"] {
            assert!(p.omitted.iter().any(|o| o.what == what), "{what} not omitted: {:?}", p.omitted);
        }
    }

    #[test]
    fn a_shadowed_sun_with_esm_runs_the_esm_passes_and_pcf_does_not() {
        let mut s = fog();
        s.sun = Some(Sun::default());
        s.settings.sun_shadow_filter = SunShadowFilter::Esm;
        let p = plan(&s, true);
        assert_eq!(p.passes[1..4], ESM_PASSES);
        assert_eq!(
            p.variant_names(),
            [
                "sun",
                "sun_shadows",
                "sun_dimmed",
                "early_out",
                "apply_fog",
                "sun_edges",
                "closed_form_cells",
                "sun_esm"
            ]
        );
        // One filter compiled in, the one the settings pick.
        assert_eq!(plan(&s, true).variant & V_SUN_PCF, 0);
        s.settings.sun_shadow_filter = SunShadowFilter::Pcf;
        assert_eq!(plan(&s, true).variant & (V_SUN_PCF | V_SUN_ESM), V_SUN_PCF);
        // The sun edges' table of the columns' visibility comes right before the apply.
        assert_eq!(
            plan(&s, true).passes,
            [
                Pass::FogConstants,
                Pass::DepthTiles,
                Pass::DensityLighting,
                Pass::Scatter,
                Pass::SunColumns,
                Pass::Apply
            ]
        );
        // Without them, no table.
        let off = FramePlan::for_scene(
            &s,
            &s.settings,
            &PlanInputs { sun_cascades: true, no_sun_edges: true, history_frames: 1, ..Default::default() },
        );
        assert!(!off.runs(Pass::SunColumns) && off.runs(Pass::Apply));
        // No cascades (nothing casts shadows): no shadow path at all.
        assert_eq!(plan(&s, false).variant & V_SUN_SHADOWS, 0);
    }

    #[test]
    fn lights_only_and_everything() {
        let mut s = fog();
        s.camera.look_at = Vec3::new(0.0, 0.0, -1.0);
        s.lights.push(LocalLight {
            position: Vec3::new(0.0, 0.0, -5.0),
            range: Some(3.0),
            ..Default::default()
        });
        let p = plan(&s, false);
        assert_eq!(
            p.variant_names(),
            ["lights", "light_dimming", "early_out", "apply_fog", "near_lights", "closed_form_cells"]
        );
        // A light behind the camera, out of its range of the frustum, is culled.
        s.lights[0].position = Vec3::new(0.0, 0.0, 10.0);
        assert_eq!(plan(&s, false).variant & V_LIGHTS, 0);
        s.lights[0].position = Vec3::new(0.0, 0.0, -5.0);
        s.lights[0].shadows = true;
        s.sun = Some(Sun::default());
        s.ambient = Vec3::splat(0.1);
        s.medium.bounds = Some(Aabb { min: Vec3::splat(-10.0), max: Vec3::splat(10.0) });
        s.medium.height_falloff = 0.1;
        s.sky_sh[2] = Vec3::splat(0.05);
        s.medium.noise.amplitude = 0.5;
        s.volumes.push(crate::FogVolume { center: Vec3::new(0.0, 0.0, -5.0), ..Default::default() });
        let p = plan(&s, true);
        assert_eq!(
            p.variant,
            VARIANT_NAMES.iter().fold(0, |a, (b, _)| a | b)
                & !V_LIGHT_BINS
                & !V_SPOT_LIGHTS
                & !V_CLOSED_FORM_CELLS
                & !V_VOLUME_TEXTURES
                & !V_SUN_ESM
        );
        // Noise varies every cell: none takes the closed forms.
        assert!(p.omitted.iter().any(|o| o.what == "closed_form_cells"));
        // A spot among the slots compiles the cone in.
        s.lights[0].kind =
            crate::LightKind::Spot { direction: Vec3::NEG_Z, inner_angle_deg: 10.0, outer_angle_deg: 20.0 };
        assert!(plan(&s, true).variant & V_SPOT_LIGHTS != 0);
        assert_eq!(
            FramePlan::full(&s.settings, true).variant & V_EARLY_OUT,
            0,
            "the full plan computes every cell"
        );
        // Many lights: binned, with its own pass.
        for k in 0..LIGHT_BIN_CROSSOVER {
            s.lights.push(LocalLight {
                position: Vec3::new(k as f32, 0.0, -6.0),
                range: Some(2.0),
                ..Default::default()
            });
        }
        let p = plan(&s, true);
        assert!(p.variant & V_LIGHT_BINS != 0 && p.runs(Pass::LightBins));
        assert!(
            p.omitted.iter().all(|o| [
                "shadow_downsample",
                "light_bins",
                "temporal",
                "spot_lights",
                "closed_form_cells",
                "volume_textures"
            ]
            .contains(&o.what)),
            "{:?}",
            p.omitted
        );
    }

    #[test]
    fn the_light_paths_table_runs_for_dimmed_lights_through_fog_volumes_and_at_most_its_slots() {
        let mut s = fog();
        s.camera.look_at = Vec3::new(0.0, 0.0, -1.0);
        s.lights.push(LocalLight {
            position: Vec3::new(0.0, 0.0, -5.0),
            range: Some(8.0),
            ..Default::default()
        });
        // No fog volume: nothing to tabulate.
        assert!(!plan(&s, false).runs(Pass::LightPaths));
        s.volumes.push(crate::FogVolume { center: Vec3::new(0.0, 0.0, -5.0), ..Default::default() });
        let p = plan(&s, false);
        assert!(p.variant & V_LIGHT_PATHS != 0);
        let at = |p: &FramePlan, pass| p.passes.iter().position(|q| *q == pass);
        assert_eq!(at(&p, Pass::LightPaths).map(|i| i + 1), at(&p, Pass::DensityLighting), "right before it");
        // A light the medium does not dim has no path to tabulate.
        s.lights[0].dimmed_by_medium = false;
        let p = plan(&s, false);
        assert!(!p.runs(Pass::LightPaths) && p.omitted.iter().any(|o| o.what == "light_paths"));
        s.lights[0].dimmed_by_medium = true;
        // Switched off, and more slots than the table holds: the chords per cell.
        let off =
            FramePlan::for_scene(&s, &s.settings, &PlanInputs { no_light_paths: true, ..Default::default() });
        assert!(!off.runs(Pass::LightPaths) && off.variant & V_LIGHT_PATHS == 0);
        let full = |s: &FogScene| {
            FramePlan::for_scene(s, &s.settings, &PlanInputs { full: true, ..Default::default() })
        };
        assert!(full(&s).runs(Pass::LightPaths) && full(&s).variant & V_LIGHT_PATHS != 0);
        while s.lights.len() <= LIGHT_PATH_SLOTS {
            s.lights.push(LocalLight {
                position: Vec3::new(0.0, 1.0, -5.0),
                range: Some(1.0),
                ..Default::default()
            });
        }
        let p = plan(&s, false);
        assert!(!p.runs(Pass::LightPaths) && p.variant & V_LIGHT_PATHS == 0, "{:?}", p.omitted);
        assert!(!full(&s).runs(Pass::LightPaths) && full(&s).variant & V_LIGHT_PATHS == 0);
        // The ray march has no density + lighting to read a table.
        let march =
            FramePlan::for_scene(&s, &s.settings, &PlanInputs { ray_march: true, ..Default::default() });
        assert!(!march.runs(Pass::LightPaths) && march.variant & V_LIGHT_PATHS == 0);
    }

    #[test]
    fn noise_and_density_textures_decide_their_cell_code() {
        let mut s = fog();
        s.volumes.push(crate::FogVolume { center: Vec3::new(0.0, 0.0, -5.0), ..Default::default() });
        let p = plan(&s, false);
        // A plain volume: no texture fetch; cells it does not touch keep the closed forms.
        assert_eq!(p.variant & (V_VOLUME_TEXTURES | V_CLOSED_FORM_CELLS), V_CLOSED_FORM_CELLS);
        assert!(p.omitted.iter().any(|o| o.what == "volume_textures"));
        s.volumes[0].density =
            Some(std::sync::Arc::new(crate::DensityTexture { size: [2, 2, 2], texels: vec![1.0; 8] }));
        assert!(plan(&s, false).variant & V_VOLUME_TEXTURES != 0);
        // Noise varies every cell: the closed form is compiled out, and the full plan keeps it.
        s.medium.noise.amplitude = 0.5;
        let p = plan(&s, false);
        assert_eq!(p.variant & V_CLOSED_FORM_CELLS, 0);
        assert!(p.omitted.iter().any(|o| o.what == "closed_form_cells"));
        assert!(FramePlan::full(&s.settings, true).variant & V_CLOSED_FORM_CELLS != 0);
    }

    #[test]
    fn async_march_full_and_history_are_inputs_not_edits() {
        let mut s = fog();
        s.sun = Some(Sun::default());
        s.settings.sun_shadow_filter = SunShadowFilter::Esm;
        s.volumes.push(crate::FogVolume { center: Vec3::new(0.0, 0.0, -5.0), ..Default::default() });
        let at = |inputs: PlanInputs| FramePlan::for_scene(&s, &s.settings, &inputs);
        let base = PlanInputs { sun_cascades: true, history_frames: 1, ..Default::default() };
        assert!(at(base).runs(Pass::DepthTiles));
        let a = at(PlanInputs { async_compute: true, ..base });
        assert!(!a.runs(Pass::DepthTiles) && a.variant & V_EARLY_OUT == 0);
        assert!(a.omitted.iter().any(|o| o.what == "early_out" && o.why.contains("async")));
        // Nor the sun edges: the next frame's shadows may rewrite the cascades the apply reads.
        assert!(at(base).variant & V_SUN_EDGES != 0 && a.variant & V_SUN_EDGES == 0);
        assert!(a.omitted.iter().any(|o| o.what == "sun_edges" && o.why.contains("async")));
        let off = at(PlanInputs { no_sun_edges: true, ..base });
        assert!(off.variant & V_SUN_EDGES == 0 && off.omitted.iter().any(|o| o.what == "sun_edges"));
        for inputs in [
            PlanInputs { full: true, async_compute: true, ..base },
            PlanInputs { full: true, no_sun_edges: true, ..base },
        ] {
            assert_eq!(at(inputs).variant & V_SUN_EDGES, 0, "{inputs:?}");
        }
        // Nor the volumes' local source: the next frame's density + lighting rewrites it.
        assert!(at(base).variant & V_VOLUME_SOURCE != 0 && a.variant & V_VOLUMES != 0);
        assert_eq!(a.variant & V_VOLUME_SOURCE, 0);
        assert!(a.omitted.iter().any(|o| o.what == "volume_source" && o.why.contains("async")));
        let full_async = at(PlanInputs { full: true, async_compute: true, ..base });
        assert_eq!(full_async.variant & V_VOLUME_SOURCE, 0);
        let m = at(PlanInputs { ray_march: true, ..base });
        assert_eq!(
            m.passes,
            [
                Pass::FogConstants,
                Pass::ShadowDownsample,
                Pass::ShadowBlurX,
                Pass::ShadowBlurY,
                Pass::ExtinctionVolume,
                Pass::RayMarch
            ]
        );
        // Without cascades there is nothing for the ESM passes to filter, full or march.
        let f = at(PlanInputs { full: true, sun_cascades: false, ..base });
        assert!(f.full && !f.runs(Pass::ShadowDownsample) && f.runs(Pass::Apply));
        s.settings.temporal = Some(0.9);
        let young = |frames| {
            FramePlan::for_scene(&s, &s.settings, &PlanInputs { history_frames: frames, ..base })
                .omitted
                .iter()
                .any(|o| o.what == "reprojection")
        };
        assert!(young(0) && !young(3));
        // Temporal keeps the early out: skipped cells are marked in the history.
        let t = FramePlan::for_scene(&s, &s.settings, &base);
        assert!(t.runs(Pass::Temporal) && t.runs(Pass::DepthTiles) && t.variant & V_EARLY_OUT != 0);
        assert!(FogSettings::default().temporal.is_some(), "temporal is on by default");
    }
}
