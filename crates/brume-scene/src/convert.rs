//! File structs → checked plain data, with errors that name the key.
use crate::file::*;
use crate::motion::{CameraMotion, LightMotion, Motion};
use crate::{BoxShape, Geometry, Scene, SceneError, Triangle};
use brume_data::{
    Aabb, Camera, DensityTexture, FogScene, FogSettings, FogVolume, LightKind, LocalLight, Medium, Noise,
    Sun, VolumeShape,
};
use glam::Vec3;
use std::path::Path;

struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    fn err(&self, key: impl Into<String>, problem: impl Into<String>) -> SceneError {
        SceneError::new(self.path, key, problem)
    }
    fn finite(&self, key: &str, v: f32) -> Result<f32, SceneError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v} is not a finite number")))
        }
    }
    fn vec(&self, key: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        for x in v {
            self.finite(key, x)?;
        }
        Ok(Vec3::from(v))
    }
    fn non_negative(&self, key: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let v = self.vec(key, v)?;
        if v.min_element() < 0.0 {
            return Err(self.err(key, format!("{v:?} has a negative component")));
        }
        Ok(v)
    }
    fn direction(&self, key: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
        let v = self.vec(key, v)?;
        if v.length() < 1e-6 {
            return Err(self.err(key, "is a zero-length direction"));
        }
        Ok(v.normalize())
    }
    fn positive(&self, key: &str, v: f32) -> Result<f32, SceneError> {
        if self.finite(key, v)? > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("{v} must be > 0")))
        }
    }
}

