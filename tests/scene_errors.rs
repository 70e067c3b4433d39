//! Bad scene files give errors that name the file, the key and the problem.
use brume_scene::Scene;
use brume_tests::root;
use std::path::Path;

const GOOD: &str = r#"format = 1
[camera]
position = [0.0, 2.0, 0.0]
look_at = [0.0, 2.0, -10.0]
[medium]
scattering = [0.01, 0.01, 0.01]
[sun]
direction_to_sun = [0.0, 1.0, 0.0]
illuminance = [1.0, 1.0, 1.0]
"#;

fn err(text: &str) -> String {
    Scene::parse(text, Path::new("/scenes/bad.toml")).expect_err("must be rejected").to_string()
}

#[test]
fn the_good_scene_parses() {
    Scene::parse(GOOD, Path::new("/scenes/good.toml")).expect("parses");
}

#[test]
fn unknown_keys_are_named() {
    let e = err(&GOOD.replace("[medium]", "[medium]\nscatering = [1.0, 1.0, 1.0]"));
    assert!(e.contains("bad.toml") && e.contains("scatering"), "{e}");
}

#[test]
fn wrong_types_are_named() {
    let e = err(&GOOD.replace("look_at = [0.0, 2.0, -10.0]", "look_at = \"north\""));
    assert!(e.contains("bad.toml") && e.contains("look_at"), "{e}");
}

#[test]
fn nan_and_inf_are_rejected() {
    let e = err(&GOOD.replace("scattering = [0.01, 0.01, 0.01]", "scattering = [nan, 0.01, 0.01]"));
    assert!(e.contains("medium.scattering") && e.contains("finite"), "{e}");
    let e = err(&GOOD.replace("illuminance = [1.0, 1.0, 1.0]", "illuminance = [inf, 1.0, 1.0]"));
    assert!(e.contains("sun.illuminance"), "{e}");
}

#[test]
fn negative_coefficients_are_rejected() {
    let e = err(&GOOD.replace("[medium]", "[medium]\nabsorption = [0.0, -0.1, 0.0]"));
    assert!(e.contains("medium.absorption") && e.contains("negative"), "{e}");
}

#[test]
fn zero_length_directions_are_rejected() {
    let e = err(&GOOD.replace("direction_to_sun = [0.0, 1.0, 0.0]", "direction_to_sun = [0.0, 0.0, 0.0]"));
    assert!(e.contains("sun.direction_to_sun") && e.contains("zero-length"), "{e}");
}

#[test]
fn missing_mesh_files_are_named() {
    let e = err(&format!("{GOOD}\n[[mesh]]\npath = \"nowhere.obj\"\n"));
    assert!(e.contains("mesh[0].path") && e.contains("nowhere.obj"), "{e}");
}

#[test]
fn malformed_obj_is_an_error_not_a_panic() {
    let dir = std::env::temp_dir().join(format!("brume-bad-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let text = format!("{GOOD}\n[[mesh]]\npath = \"bad.obj\"\n");
    let e = Scene::parse(&text, &dir.join("scene.toml")).expect_err("bad OBJ").to_string();
    assert!(e.contains("bad.obj"), "{e}");
}

#[test]
fn absurd_settings_are_rejected() {
    let e = err(&GOOD.replace("[medium]", "[fog]\nresolution = [0, 90, 64]\n[medium]"));
    assert!(e.contains("fog.resolution"), "{e}");
    let e = err(&GOOD.replace("[medium]", "[medium]\nanisotropy = 1.0"));
    assert!(e.contains("medium.anisotropy"), "{e}");
    let e = err(&GOOD.replace("format = 1", "format = 7"));
    assert!(e.contains("format"), "{e}");
}

#[test]
fn asset_obj_loads() {
    let s = Scene::load(&root().join("assets/scenes/default.toml")).expect("default scene");
    assert!(s.geometry.triangles.len() >= 2 && !s.geometry.boxes.is_empty());
}

#[test]
fn bad_noise_and_fog_volumes_are_named() {
    let noise = |n: &str| err(&GOOD.replace("[medium]", &format!("[medium]\nnoise = {{ {n} }}")));
    let e = noise("amplitude = 1.5");
    assert!(e.contains("medium.noise.amplitude") && e.contains("[0, 1]"), "{e}");
    let e = noise("amplitude = 0.5, octaves = 9");
    assert!(e.contains("medium.noise.octaves"), "{e}");
    let e = noise("amplitude = 0.5, frequency = -1.0");
    assert!(e.contains("medium.noise.frequency"), "{e}");
    let e = noise("amplitude = 0.5, wind = [nan, 0.0, 0.0]");
    assert!(e.contains("medium.noise.wind"), "{e}");
    let vol = |v: &str| err(&format!("{GOOD}[[volume]]\n{v}\n"));
    let e = vol("shape = \"cone\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]");
    assert!(e.contains("volume[0].shape") && e.contains("cone"), "{e}");
    let e = vol("shape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]");
    assert!(e.contains("volume[0].radius"), "{e}");
    let e = vol("shape = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 0.0, 1.0]");
    assert!(e.contains("volume[0].half_extents"), "{e}");
    let e =
        vol("shape = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\nanisotropy = 1.0");
    assert!(e.contains("volume[0].anisotropy"), "{e}");
    let e = vol("shape = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\nedge_fade = 2.0");
    assert!(e.contains("volume[0].edge_fade"), "{e}");
    let e = vol("shape = \"ellipsoid\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\n\
                 density_texture = \"smoke_16.f32\"\ndensity_size = [16, 16, 16]");
    assert!(e.contains("volume[0]"), "{e}");
    let e = vol("shape = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\n\
                 density_texture = \"missing.f32\"\ndensity_size = [4, 4, 4]");
    assert!(e.contains("volume[0].density_texture") && e.contains("missing.f32"), "{e}");
}

#[test]
fn a_density_texture_of_the_wrong_size_names_the_file() {
    let dir = std::env::temp_dir().join(format!("brume-texture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("t.f32"), [0u8; 4 * 7]).expect("write");
    let text = format!(
        "{GOOD}[[volume]]\nshape = \"box\"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\n\
         density_texture = \"t.f32\"\ndensity_size = [2, 2, 2]\n"
    );
    let e = Scene::parse(&text, &dir.join("scene.toml")).expect_err("rejected").to_string();
    assert!(e.contains("t.f32") && e.contains("7 values"), "{e}");
    std::fs::write(dir.join("t.f32"), f32::NAN.to_le_bytes().repeat(8)).expect("write");
    let e = Scene::parse(&text, &dir.join("scene.toml")).expect_err("rejected").to_string();
    assert!(e.contains("t.f32") && e.contains("texels[0]"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
