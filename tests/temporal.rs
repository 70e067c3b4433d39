//! Temporal reprojection when lights or the camera change (docs/temporal.md): a light
//! switched off leaves at most 10% of its contribution after 2 frames, a light moving
//! 0.5 m a frame leaves no trail (its error against the reference at the last frame stays
//! near the still error), and so does a camera on the report's two paths and a flashlight
//! carried by a moving camera. All against the CPU reference, validation on.
use brume_cli::compare::{comparison, stats};
use brume_cli::image_io::RgbImage;
use brume_cli::render::{render, RenderOptions};
use brume_scene::Scene;
use brume_tests::scene;

const BASE: &str = "format = 1\n[camera]\nposition = [0.0, 1.7, 6.0]\nlook_at = [0.0, 1.5, -10.0]\n\
    width = 96\nheight = 54\n[fog]\nfar = 60.0\ntemporal = 0.9\n\
    [medium]\nscattering = [0.05, 0.05, 0.05]\nabsorption = [0.01, 0.01, 0.01]\nanisotropy = 0.3\n\
    [ambient]\nradiance = [0.01, 0.012, 0.015]\n\
    [[box]]\nmin = [-20.0, -1.0, -40.0]\nmax = [20.0, 0.0, 10.0]\n\
    [[box]]\nmin = [-3.0, 0.0, -8.0]\nmax = [-2.0, 4.0, -7.0]\n";

/// The reference's (S, T).
fn reference(s: &Scene) -> (RgbImage, RgbImage) {
    let img = brume_reference::render(s, s.width, s.height, &Default::default(), None);
    let rgb = |v: &[[f64; 3]]| brume_cli::reference::to_rgb(s.width, s.height, v);
    (rgb(&img.inscatter), rgb(&img.transmittance))
}

/// (S, T) after `n` frames along the scene's motion.
fn frames(s: &Scene, n: u32) -> (RgbImage, RgbImage) {
    let r = render(s, &RenderOptions { frames: n, validation: true, ..Default::default() }).expect("render");
    assert_eq!(r.validation_errors, 0);
    (r.inscatter, r.transmittance)
}

/// S relative RMSE outside the light cores of `at` (the scene at the compared frame).
fn error(at: &Scene, gpu: &(RgbImage, RgbImage), truth: &(RgbImage, RgbImage)) -> f64 {
    let c = comparison(&at.fog, (&gpu.0, &gpu.1), (&truth.0, &truth.1)).expect("sizes");
    c.inscatter_outside_cores.relative_rmse
}

#[test]
fn temporal_a_switched_off_light_is_gone_within_two_frames() {
    let s = scene(&format!(
        "{BASE}[[light]]\nkind = \"point\"\nposition = [1.0, 2.5, -6.0]\nintensity = [30.0, 25.0, 20.0]\nrange = 20.0\n\
         [[light]]\nkind = \"point\"\nposition = [-4.0, 2.0, -14.0]\nintensity = [20.0, 10.0, 40.0]\nrange = 20.0\n\
         off_from_frame = 14\n"
    ));
    let (on, off) = (reference(&s.at_frame(13)), reference(&s.at_frame(15)));
    let contribution = stats(&on.0, &off.0).expect("sizes").mean_ratio - 1.0;
    assert!(contribution > 0.05, "the light matters: {contribution}");
    // Frames 14 and 15 are the two after it went off.
    let left = stats(&frames(&s, 16).0, &off.0).expect("sizes").mean_ratio - 1.0;
    let fraction = left / contribution;
    eprintln!("switched off: {:.1}% of its contribution left after 2 frames", 100.0 * fraction);
    assert!(fraction.abs() <= 0.1, "{fraction}");
}

#[test]
fn temporal_a_moving_light_leaves_no_trail() {
    let light = |x: f32, motion: &str| {
        format!(
            "{BASE}[[light]]\nkind = \"point\"\nposition = [{x}, 2.0, -9.0]\nintensity = [30.0, 25.0, 20.0]\n\
             range = 20.0\n{motion}"
        )
    };
    let moving = scene(&light(-6.0, "motion = { translate = [0.5, 0.0, 0.0] }\n"));
    let still = scene(&light(1.5, ""));
    let truth = reference(&still);
    assert_eq!(moving.fog_at(15).lights, still.fog.lights, "frame 15 is the still scene");
    let e_still = error(&still, &frames(&still, 16), &truth);
    let e_moving = error(&still, &frames(&moving, 16), &truth);
    eprintln!("moving light after 16 frames: {e_moving:.4} against still {e_still:.4}");
    // The bound: at most 1.3x the still error (measured 1.01x; 86% error before
    // changed lights rejected their cells' history).
    assert!(e_moving < 1.3 * e_still, "{e_moving} vs {e_still}");
}

