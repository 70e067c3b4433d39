//! Physics the froxel path must honour, each on the GPU with validation on: a shadowed
//! light behind a wall lights nothing in front of it; a light's `dimmed_by_medium` flag
//! changes the answer the way the reference says.
use brume_tests::{render_validated, scene};

const WALL: &str = "format = 1
[camera]
position = [0.0, 1.7, 0.0]
look_at = [0.0, 1.7, -10.0]
width = 96
height = 54
[fog]
far = 40.0
[medium]
scattering = [0.08, 0.08, 0.08]
absorption = [0.02, 0.02, 0.02]
[[box]]
min = [-200.0, -200.0, -10.5]
max = [200.0, 200.0, -10.0]
[[light]]
kind = \"point\"
position = [0.5, 2.0, -12.0]
intensity = [50.0, 50.0, 50.0]
";

fn mean(v: &[[f32; 3]]) -> f64 {
    v.iter().flatten().map(|&x| x as f64).sum::<f64>() / (v.len() * 3) as f64
}

#[test]
fn a_shadowed_light_behind_a_wall_lights_no_fog_in_front_of_it() {
    let open = render_validated(&scene(WALL), 96, 54, 1);
    let shadowed = render_validated(&scene(&format!("{WALL}shadows = true\n")), 96, 54, 1);
    let (lit, dark) = (mean(&open.inscatter.pixels), mean(&shadowed.inscatter.pixels));
    let worst = shadowed.inscatter.pixels.iter().flatten().fold(0.0f32, |m, &x| m.max(x)) as f64;
    eprintln!("unshadowed mean S {lit:.3e}, shadowed mean {dark:.3e}, shadowed max {worst:.3e}");
    // Without the shadow the light reaches the fog in front of the wall through it.
    assert!(lit > 1e-3, "the unshadowed light should light the fog: {lit}");
    // The stated bound: no pixel gets more than 1e-4 of the unshadowed mean.
    assert!(worst < 1e-4 * lit, "light leaks through the wall: max {worst} vs {lit}");
}

#[test]
fn a_shadowed_spot_behind_a_wall_lights_no_fog_in_front_of_it() {
    // The spot points through the wall at the camera: without its shadow map its cone
    // lights the fog in front of the wall.
    let spot = WALL.replace(
        "kind = \"point\"",
        "kind = \"spot\"\ndirection = [-0.0414, -0.0247, 0.9988]\nouter_angle_deg = 40.0",
    );
    let open = render_validated(&scene(&spot), 96, 54, 1);
    let shadowed = render_validated(&scene(&format!("{spot}shadows = true\n")), 96, 54, 1);
    let (lit, dark) = (mean(&open.inscatter.pixels), mean(&shadowed.inscatter.pixels));
    let worst = shadowed.inscatter.pixels.iter().flatten().fold(0.0f32, |m, &x| m.max(x)) as f64;
    eprintln!("spot: unshadowed mean S {lit:.3e}, shadowed mean {dark:.3e}, max {worst:.3e}");
    assert!(lit > 1e-3, "the unshadowed spot should light the fog: {lit}");
    assert!(worst < 1e-4 * lit, "light leaks through the wall: max {worst} vs {lit}");
    // With the wall behind the spot nothing occludes its cone: its shadow map must not
    // darken anything.
    let behind = spot.replace("-10.5]", "-14.5]").replace("-10.0]", "-14.0]");
    let free = mean(&render_validated(&scene(&behind), 96, 54, 1).inscatter.pixels);
    let free_shadowed =
        mean(&render_validated(&scene(&format!("{behind}shadows = true\n")), 96, 54, 1).inscatter.pixels);
    eprintln!("spot, wall behind: unshadowed {free:.4e}, shadowed {free_shadowed:.4e}");
    assert!((free_shadowed / free - 1.0).abs() < 0.01, "{free_shadowed} vs {free}");
}

#[test]
fn a_lights_dimming_flag_changes_the_gpu_answer_as_the_reference_does() {
    let base = WALL
        .replace("min = [-200.0, -200.0, -10.5]", "min = [-200.0, -200.0, -30.5]")
        .replace("max = [200.0, 200.0, -10.0]", "max = [200.0, 200.0, -30.0]");
    let (w, h) = (96, 54);
    let mut ratios = Vec::new();
    for flag in ["true", "false"] {
        let s = scene(&format!("{base}dimmed_by_medium = {flag}\n"));
        let gpu = render_validated(&s, w, h, 1);
        let r = brume_reference::render(&s, w, h, &Default::default(), None);
        let reference: Vec<[f32; 3]> = r.inscatter.iter().map(|p| p.map(|x| x as f32)).collect();
        ratios.push((mean(&gpu.inscatter.pixels), mean(&reference)));
    }
    let (dimmed, undimmed) = (ratios[0], ratios[1]);
    eprintln!("dimmed GPU/ref {:?}, undimmed GPU/ref {:?}", dimmed, undimmed);
    for (gpu, reference) in [dimmed, undimmed] {
        assert!((gpu / reference - 1.0).abs() < 0.03, "GPU {gpu} vs reference {reference}");
    }
    // sigma_t = 0.1 /m with the light 12 m away: dimming takes away well over half.
    assert!(dimmed.1 < 0.6 * undimmed.1, "{dimmed:?} {undimmed:?}");
}
