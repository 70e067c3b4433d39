//! The stability suite's rows for the heterogeneous medium and temporal reprojection:
//! density noise, fog volumes, density textures and temporal history at their extremes.
use super::{homogeneous, text, Expect, CAM, SUN};

/// Density noise, fog volumes, density textures and temporal reprojection at their
/// extremes: finite, 0 ≤ T ≤ 1, S within the medium's bound; temporal on a homogeneous
/// medium also against the closed form.
pub(super) fn media_and_temporal(
    gpu: &mut impl FnMut(String, &'static str, String, [u32; 2], Expect),
    ec: &'static str,
) {
    let bound = Expect { sun_bound: true, ..Default::default() };
    let fog = "resolution = [32, 18, 64]\nfar = 100.0";
    let cam_at = |x: f64| format!("position = [{x:e}, 2.0, 0.0]\nlook_at = [{x:e}, 2.0, -10.0]");
    let noisy = |noise: &str, st: f64| format!("{}\nnoise = {{ {noise} }}", homogeneous(st, 0.5));
    // A day and a half of wind (1.3e5 s at 1.5 m/s): the lattice origin 2e5 m away.
    gpu(
        "noise after 1.3e5 s of wind".into(),
        ec,
        format!(
            "time = 1.3e5\n{}",
            text(
                &cam_at(0.0),
                fog,
                &noisy("amplitude = 0.9, frequency = 0.12, octaves = 3, wind = [1.5, 0.0, -0.5]", 0.05),
                SUN
            )
        ),
        [32, 18],
        bound.clone(),
    );
    for (name, camera, noise, st) in [
        ("noise, camera at x = 1e6 m", cam_at(1e6), "amplitude = 0.9, frequency = 0.12, octaves = 3", 0.05),
        (
            "noise, 8 octaves at 10 cells/m",
            cam_at(0.0),
            "amplitude = 1.0, frequency = 10.0, octaves = 8",
            0.05,
        ),
        ("noise in sigma_t = 1e2", cam_at(0.0), "amplitude = 1.0, frequency = 0.5, octaves = 3", 1e2),
        ("noise in sigma_t = 1e-6", cam_at(0.0), "amplitude = 1.0, frequency = 0.5, octaves = 3", 1e-6),
    ] {
        gpu(name.into(), ec, text(&camera, fog, &noisy(noise, st), SUN), [32, 18], bound.clone());
    }
    let thin = homogeneous(0.01, 0.3);
    let volume = |shape: &str, extra: &str| {
        format!("[[volume]]\nshape = \"{shape}\"\nscattering = [0.3, 0.25, 0.2]\nabsorption = [0.05, 0.05, 0.05]\nanisotropy = 0.6\n{extra}\n")
    };
    for (name, rest) in [
        (
            "camera inside a box volume of sigma_t 1e3",
            "[[volume]]\nshape = \"box\"\ncenter = [0.0, 2.0, -2.0]\nhalf_extents = [5.0, 5.0, 5.0]\nscattering = [800.0, 700.0, 600.0]\nabsorption = [200.0, 300.0, 400.0]\n".to_string(),
        ),
        ("sphere volume 1 mm across", volume("sphere", "center = [0.0, 2.0, -3.0]\nradius = 5e-4")),
        ("box volume 1e4 m across", volume("box", "center = [0.0, 2.0, 0.0]\nhalf_extents = [5e3, 5e3, 5e3]")),
        (
            "64 overlapping spheres",
            (0..64)
                .map(|i| volume("sphere", &format!("center = [{:.2}, 2.0, -6.0]\nradius = 2.0", 0.01 * i as f64)))
                .collect::<String>(),
        ),
        (
            "emission only (absorbing 1e-2)",
            "[[volume]]\nshape = \"sphere\"\ncenter = [0.0, 2.0, -6.0]\nradius = 2.0\nabsorption = [0.01, 0.01, 0.01]\nemission = [1.0, 0.5, 0.25]\n".to_string(),
        ),
        (
            "ellipsoid, rotated, edge fade 1, emission",
            volume(
                "ellipsoid",
                "center = [0.0, 2.0, -8.0]\nhalf_extents = [4.0, 1.0, 2.0]\nrotation_deg = [30.0, 45.0, 60.0]\nedge_fade = 1.0\nemission = [0.5, 0.2, 0.1]",
            ),
        ),
    ] {
        gpu(name.into(), ec, text(&cam_at(0.0), fog, &thin, &format!("{SUN}{rest}")), [32, 18], bound.clone());
    }
    // Density textures: one texel, 2^22 texels (the most one frame uploads), texels of 1e6
    // and denormal texels (1e-40).
    let varied = |i: usize| (i.wrapping_mul(2_654_435_761) % 1000) as f32 / 250.0;
    type Texels<'a> = &'a dyn Fn(usize) -> f32;
    let textures: [(&str, [u32; 3], Texels); 4] = [
        ("density texture 1x1x1", [1, 1, 1], &varied),
        ("density texture 256x128x128", [256, 128, 128], &varied),
        ("density texture of 1e6", [8, 8, 8], &|i| if i % 3 == 0 { 1e6 } else { 0.5 }),
        ("density texture of denormals", [8, 8, 8], &|_| 1e-40),
    ];
    for (k, (name, size, value)) in textures.into_iter().enumerate() {
        let n = (size[0] * size[1] * size[2]) as usize;
        // One file per row, rewritten each run with the same texels.
        let file = std::env::temp_dir().join(format!("brume-stability-texture-{k}.f32"));
        let texels: Vec<u8> = (0..n).flat_map(|i| value(i).to_le_bytes()).collect();
        if std::fs::write(&file, texels).is_err() {
            continue; // the row then does not run; the suite's row count says so
        }
        let extra = format!(
            "center = [0.0, 2.0, -6.0]\nhalf_extents = [3.0, 2.0, 3.0]\ndensity_texture = {:?}\ndensity_size = {size:?}",
            file.display().to_string()
        );
        gpu(
            name.into(),
            ec,
            text(&cam_at(0.0), fog, &thin, &format!("{SUN}{}", volume("box", &extra))),
            [32, 18],
            bound.clone(),
        );
    }
    // Temporal reprojection: 16 still frames of a homogeneous medium converge to the closed
    // form; with noise and a dense volume they stay bounded.
    let temporal = "resolution = [16, 9, 32]\nfar = 100.0\ntemporal = 0.9";
    gpu(
        "temporal 16 frames, homogeneous".into(),
        ec,
        text(CAM, temporal, &homogeneous(0.02, 0.5), SUN),
        [16, 9],
        Expect { tolerance: Some(2e-4), sun_bound: true, frames: 16, ..Default::default() },
    );
    // NaN met by every history fetch at frame 8 (as from corrupted memory through the
    // trilinear filter): the history is dropped where it is not finite,
    // and the 8 frames after it converge to the same closed form.
    gpu(
        "temporal 16 frames, NaN stored in the history at frame 8".into(),
        ec,
        text(CAM, temporal, &homogeneous(0.02, 0.5), SUN),
        [16, 9],
        Expect {
            tolerance: Some(2e-4),
            sun_bound: true,
            frames: 16,
            poison_history_at: Some(8),
            ..Default::default()
        },
    );
    gpu(
        "temporal 16 frames, noise and a dense volume".into(),
        ec,
        text(
            &cam_at(0.0),
            &format!("{fog}\ntemporal = 0.95"),
            &noisy("amplitude = 1.0, frequency = 0.5, octaves = 4", 0.05),
            &format!("{SUN}[[volume]]\nshape = \"sphere\"\ncenter = [0.0, 2.0, -6.0]\nradius = 2.0\nscattering = [40.0, 40.0, 40.0]\nabsorption = [10.0, 10.0, 10.0]\n"),
        ),
        [32, 18],
        Expect { frames: 16, ..bound },
    );
}
