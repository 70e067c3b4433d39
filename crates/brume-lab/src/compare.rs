//! `brume compare`: error statistics between two renders' S and T.
use crate::image_io::{read_exr, write_png, RgbImage};
use crate::{LabError, Result};
use std::path::Path;

/// Statistics of image A against image B (the reference).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stats {
    /// RMS of A − B over all pixels and channels, divided by the mean of B.
    pub relative_rmse: f64,
    /// mean(A) / mean(B): 1 is unbiased.
    pub mean_ratio: f64,
    /// 99th percentile of |A − B|.
    pub p99_abs: f64,
    /// Maximum of |A − B|.
    pub max_abs: f64,
    /// RMS of A − B over all pixels and channels (absolute).
    pub rmse: f64,
    /// Fraction of the pixels with a channel off by more than [`OFF_BY`] (absolute).
    pub off_fraction: f64,
}

/// What [`Stats::off_fraction`] counts: a channel off by more than this (T's target in
/// "Truth in the hard places": ≤ 0.3% of the pixels).
pub const OFF_BY: f64 = 0.02;

/// Compares A against B; they must have the same size.
pub fn stats(a: &RgbImage, b: &RgbImage) -> Result<Stats> {
    stats_where(a, b, None)
}

/// Compares A against B over the pixels where `keep` is true (all when `None`).
pub fn stats_where(a: &RgbImage, b: &RgbImage, keep: Option<&[bool]>) -> Result<Stats> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(LabError::Usage(format!(
            "sizes differ: {}x{} vs {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let mut diffs: Vec<f64> = Vec::with_capacity(a.pixels.len() * 3);
    let (mut sq, mut sum_a, mut sum_b) = (0.0f64, 0.0f64, 0.0f64);
    let (mut pixels, mut off) = (0usize, 0usize);
    for (k, (pa, pb)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        if keep.is_some_and(|m| !m.get(k).copied().unwrap_or(false)) {
            continue;
        }
        pixels += 1;
        off += (0..3).any(|c| (pa[c] as f64 - pb[c] as f64).abs() > OFF_BY) as usize;
        for c in 0..3 {
            let (x, y) = (pa[c] as f64, pb[c] as f64);
            sq += (x - y) * (x - y);
            sum_a += x;
            sum_b += y;
            diffs.push((x - y).abs());
        }
    }
    let n = diffs.len().max(1) as f64;
    diffs.sort_by(f64::total_cmp);
    let mean_b = sum_b / n;
    let p99 = diffs
        .get(((diffs.len() as f64 * 0.99) as usize).min(diffs.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    Ok(Stats {
        relative_rmse: if mean_b != 0.0 { (sq / n).sqrt() / mean_b.abs() } else { (sq / n).sqrt() },
        mean_ratio: if sum_b != 0.0 { sum_a / sum_b } else { f64::NAN },
        p99_abs: p99,
        max_abs: diffs.last().copied().unwrap_or(0.0),
        rmse: (sq / n).sqrt(),
        off_fraction: off as f64 / pixels.max(1) as f64,
    })
}

/// Pixels whose centre ray passes within `degrees` of a local light that lights the fog:
/// the light's "core", where the 1/r² spike makes an all-pixel RMSE a measure of a few
/// pixels.
pub fn light_cores(fog: &brume_fog::FogScene, width: u32, height: u32, degrees: f64) -> Vec<bool> {
    let o = fog.camera.position.as_dvec3();
    let cos_max = degrees.to_radians().cos();
    let lights: Vec<glam::DVec3> = fog
        .lights
        .iter()
        .filter(|l| l.atmosphere && l.volumetric_scale > 0.0)
        .map(|l| (l.position.as_dvec3() - o).normalize_or_zero())
        .collect();
    let mut out = Vec::with_capacity((width * height) as usize);
    for j in 0..height {
        for i in 0..width {
            let (d, _) = brume_reference::pixel_ray(fog, i, j, width, height);
            out.push(lights.iter().any(|l| l.dot(d) > cos_max));
        }
    }
    out
}

/// Per fog volume of `fog`, the pixels whose centre ray crosses its surface (whatever lies
/// in front): where "a lit volume is x% off" is measured.
pub fn volume_pixels(fog: &brume_fog::FogScene, width: u32, height: u32) -> Vec<Vec<bool>> {
    let o = fog.camera.position.as_dvec3();
    let far = fog.settings.far as f64;
    let models: Vec<_> = fog.volumes.iter().map(brume_reference::volumes::VolumeModel::new).collect();
    let mut out = vec![Vec::with_capacity((width * height) as usize); models.len()];
    let mut crossings = Vec::new();
    for j in 0..height {
        for i in 0..width {
            let (d, _) = brume_reference::pixel_ray(fog, i, j, width, height);
            for (m, mask) in models.iter().zip(&mut out) {
                crossings.clear();
                m.breakpoints(o, d, 0.0, far, &mut crossings);
                mask.push(!crossings.is_empty() || m.density(o) > 0.0);
            }
        }
    }
    out
}

/// Silhouette pixels of a reference transmittance: where T changes by more than
/// `step` (any channel) to one of the 8 neighbours — an object edge or the edge of a
/// dense medium, which no froxel grid coarser than the pixels resolves.
pub fn silhouettes(t: &RgbImage, step: f32) -> Vec<bool> {
    let (w, h) = (t.width as i64, t.height as i64);
    let at = |i: i64, j: i64| t.pixels[(j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize];
    let mut out = Vec::with_capacity(t.pixels.len());
    for j in 0..h {
        for i in 0..w {
            let p = at(i, j);
            let edge = (-1..=1).any(|dj| {
                (-1..=1).any(|di| {
                    let q = at(i + di, j + dj);
                    (0..3).any(|c| (q[c] - p[c]).abs() > step)
                })
            });
            out.push(edge);
        }
    }
    out
}

/// A comparison of a render against the reference, whole and with the light cores and
/// silhouettes taken out.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    /// S over all pixels.
    pub inscatter: Stats,
    /// T over all pixels.
    pub transmittance: Stats,
    /// S outside the light cores (equal to `inscatter` without lights).
    pub inscatter_outside_cores: Stats,
    /// S inside the light cores, if any pixel is in one.
    pub inscatter_cores: Option<Stats>,
    /// Fraction of pixels in a light core.
    pub core_fraction: f64,
    /// T outside the reference's silhouettes.
    pub transmittance_outside_silhouettes: Stats,
    /// Fraction of pixels on a silhouette.
    pub silhouette_fraction: f64,
    /// Per fog volume: S over the pixels whose ray crosses it, outside the light cores
    /// (`None` where no such pixel), and the fraction of pixels that is.
    pub inscatter_volumes: Vec<(Option<Stats>, f64)>,
}

/// Cone half-angle of a light core, degrees.
pub const CORE_DEGREES: f64 = 2.0;
/// T step to a neighbour that marks a silhouette pixel.
pub const SILHOUETTE_STEP: f32 = 0.05;

/// Compares (S, T) of a render against the reference's, for `fog`'s lights.
pub fn comparison(
    fog: &brume_fog::FogScene,
    (s, t): (&RgbImage, &RgbImage),
    (s_ref, t_ref): (&RgbImage, &RgbImage),
) -> Result<Comparison> {
    let cores = light_cores(fog, s_ref.width, s_ref.height, CORE_DEGREES);
    let outside: Vec<bool> = cores.iter().map(|c| !c).collect();
    let sil = silhouettes(t_ref, SILHOUETTE_STEP);
    let not_sil: Vec<bool> = sil.iter().map(|c| !c).collect();
    let frac = |m: &[bool]| m.iter().filter(|&&x| x).count() as f64 / m.len().max(1) as f64;
    let mut inscatter_volumes = Vec::new();
    for v in volume_pixels(fog, s_ref.width, s_ref.height) {
        let keep: Vec<bool> = v.iter().zip(&cores).map(|(&inside, &core)| inside && !core).collect();
        let any = keep.iter().any(|&k| k);
        inscatter_volumes
            .push((if any { Some(stats_where(s, s_ref, Some(&keep))?) } else { None }, frac(&keep)));
    }
    Ok(Comparison {
        inscatter: stats(s, s_ref)?,
        transmittance: stats(t, t_ref)?,
        inscatter_outside_cores: stats_where(s, s_ref, Some(&outside))?,
        inscatter_cores: if cores.iter().any(|&c| c) {
            Some(stats_where(s, s_ref, Some(&cores))?)
        } else {
            None
        },
        core_fraction: frac(&cores),
        transmittance_outside_silhouettes: stats_where(t, t_ref, Some(&not_sil))?,
        silhouette_fraction: frac(&sil),
        inscatter_volumes,
    })
}

/// Writes a false-colour PNG of |A − B| (luminance of the difference, black → blue → red →
/// yellow → white, scaled so `scale` maps to white).
pub fn write_diff_png(path: &Path, a: &RgbImage, b: &RgbImage, scale: f64) -> Result<()> {
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| {
            let d = (0..3).map(|c| (pa[c] as f64 - pb[c] as f64).abs()).fold(0.0, f64::max);
            let x = (d / scale.max(1e-300)).clamp(0.0, 1.0) as f32;
            let ramp = |lo: f32, hi: f32| ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
            [
                ramp(0.25, 0.5),
                ramp(0.5, 0.75).max(ramp(0.75, 1.0)),
                ramp(0.0, 0.25) * (1.0 - ramp(0.25, 0.5)) + ramp(0.75, 1.0),
            ]
        })
        .collect();
    write_png(path, &RgbImage { width: a.width, height: a.height, pixels }, |p| p)
}

/// Compares `a_dir` against `b_dir` (each with inscatter.exr and transmittance.exr):
/// (S stats, T stats); writes `diff_png` of S when given.
pub fn compare_dirs(a_dir: &Path, b_dir: &Path, diff_png: Option<&Path>) -> Result<(Stats, Stats)> {
    let (sa, sb) = (read_exr(&a_dir.join("inscatter.exr"))?, read_exr(&b_dir.join("inscatter.exr"))?);
    let (ta, tb) = (read_exr(&a_dir.join("transmittance.exr"))?, read_exr(&b_dir.join("transmittance.exr"))?);
    let s = stats(&sa, &sb)?;
    let t = stats(&ta, &tb)?;
    if let Some(p) = diff_png {
        let scale = sb.pixels.iter().flatten().map(|&v| v as f64).fold(0.0, f64::max) * 0.1;
        write_diff_png(p, &sa, &sb, scale)?;
    }
    Ok((s, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn stats_of_a_known_difference() {
        let b = RgbImage { width: 2, height: 1, pixels: vec![[1.0; 3], [3.0; 3]] };
        let a = RgbImage { width: 2, height: 1, pixels: vec![[1.0; 3], [4.0; 3]] };
        let s = stats(&a, &b).unwrap();
        // diffs: 0,0,0,1,1,1 → rms = sqrt(0.5); mean(b) = 2
        assert!((s.relative_rmse - 0.5f64.sqrt() / 2.0).abs() < 1e-12);
        assert!((s.mean_ratio - 15.0 / 12.0).abs() < 1e-12);
        assert_eq!(s.max_abs, 1.0);
        assert!(stats(&a, &RgbImage { width: 1, height: 1, pixels: vec![[0.0; 3]] }).is_err());
    }
}
