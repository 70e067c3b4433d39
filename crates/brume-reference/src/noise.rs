//! The density noise of docs/richer-media.md in f64, at absolute world positions: Perlin
//! gradient noise on a lattice of period 256 (corner gradients from Perlin's improved set
//! of the 12 cube edges, picked by the low 4 bits of the `lowbias32` hash of the wrapped
//! corner), quintic fade, octaves at doubling frequency and halving weight. The GPU evaluates the same function relative to
//! the camera in f32 (fog_media.hlsli).
// Per-channel arithmetic indexes several arrays with one channel index.
#![allow(clippy::needless_range_loop)]
use brume_data::Noise;
use glam::DVec3;

/// The integer hash of a wrapped lattice corner (each coordinate in 0..256).
pub fn hash(x: u32, y: u32, z: u32) -> u32 {
    let mut h = x | (y << 8) | (z << 16);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

/// Perlin's improved-noise gradient set: hash h (4 bits) picks one of the 12 cube edges
/// (four of them twice); returns its dot product with (x, y, z).
pub fn gradient_dot(h: u32, x: f64, y: f64, z: f64) -> f64 {
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    (if h & 1 != 0 { -u } else { u }) + (if h & 2 != 0 { -v } else { v })
}

fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// One octave of gradient noise at lattice position q, in about [−1, 1].
pub fn perlin(q: DVec3) -> f64 {
    let cell = q.floor();
    let f = q - cell;
    let wrap = |c: f64| c.rem_euclid(256.0) as u32;
    let (ix, iy, iz) = (wrap(cell.x), wrap(cell.y), wrap(cell.z));
    let corner = |dx: u32, dy: u32, dz: u32| {
        let h = hash((ix + dx) & 255, (iy + dy) & 255, (iz + dz) & 255) & 15;
        gradient_dot(h, f.x - dx as f64, f.y - dy as f64, f.z - dz as f64)
    };
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), u);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), u);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), u);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), u);
    lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
}

/// The fractal sum at world point p and time t (weights 2^−o, normalised to sum 1).
pub fn fbm(n: &Noise, p: DVec3, time: f64) -> f64 {
    let x = p - n.wind.as_dvec3() * time;
    let (mut sum, mut total, mut w, mut f) = (0.0, 0.0, 1.0, n.frequency as f64);
    for _ in 0..n.octaves {
        sum += w * perlin(x * f);
        total += w;
        w *= 0.5;
        f *= 2.0;
    }
    sum / total
}

/// The density factor max(0, 1 + amplitude · fbm).
pub fn density_factor(n: &Noise, p: DVec3, time: f64) -> f64 {
    (1.0 + n.amplitude as f64 * fbm(n, p, time)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_zero_on_the_lattice_periodic_and_bounded() {
        assert_eq!(perlin(DVec3::new(3.0, -7.0, 12.0)), 0.0);
        let p = DVec3::new(0.3, 1.7, -2.2);
        let period = perlin(p + DVec3::new(256.0, -512.0, 256.0 * 40.0));
        assert!((perlin(p) - period).abs() < 1e-9);
        let (mut lo, mut hi, mut sum) = (0.0f64, 0.0f64, 0.0);
        for i in 0..20000 {
            let q = DVec3::new(i as f64 * 0.37, i as f64 * 0.113, i as f64 * 0.071);
            let v = perlin(q);
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
        }
        assert!(lo > -1.1 && hi < 1.1 && lo < -0.5 && hi > 0.5, "{lo} {hi}");
        assert!((sum / 20000.0).abs() < 0.05);
    }
}
