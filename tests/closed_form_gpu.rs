//! The GPU path against the closed forms of DESIGN.md, on lavapipe with validation on.
use brume_reference::closed_form::{homogeneous, phase_hg, point_light_no_extinction};
use brume_tests::{errors, render_validated, scene};
use glam::DVec3;

const SIGMA_S: [f64; 3] = [0.02, 0.03, 0.045];
const SIGMA_A: [f64; 3] = [0.01, 0.0, 0.005];
/// A thin medium: σt·d per slice of 1e-4 to 1e-2, where 1 − e^(−x) loses digits unless
/// evaluated carefully.
const THIN: f64 = 0.01;
const SUN: [f64; 3] = [6.0, 5.5, 4.8];
const AMBIENT: [f64; 3] = [0.05, 0.1, 0.2];

fn homogeneous_scene(res: [u32; 3], concentration: f32, g: f32, far: f32, scale: f64) -> String {
    format!(
        r#"format = 1
[camera]
position = [1.0, 2.0, 3.0]
look_at = [-4.0, 5.0, -20.0]
fov_y_deg = 55.0
[fog]
resolution = [{}, {}, {}]
far = {far}
depth_concentration = {concentration}
[medium]
scattering = [{}, {}, {}]
absorption = [{}, {}, {}]
anisotropy = {g}
[sun]
direction_to_sun = [0.3, 0.35, -0.887]
illuminance = [{}, {}, {}]
shadows = false
dimmed_by_medium = false
[ambient]
radiance = [{}, {}, {}]
"#,
        res[0],
        res[1],
        res[2],
        SIGMA_S[0] * scale,
        SIGMA_S[1] * scale,
        SIGMA_S[2] * scale,
        SIGMA_A[0] * scale,
        SIGMA_A[1] * scale,
        SIGMA_A[2] * scale,
        SUN[0],
        SUN[1],
        SUN[2],
        AMBIENT[0],
        AMBIENT[1],
        AMBIENT[2]
    )
}

/// Closed-form S and T for every pixel: the ray runs to the end of the fog range (view
/// depth `far`, so length far · sec).
fn homogeneous_expected(s: &brume_scene::Scene, w: u32, h: u32) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let cam = &s.fog.camera;
    let sun = s.fog.sun.as_ref().expect("sun").direction_to_sun.as_dvec3();
    let g = s.fog.medium.anisotropy as f64;
    let far = s.fog.settings.far as f64;
    // The scene's own (f32) values widened, so the oracle answers the same question.
    let (ss, sa) = (s.fog.medium.scattering.as_dvec3(), s.fog.medium.absorption.as_dvec3());
    let e = s.fog.sun.as_ref().expect("sun").illuminance.as_dvec3();
    let amb = s.fog.ambient.as_dvec3();
    let mut sv = Vec::new();
    let mut tv = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let ray: DVec3 = cam.pixel_ray(i, j, w, h).as_dvec3();
            let d = far * ray.length();
            let cos = sun.dot(ray.normalize());
            let mut sp = [0.0; 3];
            let mut tp = [0.0; 3];
            for c in 0..3 {
                let st = ss[c] + sa[c];
                let l_in = e[c] * phase_hg(g, cos) + amb[c];
                let (s_cf, tt) = homogeneous(l_in, ss[c], st, d);
                sp[c] = s_cf;
                tp[c] = tt;
            }
            sv.push(sp);
            tv.push(tp);
        }
    }
    (sv, tv)
}

fn check_homogeneous(res: [u32; 3], concentration: f32, g: f32, w: u32, h: u32, scale: f64) -> (f64, f64) {
    let s = scene(&homogeneous_scene(res, concentration, g, 120.0, scale)).with_size(w, h);
    let r = render_validated(&s, w, h, 1);
    let (es, et) = homogeneous_expected(&s, w, h);
    let (_, s_max) = errors(&r.inscatter.pixels, &es, 1e-6);
    let (_, t_max) = errors(&r.transmittance.pixels, &et, 1e-6);
    (s_max, t_max)
}

// The energy-conserving march reproduces the closed form for any slice layout, and the
// apply pass interpolates quantities that are exactly linear (optical depth) or constant
// (S / (1 − T)) in a homogeneous medium, so the only error left is float32 rounding.
// Measured on lavapipe: max relative error ≤ 2.8e-6 (S) and ≤ 5.3e-6 (T) over the cases
// below; bound 2e-5.
const FLOAT32_BOUND: f64 = 2e-5;