pub(crate) fn scene(f: SceneFile, path: &Path) -> Result<Scene, SceneError> {
    let ck = Check { path };
    if f.format != 1 {
        return Err(
            ck.err("format", format!("{} is not a known format (this build reads format 1)", f.format))
        );
    }
    let c = &f.camera;
    if brume_data::check_output_size([c.width, c.height]).is_err() {
        let max = brume_data::MAX_OUTPUT_SIZE;
        return Err(ck.err("camera.width", format!("{}x{} is outside 1..={max}", c.width, c.height)));
    }
    let camera = Camera {
        position: ck.vec("camera.position", c.position)?,
        look_at: ck.vec("camera.look_at", c.look_at)?,
        up: ck.direction("camera.up", c.up)?,
        fov_y_deg: ck.positive("camera.fov_y_deg", c.fov_y_deg)?,
        near: ck.positive("camera.near", c.near)?,
        aspect: c.width as f32 / c.height as f32,
        ..Default::default()
    };
    let ac4 = match f.fog.preset.as_deref() {
        None => false,
        Some("ac4") => true,
        Some(other) => return Err(ck.err("fog.preset", format!("{other:?} is not \"ac4\""))),
    };
    let d = if ac4 { FogSettings::ac4() } else { FogSettings::default() };
    // AC4 did not dim its sun or lights by the fog.
    let dimmed_default = !ac4;
    let settings = FogSettings {
        resolution: f.fog.resolution.unwrap_or(d.resolution),
        far: f.fog.far.map(|v| ck.positive("fog.far", v)).transpose()?.unwrap_or(d.far),
        depth_concentration: f
            .fog
            .depth_concentration
            .map(|v| ck.finite("fog.depth_concentration", v))
            .transpose()?
            .unwrap_or(d.depth_concentration),
        esm_sharpness: f
            .fog
            .esm_sharpness
            .map(|v| ck.positive("fog.esm_sharpness", v))
            .transpose()?
            .unwrap_or(d.esm_sharpness),
        lod_distance: f.fog.lod_distance.map(|v| ck.finite("fog.lod_distance", v)).transpose()?,
        temporal: match f.fog.temporal {
            None => d.temporal,
            Some(TemporalFile::On(false)) => None,
            Some(TemporalFile::On(true)) => Some(brume_data::DEFAULT_TEMPORAL_WEIGHT),
            Some(TemporalFile::Weight(v)) => Some(ck.finite("fog.temporal", v)?),
        },
        checkerboard: f.fog.checkerboard.unwrap_or(d.checkerboard),
        extinction_volume: f.fog.extinction_volume.unwrap_or(d.extinction_volume),
        integration: match f.fog.integration.as_deref() {
            None => d.integration,
            Some("energy_conserving") => brume_data::Integration::EnergyConserving,
            Some("riemann") => brume_data::Integration::Riemann,
            Some(other) => {
                return Err(ck.err(
                    "fog.integration",
                    format!("{other:?} is not \"energy_conserving\" or \"riemann\""),
                ))
            }
        },
        sun_shadow_filter: match f.fog.sun_shadow_filter.as_deref() {
            None => d.sun_shadow_filter,
            Some("pcf") => brume_data::SunShadowFilter::Pcf,
            Some("esm") => brume_data::SunShadowFilter::Esm,
            Some(other) => {
                return Err(ck.err("fog.sun_shadow_filter", format!("{other:?} is not \"pcf\" or \"esm\"")))
            }
        },
    };
    let m = &f.medium;
    let noise = match &m.noise {
        Some(n) => {
            let d = Noise::default();
            Noise {
                amplitude: ck.finite("medium.noise.amplitude", n.amplitude)?,
                frequency: n
                    .frequency
                    .map(|v| ck.positive("medium.noise.frequency", v))
                    .transpose()?
                    .unwrap_or(d.frequency),
                octaves: n.octaves.unwrap_or(d.octaves),
                wind: ck.vec("medium.noise.wind", n.wind)?,
            }
        }
        None => Noise::default(),
    };
    let bounds = match &m.bounds {
        Some(b) => {
            let (min, max) = (ck.vec("medium.bounds.min", b.min)?, ck.vec("medium.bounds.max", b.max)?);
            if min.cmpge(max).any() {
                return Err(
                    ck.err("medium.bounds", format!("min {min:?} is not below max {max:?} on every axis"))
                );
            }
            Some(Aabb { min, max })
        }
        None => None,
    };
    let medium = Medium {
        scattering: ck.non_negative("medium.scattering", m.scattering)?,
        absorption: ck.non_negative("medium.absorption", m.absorption)?,
        anisotropy: ck.finite("medium.anisotropy", m.anisotropy)?,
        bounds,
        height_falloff: ck.finite("medium.height_falloff", m.height_falloff)?,
        base_height: ck.finite("medium.base_height", m.base_height)?,
        noise,
    };
    let mut volumes = Vec::new();
    for (i, v) in f.volume.iter().enumerate() {
        volumes.push(volume(&ck, v, i, path)?);
    }
    let sun = match &f.sun {
        Some(s) => Some(Sun {
            direction_to_sun: ck.direction("sun.direction_to_sun", s.direction_to_sun)?,
            illuminance: ck.non_negative("sun.illuminance", s.illuminance)?,
            shadows: s.shadows.unwrap_or(Sun::default().shadows),
            dimmed_by_medium: s.dimmed_by_medium.unwrap_or(dimmed_default),
        }),
        None => None,
    };
    let mut lights = Vec::new();
    let d_light = LocalLight::default();
    let mut motion = Motion::default();
    if let Some(m) = &c.motion {
        motion.camera = CameraMotion {
            translate: ck.vec("camera.motion.translate", m.translate)?,
            forward: ck.finite("camera.motion.forward", m.forward)?,
            yaw_deg: ck.finite("camera.motion.yaw_deg", m.yaw_deg)?,
        };
    }
    for (i, l) in f.light.iter().enumerate() {
        let k = |s: &str| format!("light[{i}].{s}");
        motion.lights.push(LightMotion {
            translate: match &l.motion {
                Some(m) => ck.vec(&k("motion.translate"), m.translate)?,
                None => Vec3::ZERO,
            },
            follow_camera: l.follow_camera.unwrap_or(false),
            off_from_frame: l.off_from_frame,
        });
        let kind = match l.kind.as_str() {
            "point" => LightKind::Point,
            "spot" => LightKind::Spot {
                direction: ck.direction(
                    &k("direction"),
                    l.direction.ok_or_else(|| ck.err(k("direction"), "a spot light needs a direction"))?,
                )?,
                inner_angle_deg: ck.finite(&k("inner_angle_deg"), l.inner_angle_deg.unwrap_or(20.0))?,
                outer_angle_deg: ck.finite(&k("outer_angle_deg"), l.outer_angle_deg.unwrap_or(30.0))?,
            },
            other => return Err(ck.err(k("kind"), format!("{other:?} is not \"point\" or \"spot\""))),
        };
        lights.push(LocalLight {
            kind,
            position: ck.vec(&k("position"), l.position)?,
            intensity: ck.non_negative(&k("intensity"), l.intensity)?,
            range: l.range.map(|r| ck.positive(&k("range"), r)).transpose()?,
            volumetric_scale: ck
                .finite(&k("volumetric_scale"), l.volumetric_scale.unwrap_or(d_light.volumetric_scale))?,
            atmosphere: l.atmosphere.unwrap_or(d_light.atmosphere),
            shadows: l.shadows.unwrap_or(d_light.shadows),
            dimmed_by_medium: l.dimmed_by_medium.unwrap_or(dimmed_default && d_light.dimmed_by_medium),
        });
    }
    let mut geometry = Geometry::default();
    for (i, b) in f.boxes.iter().enumerate() {
        let k = |s: &str| format!("box[{i}].{s}");
        let (min, max) = (ck.vec(&k("min"), b.min)?, ck.vec(&k("max"), b.max)?);
        if min.cmpge(max).any() {
            return Err(ck.err(k("max"), format!("min {min:?} is not below max {max:?} on every axis")));
        }
        geometry.boxes.push(BoxShape { min, max, albedo: ck.non_negative(&k("albedo"), b.albedo)? });
    }
    let mut gltf_lights = Vec::new();
    let mut gltf_camera = None;
    for (i, mesh) in f.mesh.iter().enumerate() {
        let albedo = ck.non_negative(&format!("mesh[{i}].albedo"), mesh.albedo)?;
        let file = path.parent().unwrap_or(Path::new(".")).join(&mesh.path);
        let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        if ext == "gltf" || ext == "glb" {
            let contents = crate::gltf_mesh::load(&file, albedo)?;
            geometry.triangles.extend(contents.triangles);
            gltf_lights.extend(contents.lights);
            if mesh.camera {
                let c = contents.camera.ok_or_else(|| {
                    ck.err(
                        format!("mesh[{i}].camera"),
                        format!("{} has no perspective camera", file.display()),
                    )
                })?;
                gltf_camera = Some(c);
            }
        } else if mesh.camera {
            return Err(ck.err(format!("mesh[{i}].camera"), "only a glTF file carries a camera"));
        } else {
            geometry.triangles.extend(load_mesh(&file, albedo, path, i)?);
        }
    }
    lights.extend(gltf_lights);
    let mut sky_sh = [Vec3::ZERO; 9];
    if let Some(sh) = &f.ambient.sh {
        if sh.len() != 9 {
            return Err(ck.err("ambient.sh", format!("has {} coefficients; band 2 needs 9", sh.len())));
        }
        for (i, c) in sh.iter().enumerate() {
            sky_sh[i] = ck.vec(&format!("ambient.sh[{i}]"), *c)?;
        }
    }
    let mut camera = camera;
    if let Some(c) = gltf_camera {
        camera.position = c.position;
        camera.look_at = c.position + c.forward;
        camera.up = c.up;
        camera.fov_y_deg = c.fov_y_deg;
        camera.near = c.near;
    }
    let fog = FogScene {
        camera,
        medium,
        sun,
        ambient: ck.non_negative("ambient.radiance", f.ambient.radiance)?,
        sky_sh,
        lights,
        volumes,
        time: if f.time.is_finite() { f.time } else { return Err(ck.err("time", "is not a finite number")) },
        settings,
    };
    // The plugin's own checks (ranges, angles, camera degeneracy) with the file named.
    fog.validate().map_err(|e| ck.err(e.field, e.problem))?;
    Ok(Scene { path: path.to_owned(), fog, geometry, width: c.width, height: c.height, motion })
}

