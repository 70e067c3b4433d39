//! The sky's in-scattered radiance, by quadrature over the sphere: no spherical-harmonic
//! identity is used, so it checks the zonal (1, g, g²) shortcut the GPU takes.
use crate::quadrature::gauss_legendre;
use glam::DVec3;

/// The real SH basis up to band 2 in f64, in `FogScene::sky_sh`'s order.
pub fn sh_basis(d: DVec3) -> [f64; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    let c1 = 0.5 * (3.0 / std::f64::consts::PI).sqrt();
    let c2 = 0.5 * (15.0 / std::f64::consts::PI).sqrt();
    let c20 = 0.25 * (5.0 / std::f64::consts::PI).sqrt();
    [
        0.5 / std::f64::consts::PI.sqrt(),
        c1 * y,
        c1 * z,
        c1 * x,
        c2 * x * y,
        c2 * y * z,
        c20 * (3.0 * z * z - 1.0),
        c2 * x * z,
        0.5 * c2 * (x * x - y * y),
    ]
}

/// Sky radiance arriving from direction `w` (unit).
pub fn sky_radiance(sh: &[DVec3; 9], w: DVec3) -> DVec3 {
    sh_basis(w).iter().zip(sh).map(|(y, c)| *c * *y).sum()
}

/// ∫ L(ω) p_HG(ω·v) dω for view direction `v` (camera to point): light from ω travels
/// along −ω, toward the camera along −v, so the scattering cosine is ω·v. Substituting
/// the HG inverse CDF u ↦ cos θ makes p dω = du dφ / 2π: 96 Gauss-Legendre nodes in u,
/// 16 equal steps in φ (exact for the sky's trigonometric degree ≤ 2 in φ).
pub fn in_scatter(sh: &[DVec3; 9], g: f64, v: DVec3) -> DVec3 {
    if sh.iter().all(|c| *c == DVec3::ZERO) {
        return DVec3::ZERO;
    }
    let (t1, t2) = v.any_orthonormal_pair();
    let nodes = gauss_legendre(96);
    let phis = 16;
    let mut sum = DVec3::ZERO;
    for &(u, w) in &nodes {
        let cos = if g.abs() < 1e-6 {
            2.0 * u - 1.0
        } else {
            let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
            ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
        };
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let mut ring = DVec3::ZERO;
        for k in 0..phis {
            let phi = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / phis as f64;
            let dir = v * cos + (t1 * phi.cos() + t2 * phi.sin()) * sin;
            ring += sky_radiance(sh, dir);
        }
        sum += ring / phis as f64 * w;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_zero_is_the_uniform_ambient_and_bands_scale_by_g_to_the_l() {
        let mut sh = [DVec3::ZERO; 9];
        sh[0] = DVec3::splat(2.0 * std::f64::consts::PI.sqrt()); // L = 1 everywhere
        let v = DVec3::new(0.3, 0.4, -0.866).normalize();
        assert!((in_scatter(&sh, 0.8, v) - DVec3::ONE).abs().max_element() < 1e-10);
        // A single band-2 coefficient: in-scatter = g^2 L(v).
        let mut sh = [DVec3::ZERO; 9];
        sh[7] = DVec3::new(1.0, 0.5, 0.25);
        for g in [-0.6, 0.0, 0.5, 0.9] {
            let got = in_scatter(&sh, g, v);
            let want = sky_radiance(&sh, v) * g * g;
            assert!(
                (got - want).abs().max_element() < 1e-7 * (1.0 + want.abs().max_element()),
                "g {g}: {got} vs {want}"
            );
        }
    }
}
