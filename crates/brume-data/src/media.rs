//! What makes a medium heterogeneous: density noise on the global medium and local fog
//! volumes. The noise function itself is defined once, in words, in docs/richer-media.md;
//! the GPU (fog_media.hlsli) and the reference (brume_reference::noise) each implement it.
use crate::{InputError, Result};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// Most octaves of [`Noise`].
pub const MAX_NOISE_OCTAVES: u32 = 8;
/// Most fog volumes a frame may carry (after frustum culling, at most this many reach the GPU).
pub const MAX_FOG_VOLUMES: usize = 256;
/// Most density texels over all volumes of a frame (16 MiB of f32).
pub const MAX_DENSITY_TEXELS: usize = 1 << 22;

/// Gradient noise on the global medium's density: density × max(0, 1 + amplitude · n(q)),
/// n the fractal sum of `octaves` octaves of Perlin gradient noise at lattice position
/// q = frequency · 2^o · (p − wind · time), weights 2^−o normalised to sum 1.
/// Default: amplitude 0 (off).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// How far the density swings, in [0, 1]: 0 is no noise, 1 lets it reach 0. Default 0.
    pub amplitude: f32,
    /// Lattice cells per metre of the first octave, 1/m. Default 0.1 (10 m features).
    pub frequency: f32,
    /// Octaves, 1 to [`MAX_NOISE_OCTAVES`], each at twice the frequency and half the
    /// weight of the one before. Default 1 (AC4's single octave).
    pub octaves: u32,
    /// Wind: the velocity the noise pattern moves with, m/s. Default 0.
    pub wind: Vec3,
}

impl Default for Noise {
    fn default() -> Self {
        Noise { amplitude: 0.0, frequency: 0.1, octaves: 1, wind: Vec3::ZERO }
    }
}

impl Noise {
    /// Whether the noise changes anything.
    pub fn is_on(&self) -> bool {
        self.amplitude > 0.0
    }

    /// Rejects values that cannot be rendered, naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.amplitude.is_finite() && (0.0..=1.0).contains(&self.amplitude)) {
            return Err(InputError::invalid(
                "medium.noise.amplitude",
                format!("{} is not in [0, 1]", self.amplitude),
            ));
        }
        if !(self.frequency.is_finite() && self.frequency > 0.0 && self.frequency <= 100.0) {
            return Err(InputError::invalid(
                "medium.noise.frequency",
                format!("{} is not in (0, 100] cells per metre", self.frequency),
            ));
        }
        if !(1..=MAX_NOISE_OCTAVES).contains(&self.octaves) {
            return Err(InputError::invalid(
                "medium.noise.octaves",
                format!("{} is not in 1..={MAX_NOISE_OCTAVES}", self.octaves),
            ));
        }
        if !self.wind.is_finite() {
            return Err(InputError::invalid("medium.noise.wind", "must be finite"));
        }
        Ok(())
    }

    /// Octave `o`'s lattice position of the world point `origin` at `time`, split into the
    /// integer lattice cell (wrapped to the noise's period of 256 cells) and the fraction in
    /// [0, 1), computed in f64. The GPU adds frequency · 2^o · (p − origin) in f32 to the
    /// fraction, so a camera at 10⁵ m loses no digits.
    pub fn lattice_origin(&self, octave: u32, origin: Vec3, time: f64) -> ([u32; 3], [f32; 3]) {
        let f = self.frequency as f64 * f64::from(1u32 << octave);
        let w = self.wind.as_dvec3();
        let q = (origin.as_dvec3() - w * time) * f;
        let cell = q.floor();
        let frac = q - cell;
        let wrap = |c: f64| (c.rem_euclid(256.0)) as u32;
        (
            [wrap(cell.x), wrap(cell.y), wrap(cell.z)],
            [frac.x as f32, frac.y as f32, frac.z as f32].map(|v| if v >= 1.0 { 0.0 } else { v }),
        )
    }
}

/// The shape of a local fog volume, in its own frame (centre at the origin, axes rotated by
/// [`FogVolume::rotation`], scaled by [`FogVolume::half_extents`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VolumeShape {
    /// The box |u_k| ≤ 1 on every axis.
    #[default]
    Box,
    /// The ellipsoid |u| ≤ 1 (a sphere when the half-extents are equal).
    Ellipsoid,
}

/// A 3D density texture spread over a box volume: texel (i, j, k) sits at the local
/// position u = (2 (i + ½) / nx − 1, …), read trilinearly with clamped edges; the values
/// multiply the volume's coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityTexture {
    /// Texels along x, y, z, each 1 to 512.
    pub size: [u32; 3],
    /// nx·ny·nz relative densities, x fastest, each finite and ≥ 0.
    pub texels: Vec<f32>,
}

impl DensityTexture {
    /// Rejects a size that does not match the texels or a value that cannot be rendered.
    pub fn validate(&self, name: &str) -> Result<()> {
        let [x, y, z] = self.size;
        if [x, y, z].iter().any(|&n| !(1..=512).contains(&n)) {
            return Err(InputError::invalid(
                format!("{name}.size"),
                format!("{:?}: each must be in 1..=512", self.size),
            ));
        }
        let n = x as usize * y as usize * z as usize;
        if n != self.texels.len() {
            return Err(InputError::invalid(
                format!("{name}.texels"),
                format!("{} values for a {x}x{y}x{z} texture ({n})", self.texels.len()),
            ));
        }
        if let Some(i) = self.texels.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(InputError::invalid(
                format!("{name}.texels[{i}]"),
                format!("{} must be finite and >= 0", self.texels[i]),
            ));
        }
        Ok(())
    }
}