fn volume(ck: &Check, v: &VolumeFile, i: usize, path: &Path) -> Result<FogVolume, SceneError> {
    let k = |s: &str| format!("volume[{i}].{s}");
    let d = FogVolume::default();
    let (shape, half_extents) = match v.shape.as_str() {
        "box" | "ellipsoid" => {
            if v.radius.is_some() {
                return Err(ck.err(k("radius"), "is for a sphere; a box or ellipsoid takes half_extents"));
            }
            let h = v
                .half_extents
                .ok_or_else(|| ck.err(k("half_extents"), "is required for a box or ellipsoid"))?;
            let shape = if v.shape == "box" { VolumeShape::Box } else { VolumeShape::Ellipsoid };
            (shape, ck.vec(&k("half_extents"), h)?)
        }
        "sphere" => {
            if v.half_extents.is_some() {
                return Err(ck.err(k("half_extents"), "is for a box or ellipsoid; a sphere takes radius"));
            }
            let r = v.radius.ok_or_else(|| ck.err(k("radius"), "is required for a sphere"))?;
            (VolumeShape::Ellipsoid, Vec3::splat(ck.positive(&k("radius"), r)?))
        }
        other => {
            return Err(ck.err(k("shape"), format!("{other:?} is not \"box\", \"sphere\" or \"ellipsoid\"")))
        }
    };
    let rotation = match v.rotation_deg {
        Some(r) => {
            let r = ck.vec(&k("rotation_deg"), r)?;
            let (x, y, z) = (r.x.to_radians(), r.y.to_radians(), r.z.to_radians());
            glam::Quat::from_euler(glam::EulerRot::ZYX, z, y, x)
        }
        None => d.rotation,
    };
    let density = match (&v.density_texture, v.density_size) {
        (None, None) => None,
        (Some(_), None) => return Err(ck.err(k("density_size"), "a density_texture needs its density_size")),
        (None, Some(_)) => {
            return Err(ck.err(k("density_texture"), "density_size is given without a texture file"))
        }
        (Some(file), Some(size)) => {
            let file = path.parent().unwrap_or(Path::new(".")).join(file);
            let bytes = std::fs::read(&file)
                .map_err(|e| ck.err(k("density_texture"), format!("{}: {e}", file.display())))?;
            if bytes.len() % 4 != 0 {
                return Err(SceneError::new(
                    &file,
                    "",
                    format!("{} bytes is not a whole number of f32 texels", bytes.len()),
                ));
            }
            let texels =
                bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            let t = DensityTexture { size, texels };
            t.validate("texture").map_err(|e| SceneError::new(&file, e.field, e.problem))?;
            Some(std::sync::Arc::new(t))
        }
    };
    let opt3 = |key: &str, v: Option<[f32; 3]>, default: Vec3| -> Result<Vec3, SceneError> {
        v.map(|v| ck.non_negative(&k(key), v)).transpose().map(|v| v.unwrap_or(default))
    };
    Ok(FogVolume {
        shape,
        center: ck.vec(&k("center"), v.center)?,
        half_extents,
        rotation,
        scattering: opt3("scattering", v.scattering, d.scattering)?,
        absorption: opt3("absorption", v.absorption, d.absorption)?,
        anisotropy: v.anisotropy.map(|g| ck.finite(&k("anisotropy"), g)).transpose()?.unwrap_or(d.anisotropy),
        emission: opt3("emission", v.emission, d.emission)?,
        edge_fade: v.edge_fade.map(|e| ck.finite(&k("edge_fade"), e)).transpose()?.unwrap_or(d.edge_fade),
        density,
    })
}

