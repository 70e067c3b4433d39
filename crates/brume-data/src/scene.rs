//! The plain-data scene the plugin (and the CPU reference) consume. Conventions: right-
//! handed, Y up, metres; coefficients per linear-RGB channel.
use crate::{FogSettings, InputError, Result};
use glam::Vec3;

/// An axis-aligned box, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

/// How the host's depth buffer encodes view depth z (metres along the view axis):
/// d = a + b / z, so z = b / (d − a). Covers reversed or forward Z, finite or infinite far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthEncoding {
    /// The constant term.
    pub a: f32,
    /// The 1/z term, metres.
    pub b: f32,
}

impl DepthEncoding {
    /// Reversed Z, infinite far: d = near / z (1 at the near plane, 0 at infinity). The
    /// default, and what brume-host renders.
    pub fn reversed_infinite(near: f32) -> Self {
        DepthEncoding { a: 0.0, b: near }
    }

    /// Reversed Z with a far plane: 1 at `near`, 0 at `far`.
    pub fn reversed(near: f32, far: f32) -> Self {
        let b = near * far / (far - near);
        DepthEncoding { a: -near / (far - near), b }
    }

    /// Forward Z: 0 at `near`, 1 at `far`.
    pub fn forward(near: f32, far: f32) -> Self {
        DepthEncoding { a: far / (far - near), b: -near * far / (far - near) }
    }

    /// View depth of depth value `d`; `None` where d means "nothing drawn" (infinitely far).
    pub fn view_depth(&self, d: f32) -> Option<f32> {
        let z = self.b / (d - self.a);
        (z.is_finite() && z > 0.0).then_some(z)
    }
}

/// The fog camera: position, orientation and a perspective frustum, either as a look-at
/// with a field of view (the scene files) or from the engine's own matrices
/// ([`Camera::from_matrices`]: off-axis and jittered projections, any depth encoding).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Position, metres. Default the origin.
    pub position: Vec3,
    /// Point looked at, metres. Default `(0, 0, −1)`.
    pub look_at: Vec3,
    /// Up hint (need not be orthogonal to the view direction). Default `+Y`.
    pub up: Vec3,
    /// Vertical field of view, degrees. Default 60.
    pub fov_y_deg: f32,
    /// Near plane, metres (raster only: fog in front of it still counts). Default 0.05.
    pub near: f32,
    /// Width / height of the image. Default 16/9.
    pub aspect: f32,
    /// Offset of the frustum's centre, in tangent units (x right, y up): a ray through
    /// normalised device position (nx, ny) leaves along forward + right·(nx·tan_x + ox) +
    /// up·(ny·tan_y + oy). Off-axis projections and TAA jitter. Default `[0, 0]`.
    pub offset: [f32; 2],
    /// How the host's depth encodes view depth. Default `None`: reversed Z, infinite far,
    /// at `near`.
    pub depth: Option<DepthEncoding>,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            position: Vec3::ZERO,
            look_at: Vec3::NEG_Z,
            up: Vec3::Y,
            fov_y_deg: 60.0,
            near: 0.05,
            aspect: 16.0 / 9.0,
            offset: [0.0, 0.0],
            depth: None,
        }
    }
}

impl Camera {
    /// From the engine's right-handed view matrix (world → view, camera looking down −z)
    /// and its perspective projection into Vulkan clip space (y down, depth in [0, 1]:
    /// reversed or forward, finite or infinite far, off-axis or jittered). Orthographic
    /// and left-handed projections are refused: froxels need rays from one eye point.
    pub fn from_matrices(view: glam::Mat4, projection: glam::Mat4) -> Result<Camera> {
        let inv = view.inverse();
        if !inv.is_finite() {
            return Err(InputError::invalid("camera.view", "is not invertible"));
        }
        let p = projection;
        if p.col(2).w != -1.0 || p.col(3).w != 0.0 {
            return Err(InputError::invalid(
                "camera.projection",
                "is not a right-handed perspective projection (orthographic is not supported)",
            ));
        }
        let (p00, p11) = (p.col(0).x, p.col(1).y);
        if !(p00 > 0.0 && p11 < 0.0 && p00.is_finite() && p11.is_finite()) {
            return Err(InputError::invalid(
                "camera.projection",
                format!("needs x scale > 0 and y scale < 0 (Vulkan clip space, y down); got {p00}, {p11}"),
            ));
        }
        let (tx, ty) = (1.0 / p00, -1.0 / p11);
        let offset = [p.col(2).x / p00, p.col(2).y / p11];
        let depth = DepthEncoding { a: -p.col(2).z, b: p.col(3).z };
        let near = [0.0f32, 1.0].iter().filter_map(|&d| depth.view_depth(d)).fold(f32::INFINITY, f32::min);
        if !near.is_finite() {
            return Err(InputError::invalid("camera.projection", "its depth range has no near plane"));
        }
        let position = inv.col(3).truncate();
        let fwd = -inv.col(2).truncate().normalize();
        Ok(Camera {
            position,
            look_at: position + fwd,
            up: inv.col(1).truncate().normalize(),
            fov_y_deg: (2.0 * ty.atan()).to_degrees(),
            near,
            aspect: tx / ty,
            offset,
            depth: Some(depth),
        })
    }