/// A flashlight: a spot 1.5 m ahead of a camera moving 0.2 m and turning 1° a frame, carried
/// along (`follow_camera`). Near its apex the cone is narrower than a froxel column: the
/// nodes clipped to the cone and a spot's larger near field take it (docs/light-cores.md,
/// "Spots near their apex"; at this size 24% outside the cores before, 2.2% now).
#[test]
fn temporal_a_flashlight_near_the_camera_matches_the_reference() {
    let camera =
        BASE.replace("width = 96\n", "motion = { translate = [0.2, 0.0, 0.0], yaw_deg = 1.0 }\nwidth = 96\n");
    let s = scene(&format!(
        "{camera}[[light]]\nkind = \"spot\"\nposition = [0.8, 1.4, 4.5]\ndirection = [0.0, -0.1, -1.0]\n\
         inner_angle_deg = 12.0\nouter_angle_deg = 22.0\nintensity = [200.0, 180.0, 150.0]\nrange = 40.0\n\
         follow_camera = true\n"
    ));
    let at = s.at_frame(16);
    let truth = reference(&at);
    let mut exact = s.clone();
    exact.fog.settings.temporal = None;
    let e_exact = error(&at, &frames(&exact, 17), &truth);
    let e_temporal = error(&at, &frames(&s, 17), &truth);
    eprintln!("flashlight at frame 16: exact frame {e_exact:.4}, temporal {e_temporal:.4}");
    assert!(e_exact < 0.05, "exact frame {e_exact}");
    assert!(e_temporal < 1.3 * e_exact, "temporal {e_temporal} against exact {e_exact}");
}

/// `name` (an asset scene, temporal on as its file says) at 320×180, as `brume report`
/// measures it.
fn asset(name: &str) -> Scene {
    Scene::load(&brume_tests::root().join("assets/scenes").join(name))
        .expect("asset scene")
        .with_size(320, 180)
}

#[test]
fn temporal_a_moving_camera_stays_near_the_still_error() {
    // A shafts scene (the sun's shadow per cell: the sharp history and the moving cells'
    // two sun nodes) and a lamp in a dense box (its cells start again in motion). Each
    // path ends on the scene's own view, so the still reference is the truth at its last
    // frame (docs/temporal.md, "In motion").
    for name in ["god_rays.toml", "lamp_in_smoke.toml"] {
        let s = asset(name);
        let truth = reference(&s);
        let e_still = error(&s, &frames(&s, 8), &truth);
        for path in brume_cli::motion::PATHS {
            let moving = brume_cli::motion::along(&s, path, 17).expect("a named path");
            let gpu = frames(&moving, 17);
            let e_moving = error(&s, &gpu, &truth);
            let bias = stats(&gpu.0, &truth.0).expect("sizes").mean_ratio - 1.0;
            eprintln!("{name} {path}: {e_moving:.4} against still {e_still:.4}, bias {:+.2}%", 100.0 * bias);
            // The bounds: at most 1.3x the still error, no bias beyond 0.5%
            // (measured at 320x180: god_rays 1.09x / 1.10x, lamp_in_smoke 1.04x / 1.04x;
            // 1.50x / 1.40x and 1.30x / 1.69x before the sharp history).
            assert!(e_moving < 1.3 * e_still, "{name} {path}: {e_moving} vs {e_still}");
            assert!(bias.abs() < 0.005, "{name} {path}: bias {bias}");
        }
    }
}

#[test]
fn temporal_the_checkerboard_keeps_the_still_error() {
    // Half the columns a still frame, each cell two sun strata every other frame
    // (docs/temporal.md, "The checkerboard"). After 8 still frames it must be on (not the
    // image of every column every frame) and within 1.1x of every column's error (measured
    // here 0.995x; with one sun node a cell it was 1.37x). At 160x90 a pixel is a froxel
    // column, so nothing hides the cells' noise.
    let s = asset("god_rays.toml").with_size(160, 90);
    assert!(s.fog.settings.checkerboard, "on by default");
    let truth = reference(&s);
    let mut every_column = s.clone();
    every_column.fog.settings.checkerboard = false;
    let (half, every) = (frames(&s, 8), frames(&every_column, 8));
    let (e_half, e_every) = (error(&s, &half, &truth), error(&s, &every, &truth));
    let apart = stats(&half.0, &every.0).expect("sizes").relative_rmse;
    eprintln!("checkerboard: {e_half:.4} against every column {e_every:.4}; apart {apart:.2e}");
    assert!(apart > 1e-4, "the checkerboard is on: {apart}");
    assert!(e_half < 1.1 * e_every, "{e_half} vs every column {e_every}");
}
