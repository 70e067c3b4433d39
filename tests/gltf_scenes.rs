//! glTF geometry and lights in scene files: the committed colonnade (node transforms,
//! materials, KHR_lights_punctual with the atmosphere flag in extras) loads and renders
//! with validation on; malformed files are errors that name the file and the element.
//! `cargo test gltf` runs them.
use brume_cli::render::{render, RenderOptions};
use brume_tests::root;
use std::path::Path;

#[test]
fn gltf_colonnade_loads_transforms_materials_and_flagged_lights() {
    let s = brume_scene::Scene::load(&root().join("assets/scenes/colonnade.toml")).expect("colonnade");
    // floor 2, 14 pillars + 2 beams + 2 wall slabs of 12 triangles each
    assert_eq!(s.geometry.triangles.len(), 2 + 18 * 12);
    // Node scale and translation: the pillars reach 7 m, the floor spans 120 m.
    let top = s.geometry.triangles.iter().flat_map(|t| t.v).map(|v| v.y).fold(f32::MIN, f32::max);
    assert!((top - 9.0).abs() < 1e-4, "the back wall is the tallest at 9 m: {top}");
    let stone = s.geometry.triangles.iter().filter(|t| (t.albedo.x - 0.62).abs() < 1e-6).count();
    assert_eq!(stone, 18 * 12, "the stone material's base colour");
    assert_eq!(s.fog.lights.len(), 3);
    let flagged: Vec<_> = s.fog.lights.iter().filter(|l| l.atmosphere).collect();
    assert_eq!(flagged.len(), 2, "two lamps carry extras.brume.atmosphere");
    assert!(flagged.iter().all(|l| (l.position.y - 4.5).abs() < 1e-6 && l.range == Some(14.0)));
    let amber = &s.fog.lights[0];
    assert!(
        (amber.intensity.x - 60.0).abs() < 1e-4 && (amber.intensity.y - 33.0).abs() < 1e-3,
        "{:?}",
        amber.intensity
    );

    let r = render(
        &s,
        &RenderOptions { width: Some(128), height: Some(72), validation: true, ..Default::default() },
    )
    .expect("render");
    assert_eq!(r.validation_errors, 0);
    assert!(r.plan.variants.iter().any(|v| v == "lights"), "{:?}", r.plan.variants);
    let lit = r.inscatter.pixels.iter().filter(|p| p[0] > 0.0).count();
    assert!(lit > r.inscatter.pixels.len() / 2, "the fog is lit");
}

fn scene_with(dir: &Path, name: &str, gltf: &str) -> Result<brume_scene::Scene, brume_scene::SceneError> {
    std::fs::write(dir.join(name), gltf).expect("write");
    let toml = format!(
        "format = 1\n[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n[[mesh]]\npath = \"{name}\"\n"
    );
    brume_scene::Scene::parse(&toml, &dir.join("scene.toml"))
}