    /// The depth encoding in effect.
    pub fn depth_encoding(&self) -> DepthEncoding {
        self.depth.unwrap_or(DepthEncoding::reversed_infinite(self.near))
    }

    /// Unit (right, up, forward) of the view.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let fwd = (self.look_at - self.position).normalize();
        let right = fwd.cross(self.up).normalize();
        let up = right.cross(fwd);
        (right, up, fwd)
    }

    /// tan of half the (horizontal, vertical) field of view.
    pub fn tan_half_fov(&self) -> (f32, f32) {
        let ty = (self.fov_y_deg.to_radians() * 0.5).tan();
        (ty * self.aspect, ty)
    }

    /// Unnormalised ray direction through pixel centre (i, j) of a `w`×`h` image
    /// (j = 0 top); its component along forward is 1.
    pub fn pixel_ray(&self, i: u32, j: u32, w: u32, h: u32) -> Vec3 {
        let (right, up, fwd) = self.basis();
        let (tx, ty) = self.tan_half_fov();
        let x = ((i as f32 + 0.5) / w as f32) * 2.0 - 1.0;
        let y = 1.0 - ((j as f32 + 0.5) / h as f32) * 2.0;
        fwd + right * (x * tx + self.offset[0]) + up * (y * ty + self.offset[1])
    }

    /// Rows of the clip transform the host rasterises with (clip = rows · (p, 1)), in
    /// Vulkan clip space, matching the rays above and the depth encoding.
    pub fn clip_rows(&self) -> [[f32; 4]; 4] {
        let (right, up, fwd) = self.basis();
        let (tx, ty) = self.tan_half_fov();
        let p = self.position;
        let e = self.depth_encoding();
        let x_axis = (right - fwd * self.offset[0]) / tx;
        let y_axis = -(up - fwd * self.offset[1]) / ty;
        [
            x_axis.extend(-p.dot(x_axis)).to_array(),
            y_axis.extend(-p.dot(y_axis)).to_array(),
            (fwd * e.a).extend(-p.dot(fwd) * e.a + e.b).to_array(),
            fwd.extend(-p.dot(fwd)).to_array(),
        ]
    }
}

/// The global participating medium. Default: vacuum.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Medium {
    /// Scattering σs, 1/m. Default 0.
    pub scattering: Vec3,
    /// Absorption σa, 1/m. Default 0.
    pub absorption: Vec3,
    /// Henyey-Greenstein g in (−1, 1). Default 0.
    pub anisotropy: f32,
    /// Where the medium is; vacuum outside. `None`: everywhere.
    pub bounds: Option<Aabb>,
    /// Height falloff b, 1/m: density × e^(−b (y − base_height)). Default 0.
    pub height_falloff: f32,
    /// Height where the falloff factor is 1, metres. Default 0.
    pub base_height: f32,
    /// Density noise (amplitude 0: none). Default off.
    pub noise: crate::Noise,
}

impl Medium {
    /// σt = σs + σa.
    pub fn extinction(&self) -> Vec3 {
        self.scattering + self.absorption
    }
}

/// The sun.
#[derive(Clone, Debug, PartialEq)]
pub struct Sun {
    /// Unit vector from the scene toward the sun. Default `+Y`.
    pub direction_to_sun: Vec3,
    /// Illuminance on a plane facing the sun before any medium, W/m² per channel. Default 1.
    pub illuminance: Vec3,
    /// Shadowed by opaque geometry. Default true.
    pub shadows: bool,
    /// Extinguished by the medium on its way in (fog self-shadowing). Default true: the
    /// physically based answer; AC4 and most real-time engines leave it out.
    pub dimmed_by_medium: bool,
}

impl Sun {
    /// Rejects a sun that cannot be rendered, naming the field.
    pub fn validate(&self) -> Result<()> {
        if !finite3(self.direction_to_sun) || (self.direction_to_sun.length() - 1.0).abs() > 1e-3 {
            return Err(InputError::invalid("sun.direction_to_sun", "must be a finite unit vector"));
        }
        if !finite3(self.illuminance) || self.illuminance.min_element() < 0.0 {
            return Err(InputError::invalid("sun.illuminance", "must be finite and >= 0"));
        }
        Ok(())
    }
}

