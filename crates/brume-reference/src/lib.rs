//! brume-reference: the CPU float64 answers that Brume's accuracy claims are measured
//! against, derived on their own terms (never from the GPU path).
//!
//! Data flow: a [`brume_scene::Scene`] → [`integrator::render`] (per pixel-centre ray, in
//! parallel with rayon: exact first hit through [`geometry::Bvh`], the medium along the
//! ray in closed form through [`medium::MediumModel`], quadrature that follows the
//! integrand: importance sampling of the camera extinction for the sun, equiangular
//! sampling for local lights, exact ambient; with density noise or fog volumes,
//! [`hetero`] instead: numerical quadrature over pieces cut at every lattice plane, volume
//! surface and fade, the sun and lights dimmed by the exact integral of the same medium)
//! → [`ReferenceImage`] of S and T;
//! [`estimate`] re-runs at half the nodes to state the error. [`closed_form`] holds the
//! analytic oracles the integrator is tested against.

#![warn(missing_docs)]

pub mod closed_form;
pub mod geometry;
pub mod hetero;
mod hetero_trace;
pub mod integrator;
pub mod medium;
pub mod noise;
pub mod quadrature;
pub mod sky;
pub mod volumes;

pub use integrator::{pixel_ray, render, ReferenceImage, ReferenceOptions};

/// The change between a reference and its half-node re-run: the stated error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ErrorEstimate {
    /// RMS of |S − S_half| over pixels and channels, divided by the mean of S.
    pub inscatter_relative_rms: f64,
    /// Largest |S − S_half| / max(S, 1e-3 · mean S).
    pub inscatter_relative_max: f64,
    /// Largest |T − T_half|.
    pub transmittance_max_abs: f64,
}

/// Compares a reference with its half-node re-run.
pub fn estimate(full: &ReferenceImage, half: &ReferenceImage) -> ErrorEstimate {
    let n = (full.inscatter.len() * 3).max(1) as f64;
    let mean = full.inscatter.iter().flatten().map(|v| v.abs()).sum::<f64>() / n;
    let floor = (1e-3 * mean).max(1e-300);
    let (mut sq, mut max_rel, mut t_max) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in full.inscatter.iter().flatten().zip(half.inscatter.iter().flatten()) {
        sq += (a - b) * (a - b);
        max_rel = max_rel.max((a - b).abs() / a.abs().max(floor));
    }
    for (a, b) in full.transmittance.iter().flatten().zip(half.transmittance.iter().flatten()) {
        t_max = t_max.max((a - b).abs());
    }
    ErrorEstimate {
        inscatter_relative_rms: if mean > 0.0 { (sq / n).sqrt() / mean } else { 0.0 },
        inscatter_relative_max: max_rel,
        transmittance_max_abs: t_max,
    }
}
