//! The froxel volume's settings and its depth slicing.
use crate::{InputError, Result};

/// The history weight temporal reprojection takes by default: after its first 9 frames a
/// cell keeps 0.9 of its history each frame (about 19 frames' worth of nodes).
pub const DEFAULT_TEMPORAL_WEIGHT: f32 = 0.9;

/// Settings of the froxel volume.
#[derive(Clone, Debug, PartialEq)]
pub struct FogSettings {
    /// Froxels across, down and in depth. Default `[160, 90, 64]` (AC4); `[160, 90, 128]`
    /// is AC4's "double resolution".
    pub resolution: [u32; 3],
    /// View depth the volume covers, metres from the camera plane. Default 150.
    pub far: f32,
    /// Concentration `c` of the exponential slice distribution: boundary `k` of `D` sits at
    /// view depth `far · (e^(c·k/D) − 1) / (e^c − 1)`; 0 gives linear slices. Default 4.
    pub depth_concentration: f32,
    /// Sharpness k of the exponential shadow map, 1/m: visibility = e^(k·(occluder −
    /// receiver)) with depths in metres along the sun, so a receiver 1/k metres behind its
    /// occluder still gets e^−1 of the light. Per metre rather than per unit of the
    /// cascade's depth range, so it means the same in every cascade. Default 4.
    pub esm_sharpness: f32,
    /// How the fog reads the sun's cascades. Default [`SunShadowFilter::Pcf`] (measured
    /// sharper on god rays; docs/report.md).
    pub sun_shadow_filter: SunShadowFilter,
    /// How the scatter pass integrates each slice. Default [`Integration::EnergyConserving`].
    pub integration: Integration,
    /// Distance LOD, metres of view depth: cells starting beyond it take one sun node
    /// (one shadow lookup) instead of four and one node per light instead of three.
    /// Default `None`: off (docs/frame-plan.md has what each distance costs in error).
    pub lod_distance: Option<f32>,
    /// Temporal reprojection: the largest weight of the reprojected history, in (0, 1).
    /// On, density + lighting takes ONE node per cell per frame for the sun, each light
    /// and a heterogeneous medium (at a per-frame base-2 Halton offset, rotated per cell)
    /// and frames are averaged — per cell a running mean while its history is young, then
    /// this weight. Default `Some(0.9)` ([`DEFAULT_TEMPORAL_WEIGHT`]). `None`: off, each
    /// frame stands alone with the deterministic nodes (4 for the sun, up to 3 per light,
    /// 4 strata in a heterogeneous cell): what a tool wanting one exact frame sets.
    pub temporal: Option<f32>,
    /// Under temporal reprojection and while the view and the lights hold still, density +
    /// lighting computes half of the froxel columns a frame, in a checkerboard whose parity
    /// alternates, and the temporal pass keeps the other half's history (or, where there is
    /// none, takes their four computed neighbours' mean). Each cell then takes a node every
    /// other frame. A moving view, a changed light, the first frame of a history and any
    /// frame temporal starts afresh compute every column; ignored with temporal off.
    /// Default `true` (docs/temporal.md, "The checkerboard").
    pub checkerboard: bool,
    /// Texels of the extinction volume: a world-space grid, aligned with the sun, over the
    /// froxel frustum, that holds what density noise and fog volumes add to σt and the
    /// optical depth from each texel toward the sun. The sun and the dimmed local lights
    /// read it, so they are dimmed by any medium. Built only when the scene has noise or
    /// volumes and something is dimmed. Default `[64, 64, 64]`.
    pub extinction_volume: [u32; 3],
}

/// The scatter pass's slice integral.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Integration {
    /// S·(1 − e^(−σt·d))/σt per slice (Hillaire 2015): exact for a homogeneous slice at any
    /// stiffness, with the σt → 0 limit S·d evaluated without dividing by zero.
    #[default]
    EnergyConserving,
    /// AC4's Riemann sum, S·d per slice: overshoots once σt·d is no longer small (kept for
    /// the AC4 preset and for comparison in `brume stability` and `brume report`).
    Riemann,
}

/// How the fog filters the sun's shadow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SunShadowFilter {
    /// Bilinear percentage-closer lookup of the raw cascade depths at every sample of a
    /// froxel's segment: no prefilter, no shadow passes.
    #[default]
    Pcf,
    /// Exponential shadow map: 2×2 downsample and 3-tap blur passes, then a bilinear
    /// lookup in the exponential domain (AC4's choice; wider shafts).
    Esm,
}

impl Default for FogSettings {
    fn default() -> Self {
        FogSettings {
            resolution: [160, 90, 64],
            far: 150.0,
            depth_concentration: 4.0,
            esm_sharpness: 4.0,
            sun_shadow_filter: SunShadowFilter::default(),
            integration: Integration::default(),
            lod_distance: None,
            temporal: Some(DEFAULT_TEMPORAL_WEIGHT),
            checkerboard: true,
            extinction_volume: [64, 64, 64],
        }
    }
}