/// A local fog volume: its own medium inside a box or an ellipsoid, added to the global one.
/// Where volumes overlap their coefficients add and their phase functions mix by
/// scattering weight.
#[derive(Clone, Debug, PartialEq)]
pub struct FogVolume {
    /// Box or ellipsoid. Default box.
    pub shape: VolumeShape,
    /// Centre, metres. Default the origin.
    pub center: Vec3,
    /// Half the size along each local axis, metres (the radii of an ellipsoid). Default 1.
    pub half_extents: Vec3,
    /// Orientation: local axes to world. Default identity.
    pub rotation: Quat,
    /// Scattering σs, 1/m. Default 0.1.
    pub scattering: Vec3,
    /// Absorption σa, 1/m. Default 0.
    pub absorption: Vec3,
    /// Henyey-Greenstein g in (−1, 1). Default 0.
    pub anisotropy: f32,
    /// Emitted radiance per metre, W/(m³ sr) per channel (glowing smoke). Default 0.
    pub emission: Vec3,
    /// Width of the fade at the edge, as a fraction of each half-extent in [0, 1]: the
    /// density rises from 0 at the surface by smoothstep over this width (per axis for a
    /// box, radially for an ellipsoid). Default 0.1.
    pub edge_fade: f32,
    /// A density texture over a box volume. Share the `Arc` across frames: the plugin
    /// uploads the texels again only when it changes to another `Arc`. Default none.
    pub density: Option<Arc<DensityTexture>>,
}

impl Default for FogVolume {
    fn default() -> Self {
        FogVolume {
            shape: VolumeShape::Box,
            center: Vec3::ZERO,
            half_extents: Vec3::ONE,
            rotation: Quat::IDENTITY,
            scattering: Vec3::splat(0.1),
            absorption: Vec3::ZERO,
            anisotropy: 0.0,
            emission: Vec3::ZERO,
            edge_fade: 0.1,
            density: None,
        }
    }
}

impl FogVolume {
    /// σt = σs + σa.
    pub fn extinction(&self) -> Vec3 {
        self.scattering + self.absorption
    }

    /// Radius of a sphere around the centre holding the whole volume, metres.
    pub fn bounding_radius(&self) -> f32 {
        match self.shape {
            VolumeShape::Box => self.half_extents.length(),
            VolumeShape::Ellipsoid => self.half_extents.max_element(),
        }
    }

    /// Rejects values that cannot be rendered; `name` prefixes the field (`volume[2]`).
    pub fn validate(&self, name: &str) -> Result<()> {
        let f = |k: &str| format!("{name}.{k}");
        if !self.center.is_finite() {
            return Err(InputError::invalid(f("center"), "must be finite"));
        }
        if !(self.half_extents.is_finite() && self.half_extents.min_element() > 1e-4) {
            return Err(InputError::invalid(
                f("half_extents"),
                format!("{:?}: each must be > 1e-4 m", self.half_extents),
            ));
        }
        if !(self.rotation.is_finite() && (self.rotation.length() - 1.0).abs() < 1e-3) {
            return Err(InputError::invalid(f("rotation"), "must be a finite unit quaternion"));
        }
        for (k, v) in
            [("scattering", self.scattering), ("absorption", self.absorption), ("emission", self.emission)]
        {
            if !(v.is_finite() && v.min_element() >= 0.0) {
                return Err(InputError::invalid(f(k), format!("{v:?} must be finite and >= 0")));
            }
        }
        if !(self.anisotropy.is_finite() && self.anisotropy.abs() < 1.0) {
            return Err(InputError::invalid(
                f("anisotropy"),
                format!("{} is not in (-1, 1)", self.anisotropy),
            ));
        }
        if !(self.edge_fade.is_finite() && (0.0..=1.0).contains(&self.edge_fade)) {
            return Err(InputError::invalid(f("edge_fade"), format!("{} is not in [0, 1]", self.edge_fade)));
        }
        if let Some(t) = &self.density {
            if self.shape != VolumeShape::Box {
                return Err(InputError::invalid(f("density"), "a density texture needs a box volume"));
            }
            t.validate(&f("density"))?;
        }
        Ok(())
    }
}

/// Volumes of `volumes` that may be seen: their bounding sphere meets the view frustum
/// cut at view depth `far`. `(right, up, fwd)` and `(tan_x, tan_y)` describe the frustum
/// from `eye` (the camera's basis and half-angle tangents, offset included).
pub fn visible_volumes(
    volumes: &[FogVolume],
    eye: Vec3,
    (right, up, fwd): (Vec3, Vec3, Vec3),
    (tan_x, tan_y): (f32, f32),
    offset: [f32; 2],
    far: f32,
) -> Vec<usize> {
    // The four side planes through the eye, inward normals.
    let mut planes: Vec<Vec3> = Vec::with_capacity(4);
    for (axis, tan, off) in [(right, tan_x, offset[0]), (up, tan_y, offset[1])] {
        let (t0, t1) = (off - tan, off + tan);
        // A point fwd·z + axis·a is inside when t0·z ≤ a ≤ t1·z: the normals are
        // (axis − fwd·t0) and (fwd·t1 − axis), each over its length.
        let n0 = axis - fwd * t0;
        let n1 = fwd * t1 - axis;
        planes.push(n0 / n0.length());
        planes.push(n1 / n1.length());
    }
    volumes
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            let c = v.center - eye;
            let r = v.bounding_radius();
            let z = c.dot(fwd);
            z + r >= 0.0 && z - r <= far && planes.iter().all(|n| c.dot(*n) >= -r)
        })
        .map(|(i, _)| i)
        .collect()
}