impl Default for Sun {
    fn default() -> Self {
        Sun { direction_to_sun: Vec3::Y, illuminance: Vec3::ONE, shadows: true, dimmed_by_medium: true }
    }
}

/// Point or spot.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum LightKind {
    /// Emits equally in all directions.
    #[default]
    Point,
    /// A cone.
    Spot {
        /// Unit direction the spot points in.
        direction: Vec3,
        /// Full intensity inside this half-angle, degrees.
        inner_angle_deg: f32,
        /// Zero beyond this half-angle, degrees (smoothstep between).
        outer_angle_deg: f32,
    },
}

/// A local light.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalLight {
    /// Point or spot. Default point.
    pub kind: LightKind,
    /// Position, metres. Default the origin.
    pub position: Vec3,
    /// Intensity, W/sr per channel. Default 1.
    pub intensity: Vec3,
    /// Cut-off distance, metres: intensity × (1 − (r/range)⁴)² within it, 0 beyond. `None`: unlimited.
    pub range: Option<f32>,
    /// Scale on the light's contribution to the fog only. Default 1.
    pub volumetric_scale: f32,
    /// Whether it lights the fog at all. Default true.
    pub atmosphere: bool,
    /// Whether opaque geometry shadows it (the host renders a shadow map for it). Default false.
    pub shadows: bool,
    /// Whether the medium between the light and each lit point extinguishes its light,
    /// e^(−τ(light→x)). Default true.
    pub dimmed_by_medium: bool,
}

impl Default for LocalLight {
    fn default() -> Self {
        LocalLight {
            kind: LightKind::Point,
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
            range: None,
            volumetric_scale: 1.0,
            atmosphere: true,
            shadows: false,
            dimmed_by_medium: true,
        }
    }
}

impl LocalLight {
    /// Rejects values that cannot be rendered; `name` prefixes the field in the error
    /// (`light[3]`, or an entity's name in the ECS bridge).
    pub fn validate(&self, name: impl std::fmt::Display) -> Result<()> {
        let l = self;
        let f = |k: &str| format!("{name}.{k}");
        if !finite3(l.position) {
            return Err(InputError::invalid(f("position"), "must be finite"));
        }
        if !finite3(l.intensity) || l.intensity.min_element() < 0.0 {
            return Err(InputError::invalid(f("intensity"), "must be finite and >= 0"));
        }
        if let Some(r) = l.range {
            if !(r.is_finite() && r > 0.0) {
                return Err(InputError::invalid(f("range"), format!("{r} must be > 0")));
            }
        }
        if !(l.volumetric_scale.is_finite() && l.volumetric_scale >= 0.0) {
            return Err(InputError::invalid(f("volumetric_scale"), "must be finite and >= 0"));
        }
        if let LightKind::Spot { direction, inner_angle_deg, outer_angle_deg } = &l.kind {
            if !finite3(*direction) || (direction.length() - 1.0).abs() > 1e-3 {
                return Err(InputError::invalid(f("direction"), "must be a finite unit vector"));
            }
            if !(0.0 <= *inner_angle_deg && inner_angle_deg < outer_angle_deg && *outer_angle_deg < 90.0) {
                return Err(InputError::invalid(
                    f("outer_angle_deg"),
                    "need 0 <= inner < outer < 90 degrees",
                ));
            }
        }
        Ok(())
    }

    /// Whether it adds anything to the fog: flagged, with a positive scale and intensity.
    pub fn lights_fog(&self) -> bool {
        self.atmosphere && self.volumetric_scale > 0.0 && self.intensity.max_element() > 0.0
    }
}

/// The real spherical-harmonic basis up to band 2 at unit direction `d`, in the order of
/// [`FogScene::sky_sh`].
pub fn sh_basis(d: Vec3) -> [f32; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282_094_8,
        0.488_602_5 * y,
        0.488_602_5 * z,
        0.488_602_5 * x,
        1.092_548_4 * x * y,
        1.092_548_4 * y * z,
        0.315_391_6 * (3.0 * z * z - 1.0),
        1.092_548_4 * x * z,
        0.546_274_2 * (x * x - y * y),
    ]
}