impl FogSettings {
    /// Assassin's Creed IV's own choices (Wronski 2014), as a preset: 160×90×64 froxels
    /// over 100 m (AC4 used 50 to 128 m), AC4's Riemann sum instead of the exact slice
    /// integral, the exponential shadow map for the sun. With it the scene format also
    /// leaves the sun and the lights undimmed by the medium, as AC4 did, and gives the
    /// noise AC4's single octave.
    pub fn ac4() -> FogSettings {
        FogSettings {
            resolution: [160, 90, 64],
            far: 100.0,
            integration: Integration::Riemann,
            sun_shadow_filter: SunShadowFilter::Esm,
            temporal: None,
            ..FogSettings::default()
        }
    }

    /// Rejects what cannot be rendered, naming the field.
    pub fn validate(&self) -> Result<()> {
        for (axis, &n) in ["x", "y", "z"].iter().zip(&self.resolution) {
            if n == 0 || n > 1024 {
                return Err(InputError::invalid(
                    format!("fog.resolution.{axis}"),
                    format!("{n} is outside 1..=1024"),
                ));
            }
        }
        let cells: u64 = self.resolution.iter().map(|&n| n as u64).product();
        if cells > 32 << 20 {
            return Err(InputError::invalid(
                "fog.resolution",
                format!("{cells} froxels is more than 33554432"),
            ));
        }
        if !(self.far.is_finite() && self.far > 0.0 && self.far <= 1.0e5) {
            return Err(InputError::invalid("fog.far", format!("{} is not in (0, 100000] m", self.far)));
        }
        if !(self.depth_concentration.is_finite() && (0.0..=40.0).contains(&self.depth_concentration)) {
            return Err(InputError::invalid(
                "fog.depth_concentration",
                format!("{} is not in [0, 40]", self.depth_concentration),
            ));
        }
        if let Some(d) = self.lod_distance {
            if !(d.is_finite() && d >= 0.0) {
                return Err(InputError::invalid("fog.lod_distance", format!("{d} is not a distance >= 0")));
            }
        }
        if let Some(w) = self.temporal {
            if !(w.is_finite() && w > 0.0 && w < 1.0) {
                return Err(InputError::invalid(
                    "fog.temporal",
                    format!("{w} is not a history weight in (0, 1)"),
                ));
            }
        }
        if let Some(n) = self.extinction_volume.iter().find(|&&n| !(4..=256).contains(&n)) {
            return Err(InputError::invalid(
                "fog.extinction_volume",
                format!("{n} is outside 4..=256 texels"),
            ));
        }
        if !(self.esm_sharpness.is_finite() && self.esm_sharpness > 0.0 && self.esm_sharpness <= 1000.0) {
            return Err(InputError::invalid(
                "fog.esm_sharpness",
                format!("{} is not in (0, 1000] 1/m", self.esm_sharpness),
            ));
        }
        Ok(())
    }
}

/// Largest output width or height, pixels.
pub const MAX_OUTPUT_SIZE: u32 = 16384;

/// Rejects an output size outside 1..=[`MAX_OUTPUT_SIZE`] on either axis.
pub fn check_output_size([w, h]: [u32; 2]) -> Result<()> {
    if w == 0 || h == 0 || w > MAX_OUTPUT_SIZE || h > MAX_OUTPUT_SIZE {
        return Err(InputError::invalid("output_size", format!("{w}x{h} is outside 1..={MAX_OUTPUT_SIZE}")));
    }
    Ok(())
}

/// View depth (m) of slice boundary `k` of `slices` (0 = camera plane, `slices` = `far`);
/// the CPU twin of `slice_boundary_depth` in fog_common.hlsli.
pub fn slice_boundary_depth(settings: &FogSettings, k: f64, slices: u32) -> f64 {
    let w = k / slices as f64;
    let c = settings.depth_concentration as f64;
    if c == 0.0 {
        settings.far as f64 * w
    } else {
        settings.far as f64 * (c * w).exp_m1() / c.exp_m1()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_absurd_values_are_named() {
        FogSettings::default().validate().unwrap();
        let bad = FogSettings { resolution: [0, 90, 64], ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("fog.resolution.x"));
        let bad = FogSettings { far: f32::NAN, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("fog.far"));
        let bad = FogSettings { depth_concentration: -1.0, ..Default::default() };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn slicing_spans_zero_to_far_and_is_concentrated_near() {
        let s = FogSettings::default();
        assert_eq!(slice_boundary_depth(&s, 0.0, 64), 0.0);
        assert!((slice_boundary_depth(&s, 64.0, 64) - 150.0).abs() < 1e-9);
        let first = slice_boundary_depth(&s, 1.0, 64);
        let last = 150.0 - slice_boundary_depth(&s, 63.0, 64);
        assert!(first < 0.3 && last > 5.0, "{first} {last}");
        let linear = FogSettings { depth_concentration: 0.0, ..s };
        assert!((slice_boundary_depth(&linear, 32.0, 64) - 75.0).abs() < 1e-9);
    }
}