#[test]
fn homogeneous_sun_matches_closed_form_at_any_slicing_anisotropic() {
    // Volume xy equals the image, so the phase needs no interpolation across pixels.
    for (slices, c) in [(8, 0.0), (32, 4.0), (100, 12.0), (7, 1.5)] {
        let (s_err, t_err) = check_homogeneous([48, 27, slices], c, 0.6, 48, 27, 1.0);
        eprintln!("g=0.6 slices={slices} c={c}: max rel error S {s_err:.2e} T {t_err:.2e}");
        assert!(s_err < FLOAT32_BOUND && t_err < FLOAT32_BOUND, "slices={slices} c={c}: S {s_err} T {t_err}");
    }
}

#[test]
fn homogeneous_isotropic_matches_closed_form_with_any_volume_size() {
    // Isotropic phase: S/(1−T) is the same in every froxel, so even a volume coarser than
    // the image is exact.
    for (res, c) in [([20, 11, 9], 3.0), ([33, 40, 64], 0.0)] {
        let (s_err, t_err) = check_homogeneous(res, c, 0.0, 80, 45, 1.0);
        eprintln!("g=0 res={res:?} c={c}: max rel error S {s_err:.2e} T {t_err:.2e}");
        assert!(s_err < FLOAT32_BOUND && t_err < FLOAT32_BOUND, "res={res:?}: S {s_err} T {t_err}");
    }
}

#[test]
fn homogeneous_thin_medium_keeps_float32_precision() {
    // Per-slice optical depths of 1e-4 to 1e-2: where 1 − e^(−x) computed naively loses
    // up to 1e-4 relative (measured with the naive form: 6.9e-5, which this test rejects).
    for (slices, c) in [(64, 4.0), (128, 0.0)] {
        let (s_err, t_err) = check_homogeneous([48, 27, slices], c, 0.6, 48, 27, THIN);
        eprintln!("thin slices={slices} c={c}: max rel error S {s_err:.2e} T {t_err:.2e}");
        assert!(s_err < FLOAT32_BOUND && t_err < FLOAT32_BOUND, "thin slices={slices}: S {s_err} T {t_err}");
    }
}

fn point_scene(res: [u32; 3]) -> String {
    format!(
        r#"format = 1
[camera]
position = [0.0, 1.0, 0.0]
look_at = [0.0, 1.0, -10.0]
fov_y_deg = 60.0
[fog]
resolution = [{}, {}, {}]
far = 40.0
depth_concentration = 2.0
[medium]
scattering = [1e-5, 1e-5, 1e-5]
absorption = [0.0, 0.0, 0.0]
[[light]]
kind = "point"
position = [14.0, 1.5, -10.0]
intensity = [40.0, 20.0, 10.0]
"#,
        res[0], res[1], res[2]
    )
}

fn point_error(res: [u32; 3], w: u32, h: u32) -> f64 {
    let s = scene(&point_scene(res)).with_size(w, h);
    let r = render_validated(&s, w, h, 1);
    let cam = &s.fog.camera;
    let light = s.fog.lights[0].position.as_dvec3();
    let intensity = s.fog.lights[0].intensity.as_dvec3();
    let mut expected = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let ray = cam.pixel_ray(i, j, w, h).as_dvec3();
            let dir = ray.normalize();
            let t1 = 40.0 * ray.length();
            let o = cam.position.as_dvec3();
            let e = |c: usize| {
                point_light_no_extinction(intensity[c], 1e-5, o.into(), dir.into(), 0.0, t1, light.into())
            };
            expected.push([e(0), e(1), e(2)]);
        }
    }
    errors(&r.inscatter.pixels, &expected, 0.0).0
}

#[test]
fn point_light_matches_closed_form_within_discretisation_error() {
    // The froxel path samples the light at each froxel's centre, so its error is the
    // volume's discretisation error: it must shrink as the volume is refined. The medium
    // is thin enough (σt·d ≤ 5e-4) that the no-extinction closed form holds to 5e-4. The
    // light sits just outside the view (every ray passes it at ≥ 2.6 m): a light inside
    // the view puts a 1/h peak on a few pixels that no froxel grid resolves, and that
    // peak alone then dominates the RMSE.
    let coarse = point_error([40, 23, 32], 96, 54);
    let fine = point_error([80, 45, 64], 96, 54);
    let finer = point_error([160, 90, 128], 96, 54);
    eprintln!("point light relative RMSE: 40x23x32 {coarse:.4}, 80x45x64 {fine:.4}, 160x90x128 {finer:.4}");
    // Measured on lavapipe (96x54 image): 0.0141, 0.0022, 0.0003 — the error falls ~6x
    // per doubling. The bounds sit about 2x above the measurements.
    assert!(coarse < 0.03, "coarse {coarse}");
    assert!(fine < 0.005, "fine {fine}");
    assert!(finer < 0.001, "finer {finer}");
    assert!(fine < coarse && finer < fine, "error must fall with resolution: {coarse} {fine} {finer}");
}