fn load_mesh(file: &Path, albedo: Vec3, scene: &Path, index: usize) -> Result<Vec<Triangle>, SceneError> {
    let key = format!("mesh[{index}].path");
    let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "obj" {
        return Err(SceneError::new(
            scene,
            key,
            format!("{}: meshes are .obj, .gltf or .glb", file.display()),
        ));
    }
    if !file.exists() {
        return Err(SceneError::new(scene, key, format!("{} does not exist", file.display())));
    }
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj(file, &options)
        .map_err(|e| SceneError::new(file, "", format!("not a readable OBJ file: {e}")))?;
    let mut out = Vec::new();
    for model in models {
        let m = &model.mesh;
        for (t, idx) in m.indices.chunks_exact(3).enumerate() {
            let mut v = [Vec3::ZERO; 3];
            for (k, &i) in idx.iter().enumerate() {
                let i = i as usize * 3;
                let p = m
                    .positions
                    .get(i..i + 3)
                    .ok_or_else(|| SceneError::new(file, "", format!("face {t} indexes a missing vertex")))?;
                v[k] = Vec3::new(p[0], p[1], p[2]);
                if !v[k].is_finite() {
                    return Err(SceneError::new(file, "", format!("vertex of face {t} is not finite")));
                }
            }
            out.push(Triangle { v, albedo });
        }
    }
    Ok(out)
}
