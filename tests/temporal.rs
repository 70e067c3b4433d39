//! Temporal reprojection when lights change (docs/temporal.md): a light switched off
//! leaves at most 10% of its contribution after 2 frames, and a light moving 0.5 m a frame
//! leaves no trail (its error against the reference at the last frame stays near the
//! still error). Both against the CPU reference, validation on.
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