/// Everything the fog needs for one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FogScene {
    /// The camera.
    pub camera: Camera,
    /// The global medium.
    pub medium: Medium,
    /// The sun, if any. Default none.
    pub sun: Option<Sun>,
    /// Uniform sky radiance, W/(m² sr). Default 0.
    pub ambient: Vec3,
    /// Sky radiance as real spherical harmonics up to band 2, W/(m² sr) per channel, added
    /// to `ambient`: L(ω) = Σ c_i Y_i(ω), ω the direction the light comes from, in world
    /// axes, ordered Y00, Y1−1 (y), Y10 (z), Y11 (x), Y2−2 (xy), Y2−1 (yz), Y20 (3z²−1),
    /// Y21 (xz), Y22 (x²−y²) — [`sh_basis`]. Unattenuated, like `ambient`. Default 0.
    pub sky_sh: [Vec3; 9],
    /// Local lights (only those with `atmosphere` light the fog). Default none.
    pub lights: Vec<LocalLight>,
    /// Local fog volumes, added to the global medium. Default none.
    pub volumes: Vec<crate::FogVolume>,
    /// Seconds since any fixed moment: what the noise's wind moves with. f64, so hours of
    /// play keep their digits. Default 0.
    pub time: f64,
    /// Volume settings.
    pub settings: FogSettings,
}

fn finite3(v: Vec3) -> bool {
    v.is_finite()
}

impl FogScene {
    /// Rejects what cannot be rendered, naming the field.
    pub fn validate(&self) -> Result<()> {
        self.validate_view()?;
        for (i, l) in self.lights.iter().enumerate() {
            l.validate(format_args!("light[{i}]"))?;
        }
        for (i, v) in self.volumes.iter().enumerate() {
            v.validate(&format!("volume[{i}]"))?;
        }
        Ok(())
    }

    /// [`FogScene::validate`] without the local lights: settings, camera, medium, sun and
    /// ambient.
    pub fn validate_view(&self) -> Result<()> {
        self.settings.validate()?;
        let c = &self.camera;
        if !(finite3(c.position) && finite3(c.look_at) && finite3(c.up)) {
            return Err(InputError::invalid("camera", "position, look_at and up must be finite"));
        }
        let fwd = c.look_at - c.position;
        if fwd.length() < 1e-6 {
            return Err(InputError::invalid("camera.look_at", "equals the camera position"));
        }
        if fwd.normalize().cross(c.up.normalize_or_zero()).length() < 1e-4 {
            return Err(InputError::invalid("camera.up", "is zero or parallel to the view direction"));
        }
        if !(c.fov_y_deg.is_finite() && c.fov_y_deg > 0.1 && c.fov_y_deg < 179.0) {
            return Err(InputError::invalid(
                "camera.fov_y_deg",
                format!("{} is not in (0.1, 179)", c.fov_y_deg),
            ));
        }
        if !(c.near.is_finite() && c.near > 0.0 && c.near < self.settings.far) {
            return Err(InputError::invalid("camera.near", format!("{} is not in (0, fog.far)", c.near)));
        }
        if !(c.offset[0].is_finite() && c.offset[1].is_finite()) {
            return Err(InputError::invalid("camera.offset", "must be finite"));
        }
        if let Some(e) = c.depth {
            if !(e.a.is_finite() && e.b.is_finite() && e.b != 0.0) {
                return Err(InputError::invalid("camera.depth", format!("{e:?} does not encode a depth")));
            }
        }
        if !(c.aspect.is_finite() && c.aspect > 0.0) {
            return Err(InputError::invalid("camera.aspect", format!("{} is not positive", c.aspect)));
        }
        let m = &self.medium;
        for (name, v) in [("medium.scattering", m.scattering), ("medium.absorption", m.absorption)] {
            if !finite3(v) || v.min_element() < 0.0 {
                return Err(InputError::invalid(name, format!("{v:?} must be finite and >= 0")));
            }
        }
        if !(m.anisotropy.is_finite() && m.anisotropy.abs() < 1.0) {
            return Err(InputError::invalid(
                "medium.anisotropy",
                format!("{} is not in (-1, 1)", m.anisotropy),
            ));
        }
        if !m.height_falloff.is_finite() || !m.base_height.is_finite() {
            return Err(InputError::invalid("medium.height_falloff", "must be finite"));
        }
        if let Some(b) = &m.bounds {
            if !(finite3(b.min) && finite3(b.max)) || b.min.cmpge(b.max).any() {
                return Err(InputError::invalid(
                    "medium.bounds",
                    "min must be below max on every axis, all finite",
                ));
            }
        }
        m.noise.validate()?;
        if !self.time.is_finite() {
            return Err(InputError::invalid("time", "must be finite"));
        }
        if let Some(s) = &self.sun {
            s.validate()?;
        }
        if !finite3(self.ambient) || self.ambient.min_element() < 0.0 {
            return Err(InputError::invalid("ambient.radiance", "must be finite and >= 0"));
        }
        if let Some(i) = self.sky_sh.iter().position(|c| !finite3(*c)) {
            return Err(InputError::invalid(format!("ambient.sh[{i}]"), "must be finite"));
        }
        Ok(())
    }
}