#[test]
fn gltf_malformed_files_are_errors_naming_the_file_and_the_element() {
    let dir = std::env::temp_dir().join(format!("brume-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let good = std::fs::read_to_string(root().join("assets/scenes/colonnade.gltf")).expect("asset");
    let mut doc: serde_json::Value = serde_json::from_str(&good).expect("json");

    let e = scene_with(&dir, "broken.gltf", "{ not json").expect_err("not JSON").to_string();
    assert!(e.contains("broken.gltf") && e.contains("not a readable glTF"), "{e}");

    let mut lines = doc.clone();
    lines["meshes"][0]["primitives"][0]["mode"] = serde_json::json!(1);
    let e = scene_with(&dir, "lines.gltf", &lines.to_string()).expect_err("lines").to_string();
    assert!(e.contains("lines.gltf") && e.contains("primitives[0]") && e.contains("only triangles"), "{e}");

    let mut short = doc.clone();
    short["accessors"][0]["count"] = serde_json::json!(99999);
    let e = scene_with(&dir, "short.gltf", &short.to_string()).expect_err("short accessor").to_string();
    assert!(e.contains("short.gltf"), "{e}");

    doc["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = serde_json::json!(-3.0);
    let e = scene_with(&dir, "light.gltf", &doc.to_string()).expect_err("negative range").to_string();
    assert!(
        e.contains("light.gltf") && e.contains("KHR_lights_punctual.lights[0]") && e.contains("range"),
        "{e}"
    );

    let e = brume_scene::Scene::parse(
        "format = 1\n[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n[[mesh]]\npath = \"missing.glb\"\n",
        &dir.join("scene.toml"),
    )
    .expect_err("missing")
    .to_string();
    assert!(e.contains("missing.glb") && e.contains("does not exist"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_cameras_set_the_view_and_bad_ones_are_named() {
    let s = brume_scene::Scene::load(&root().join("assets/scenes/colonnade.toml")).expect("scene");
    let c = &s.fog.camera;
    // The file's "aisle" camera: at the aisle's mouth, looking down it toward (0, 3.2, -30).
    assert!((c.position - brume_fog::glam::Vec3::new(0.0, 1.8, 3.0)).length() < 1e-5, "{:?}", c.position);
    let fwd = (c.look_at - c.position).normalize();
    let want = brume_fog::glam::Vec3::new(0.0, 1.4, -33.0).normalize();
    assert!(fwd.dot(want) > 0.99999, "{fwd:?}");
    assert!((c.fov_y_deg - 60.0).abs() < 1e-3 && c.up.y > 0.99);

    let dir = std::env::temp_dir().join(format!("brume-gltf-cam-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let good = std::fs::read_to_string(root().join("assets/scenes/colonnade.gltf")).expect("asset");
    let mut doc: serde_json::Value = serde_json::from_str(&good).expect("json");
    let with_camera = |dir: &Path, name: &str, gltf: &str| {
        std::fs::write(dir.join(name), gltf).expect("write");
        let toml = format!(
            "format = 1\n[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n[[mesh]]\npath = \"{name}\"\ncamera = true\n"
        );
        brume_scene::Scene::parse(&toml, &dir.join("scene.toml"))
    };
    let mut ortho = doc.clone();
    ortho["cameras"][0] = serde_json::json!({"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}});
    let e = with_camera(&dir, "ortho.gltf", &ortho.to_string()).expect_err("orthographic").to_string();
    assert!(e.contains("ortho.gltf") && e.contains("cameras[0]") && e.contains("orthographic"), "{e}");
    doc.as_object_mut().expect("object").remove("cameras");
    for n in doc["nodes"].as_array_mut().expect("nodes") {
        n.as_object_mut().expect("node").remove("camera");
    }
    let e = with_camera(&dir, "none.gltf", &doc.to_string()).expect_err("no camera").to_string();
    assert!(e.contains("mesh[0].camera") && e.contains("no perspective camera"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A node that holds a directional light (the sun comes from the scene file) still has its
/// children: the colonnade put under such a node loads every triangle and lamp.
#[test]
fn gltf_geometry_under_a_directional_light_node_is_kept() {
    let good = std::fs::read_to_string(root().join("assets/scenes/colonnade.gltf")).expect("asset");
    let mut doc: serde_json::Value = serde_json::from_str(&good).expect("json");
    let lights = doc["extensions"]["KHR_lights_punctual"]["lights"].as_array_mut().expect("lights");
    lights.push(serde_json::json!({"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 3.0}));
    let sun = lights.len() - 1;
    let scene = doc["scene"].as_u64().unwrap_or(0) as usize;
    let roots = doc["scenes"][scene]["nodes"].clone();
    let nodes = doc["nodes"].as_array_mut().expect("nodes");
    nodes.push(serde_json::json!({
        "name": "sun",
        "children": roots,
        "extensions": {"KHR_lights_punctual": {"light": sun}},
    }));
    let holder = nodes.len() - 1;
    doc["scenes"][scene]["nodes"] = serde_json::json!([holder]);
    let dir = std::env::temp_dir().join(format!("brume-gltf-sun-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let s = scene_with(&dir, "sun.gltf", &doc.to_string()).expect("loads");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(s.geometry.triangles.len(), 2 + 18 * 12, "every triangle under the sun's node");
    assert_eq!(s.fog.lights.len(), 3, "the lamps, not the directional light");
}
