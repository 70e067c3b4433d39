//! glTF 2.0 geometry (`.gltf` or `.glb`): every triangle primitive of the default scene's
//! node tree in world space (node transforms applied), its material's base colour factor
//! as albedo, KHR_lights_punctual point and spot lights, and the first perspective camera. A light lights the fog when
//! its node's (or the light's) `extras` say `{"brume": {"atmosphere": true}}`; the others
//! are kept unflagged. Errors name the file and the element (`nodes[3].mesh.primitives[0]`).
use crate::{SceneError, Triangle};
use brume_data::{LightKind, LocalLight};
use glam::{Mat4, Vec3};
use std::path::Path;

/// What a glTF file adds to a scene.
#[derive(Debug, Default)]
pub struct GltfContents {
    /// Opaque triangles, world space.
    pub triangles: Vec<Triangle>,
    /// Punctual lights, world space.
    pub lights: Vec<LocalLight>,
    /// The first perspective camera in node order, world space (its aspect ratio is
    /// the scene's output size, not the file's `aspectRatio`).
    pub camera: Option<GltfCamera>,
}

/// A glTF perspective camera placed by its node.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfCamera {
    /// Eye position, m.
    pub position: Vec3,
    /// Unit view direction (the node's −Z).
    pub forward: Vec3,
    /// Unit up (the node's +Y).
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Near plane, m.
    pub near: f32,
}

fn flagged(extras: &gltf::json::Extras) -> bool {
    extras
        .as_ref()
        .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
        .and_then(|v| v.get("brume")?.get("atmosphere")?.as_bool())
        .unwrap_or(false)
}

/// Loads `file`; `albedo` is the colour of primitives without a material.
pub fn load(file: &Path, albedo: Vec3) -> Result<GltfContents, SceneError> {
    if !file.exists() {
        return Err(SceneError::new(file, "", "does not exist"));
    }
    let (doc, buffers, _) = gltf::import(file)
        .map_err(|e| SceneError::new(file, "", format!("not a readable glTF file: {e}")))?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| SceneError::new(file, "scenes", "the file has no scene"))?;
    let mut out = GltfContents::default();
    // Depth first, in document order (the stack holds the rest reversed).
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        let here = format!("nodes[{}]", node.index());
        if !world.is_finite() {
            return Err(SceneError::new(file, here, "its transform is not finite"));
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let key = format!("{here}.mesh(meshes[{}]).primitives[{}]", mesh.index(), prim.index());
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    return Err(SceneError::new(
                        file,
                        key,
                        format!("mode {:?}: only triangles are read", prim.mode()),
                    ));
                }
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let positions: Vec<Vec3> = reader
                    .read_positions()
                    .ok_or_else(|| SceneError::new(file, key.clone(), "has no POSITION attribute"))?
                    .map(|p| world.transform_point3(Vec3::from(p)))
                    .collect();
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..positions.len() as u32).collect(),
                };
                if !indices.len().is_multiple_of(3) {
                    return Err(SceneError::new(
                        file,
                        key,
                        format!("{} indices is not whole triangles", indices.len()),
                    ));
                }
                let [r, g, b, _] = prim.material().pbr_metallic_roughness().base_color_factor();
                let colour = if prim.material().index().is_some() { Vec3::new(r, g, b) } else { albedo };
                for (t, tri) in indices.chunks_exact(3).enumerate() {
                    let mut v = [Vec3::ZERO; 3];
                    for (k, &i) in tri.iter().enumerate() {
                        v[k] = *positions.get(i as usize).ok_or_else(|| {
                            SceneError::new(
                                file,
                                key.clone(),
                                format!("triangle {t} indexes vertex {i} of {}", positions.len()),
                            )
                        })?;
                        if !v[k].is_finite() {
                            return Err(SceneError::new(
                                file,
                                key.clone(),
                                format!("triangle {t} has a vertex that is not finite"),
                            ));
                        }
                    }
                    out.triangles.push(Triangle { v, albedo: colour });
                }
            }
        }
        if let (Some(camera), None) = (node.camera(), &out.camera) {
            let key = format!("{here}.camera(cameras[{}])", camera.index());
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
                    let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
                    if forward == Vec3::ZERO || up == Vec3::ZERO || forward.cross(up).length() < 1e-4 {
                        return Err(SceneError::new(file, key, "its node's transform is degenerate"));
                    }
                    out.camera = Some(GltfCamera {
                        position: world.transform_point3(Vec3::ZERO),
                        forward,
                        up,
                        fov_y_deg: p.yfov().to_degrees(),
                        near: p.znear(),
                    });
                }
                gltf::camera::Projection::Orthographic(_) => {
                    return Err(SceneError::new(
                        file,
                        key,
                        "is orthographic: froxels need a perspective camera",
                    ))
                }
            }
        }
        if let Some(light) = node.light() {
            let key = format!("{here}.light(KHR_lights_punctual.lights[{}])", light.index());
            let position = world.transform_point3(Vec3::ZERO);
            // glTF lights shine down their node's −Z.
            let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
            let kind = match light.kind() {
                gltf::khr_lights_punctual::Kind::Point => Some(LightKind::Point),
                gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                    Some(LightKind::Spot {
                        direction,
                        inner_angle_deg: inner_cone_angle.to_degrees(),
                        outer_angle_deg: outer_cone_angle.to_degrees(),
                    })
                }
                // The sun comes from the scene file's [sun]; the node's children still count.
                gltf::khr_lights_punctual::Kind::Directional => None,
            };
            if let Some(kind) = kind {
                let l = LocalLight {
                    kind,
                    position,
                    intensity: Vec3::from(light.color()) * light.intensity(),
                    range: light.range(),
                    atmosphere: flagged(node.extras()) || flagged(light.extras()),
                    ..Default::default()
                };
                l.validate(&key).map_err(|e| SceneError::new(file, e.field, e.problem))?;
                out.lights.push(l);
            }
        }
        let first = stack.len();
        stack.extend(node.children().map(|c| (c, world)));
        stack[first..].reverse();
    }
    Ok(out)
}
