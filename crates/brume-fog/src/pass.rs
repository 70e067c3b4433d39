//! The fog's passes by name: one id per pass, which the frame plan lists, the recorder
//! walks, the profiler scopes are named after and the budget tables count. A scope name
//! that is not a pass's is an error where it is read (`Pass::of_scope`), never a pass
//! silently left out.

/// One pass of the fog, in recording order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Pass {
    /// The leading barrier, first-use layout moves and this frame's uploads: constants,
    /// changed light slots, shadow faces, fog volumes and density texels.
    FogConstants,
    /// ESM only: the sun cascades downsampled into the exponential shadow map.
    ShadowDownsample,
    /// ESM only: its horizontal blur.
    ShadowBlurX,
    /// ESM only: its vertical blur.
    ShadowBlurY,
    /// Noise and fog volumes as extra σt on a sun-aligned grid, and its optical depth
    /// toward the sun (something dimmed by them).
    ExtinctionVolume,
    /// Early out: each froxel column's farthest opaque depth, then its 3×3 maximum (two
    /// dispatches, two scopes).
    DepthTiles,
    /// Per-cluster light lists.
    LightBins,
    /// Each light's optical depth through the fog volumes by direction and distance, which
    /// density + lighting reads per light and segment (`V_LIGHT_PATHS`).
    LightPaths,
    /// Per froxel: σt and in-scattered J over its depth segment.
    DensityLighting,
    /// Temporal reprojection: J and σt blended with the reprojected history.
    Temporal,
    /// The front-to-back march of each froxel column.
    Scatter,
    /// The sun's visibility along each froxel column's ray, which the apply's sun edges
    /// read (`V_SUN_EDGES`).
    SunColumns,
    /// Per pixel: the composite `target = surface·T + S`.
    Apply,
    /// The per-pixel ray march that replaces the froxel passes (`FogPlugin::set_ray_march`).
    RayMarch,
}

impl Pass {
    /// Every pass, in recording order.
    pub const ALL: [Pass; 14] = [
        Pass::FogConstants,
        Pass::ShadowDownsample,
        Pass::ShadowBlurX,
        Pass::ShadowBlurY,
        Pass::ExtinctionVolume,
        Pass::DepthTiles,
        Pass::LightBins,
        Pass::LightPaths,
        Pass::DensityLighting,
        Pass::Temporal,
        Pass::Scatter,
        Pass::SunColumns,
        Pass::Apply,
        Pass::RayMarch,
    ];

    /// Its name: in plans, logs, timings.json and budget tables.
    pub const fn name(self) -> &'static str {
        match self {
            Pass::FogConstants => "fog_constants",
            Pass::ShadowDownsample => "shadow_downsample",
            Pass::ShadowBlurX => "shadow_blur_x",
            Pass::ShadowBlurY => "shadow_blur_y",
            Pass::ExtinctionVolume => "extinction_volume",
            Pass::DepthTiles => "depth_tiles",
            Pass::LightBins => "light_bins",
            Pass::LightPaths => "light_paths",
            Pass::DensityLighting => "density_lighting",
            Pass::Temporal => "temporal",
            Pass::Scatter => "scatter",
            Pass::SunColumns => "sun_columns",
            Pass::Apply => "apply",
            Pass::RayMarch => "ray_march",
        }
    }

    /// The profiler scopes it records: its name, and `depth_tiles_dilate` for the early
    /// out's second dispatch.
    pub const fn scopes(self) -> &'static [&'static str] {
        match self {
            Pass::DepthTiles => &["depth_tiles", "depth_tiles_dilate"],
            Pass::FogConstants => &["fog_constants"],
            Pass::ShadowDownsample => &["shadow_downsample"],
            Pass::ShadowBlurX => &["shadow_blur_x"],
            Pass::ShadowBlurY => &["shadow_blur_y"],
            Pass::ExtinctionVolume => &["extinction_volume"],
            Pass::LightBins => &["light_bins"],
            Pass::LightPaths => &["light_paths"],
            Pass::DensityLighting => &["density_lighting"],
            Pass::Temporal => &["temporal"],
            Pass::Scatter => &["scatter"],
            Pass::SunColumns => &["sun_columns"],
            Pass::Apply => &["apply"],
            Pass::RayMarch => &["ray_march"],
        }
    }

    /// The pass named `name`.
    pub fn from_name(name: &str) -> Option<Pass> {
        Pass::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The pass that records the profiler scope `scope`.
    pub fn of_scope(scope: &str) -> Option<Pass> {
        Pass::ALL.into_iter().find(|p| p.scopes().contains(&scope))
    }

    /// Every profiler scope the fog records, in recording order.
    pub fn all_scopes() -> impl Iterator<Item = &'static str> {
        Pass::ALL.into_iter().flat_map(|p| p.scopes().iter().copied())
    }
}

impl std::fmt::Display for Pass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_scopes_are_unique_and_round_trip() {
        for p in Pass::ALL {
            assert_eq!(Pass::from_name(p.name()), Some(p));
            assert_eq!(p.scopes()[0], p.name(), "a pass's first scope is its name");
            for s in p.scopes() {
                assert_eq!(Pass::of_scope(s), Some(p), "{s}");
            }
        }
        let scopes: Vec<_> = Pass::all_scopes().collect();
        let mut unique = scopes.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), scopes.len());
        assert_eq!(Pass::from_name("light_bin"), None, "a typo is no pass");
        assert!(Pass::ALL.windows(2).all(|w| w[0] < w[1]), "ALL is in recording order");
    }
}
