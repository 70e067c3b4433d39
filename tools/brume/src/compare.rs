//! `brume compare`: error statistics between two renders' S and T.
use crate::image_io::{read_exr, write_png, RgbImage};
use crate::{CliError, Result};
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
}

/// Compares A against B; they must have the same size.
pub fn stats(a: &RgbImage, b: &RgbImage) -> Result<Stats> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(CliError::Usage(format!(
            "sizes differ: {}x{} vs {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let mut diffs: Vec<f64> = Vec::with_capacity(a.pixels.len() * 3);
    let (mut sq, mut sum_a, mut sum_b) = (0.0f64, 0.0f64, 0.0f64);
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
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
