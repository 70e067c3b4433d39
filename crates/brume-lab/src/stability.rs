//! `brume stability`: the fog on stiff and extreme inputs, on the GPU with validation on,
//! each case checked against its closed form (or a bound where none exists) and for
//! finite, physical output: every texel finite, 0 ≤ T ≤ 1, S ≥ 0 and below the case's
//! analytic bound. Absurd input must be refused with an error naming the field.
//!
//! Data flow: [`cases`] (scene text + what to expect) → [`run_case`] (render at the
//! case's size, compare per pixel in f64) → [`Row`]s → [`table`] / JSON.
use crate::render::{render, RenderOptions};
use brume_fog::FogScene;
use brume_reference::closed_form::{phase_hg, point_light_no_extinction};
use glam::DVec3;

mod media;
use media::media_and_temporal;

/// One line of the table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// What the case is.
    pub case: String,
    /// `energy_conserving` (the default scheme), `riemann`, or `input` for refusals.
    pub scheme: &'static str,
    /// Largest error against the closed form over the checked pixels: relative for S
    /// (floor 1e-4 of the image's largest S), absolute for T. `None`: bound-only case.
    pub max_error: Option<f64>,
    /// The bound `max_error` must stay under.
    pub tolerance: Option<f64>,
    /// Non-finite texels in S, T and the composite.
    pub non_finite: usize,
    /// 0 ≤ T ≤ 1, S ≥ 0 and S below the case's analytic bound everywhere.
    pub bounded: bool,
    /// Validation errors of the render.
    pub validation_errors: u32,
    /// All of the above hold (for a refusal: the error named the field).
    pub pass: bool,
    /// Whether a failure fails the suite (the default scheme, and every refusal).
    pub gating: bool,
    /// What was seen.
    pub note: String,
}

/// What a GPU case is checked against.
#[derive(Clone, Debug, Default)]
struct Expect {
    /// View depth of an opaque wall facing the camera; `None`: rays end at the fog range.
    wall: Option<f64>,
    /// The medium is bounded and the camera inside: rays end where they leave it.
    inside_bounds: bool,
    /// Compare against the closed form with this tolerance; `None`: bound-only.
    tolerance: Option<f64>,
    /// Pixels within this angle (degrees) of the sun or a light are left out of the error.
    core_deg: f64,
    /// Check S against the homogeneous bound (E·p_max + L)·σs/σt: it holds with shadows and
    /// any density profile of one albedo, not with local lights (S grows as 1/h near one).
    sun_bound: bool,
    /// Frames to render (temporal rows); 0 or 1: one.
    frames: u32,
    /// At this frame, NaN stored into half the temporal history's texels (test hook).
    poison_history_at: Option<u32>,
}

enum Kind {
    Gpu {
        text: String,
        size: [u32; 2],
        expect: Expect,
    },
    /// Scene text that must fail to load or render with an error containing the field.
    Refuse {
        text: String,
        size: [u32; 2],
        field: &'static str,
    },
    /// A Rust-API call that must be refused with an error naming the field.
    Api(fn() -> std::result::Result<(), brume_fog::InputError>, &'static str),
}

struct Case {
    name: String,
    scheme: &'static str,
    kind: Kind,
}

const SUN: &str = "[sun]\ndirection_to_sun = [0.3, 0.4, -0.866]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = false\n";

fn text(camera: &str, fog: &str, medium: &str, rest: &str) -> String {
    format!("format = 1\n[camera]\n{camera}\n[fog]\n{fog}\n[medium]\n{medium}\n{rest}")
}

fn homogeneous(sigma_t: f64, g: f64) -> String {
    format!(
        "scattering = [{:e}, {:e}, {:e}]\nabsorption = [{:e}, {:e}, {:e}]\nanisotropy = {g}",
        0.8 * sigma_t,
        0.7 * sigma_t,
        0.6 * sigma_t,
        0.2 * sigma_t,
        0.3 * sigma_t,
        0.4 * sigma_t
    )
}

const CAM: &str = "position = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, -1.0]";

fn cases(full: bool) -> Vec<Case> {
    let mut out = Vec::new();
    let mut gpu = |name: String, scheme, text: String, size, expect| {
        out.push(Case { name, scheme, kind: Kind::Gpu { text, size, expect } })
    };
    let exact = |tol| Expect { tolerance: Some(tol), sun_bound: true, ..Default::default() };
    // Stiff and vanishing slices: 64 linear slices of 1 m, so sigma_t * slice = sigma_t.
    for st in [0.0f64, 1e-8, 1e-6, 1e-4, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e4] {
        for (scheme, key) in [("energy_conserving", "energy_conserving"), ("riemann", "riemann")] {
            gpu(
                format!("slice sigma_t*d = {st:e}"),
                scheme,
                text(
                    CAM,
                    &format!("resolution = [16, 9, 64]\nfar = 64.0\ndepth_concentration = 0.0\nintegration = \"{key}\""),
                    &homogeneous(st, 0.5),
                    &format!("{SUN}[ambient]\nradiance = [0.01, 0.01, 0.01]\n"),
                ),
                [16, 9],
                exact(2e-4),
            );
        }
    }
    let ec = "energy_conserving";
    // Transmittance underflow over long dense paths.
    for (st, far) in [(1.0, 1e4), (0.1, 1e5)] {
        gpu(
            format!("dense path tau = {:e}", st * far),
            ec,
            text(CAM, &format!("resolution = [32, 18, 64]\nfar = {far:e}"), &homogeneous(st, 0.5), SUN),
            [32, 18],
            exact(2e-4),
        );
    }
    // Distances to an opaque wall, 1 mm to 100 km.
    for d in [1e-3f64, 1.0, 100.0, 1e4, 1e5] {
        let far = (2.0 * d).min(1e5);
        gpu(
            format!("wall at {d:e} m"),
            ec,
            text(
                "position = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, -1.0]\nnear = 1e-4",
                &format!("resolution = [32, 18, 64]\nfar = {far:e}"),
                &homogeneous(0.5 / d, 0.3),
                &format!(
                    "{SUN}[[box]]\nmin = [{:e}, {:e}, {:e}]\nmax = [{:e}, {:e}, {:e}]\n",
                    -20.0 * d,
                    -20.0 * d,
                    -2.0 * d,
                    20.0 * d,
                    20.0 * d,
                    -d
                ),
            ),
            [32, 18],
            Expect { wall: Some(d), ..exact(1e-3) },
        );
    }
    // Near planes from 0.1 mm to 10 m (fog in front of the near plane still counts).
    for near in [1e-4, 1e-2, 1.0, 10.0] {
        gpu(
            format!("near plane {near:e} m"),
            ec,
            text(
                &format!("{CAM}\nnear = {near:e}"),
                "resolution = [32, 18, 64]\nfar = 100.0",
                &homogeneous(0.02, 0.5),
                SUN,
            ),
            [32, 18],
            exact(2e-4),
        );
    }
    // Fog ranges up to 100 km with exponential slices.
    for far in [1e3, 1e4, 1e5] {
        for c in [4.0, 40.0] {
            gpu(
                format!("range {far:e} m, concentration {c}"),
                ec,
                text(
                    CAM,
                    &format!("resolution = [32, 18, 64]\nfar = {far:e}\ndepth_concentration = {c}"),
                    &homogeneous(3.0 / far, 0.5),
                    SUN,
                ),
                [32, 18],
                exact(1e-3),
            );
        }
    }
    // Radiance range of the sun.
    for e in [1e-6, 1.0, 1e6] {
        gpu(
            format!("sun illuminance {e:e}"),
            ec,
            text(
                CAM,
                "resolution = [32, 18, 64]\nfar = 100.0",
                &homogeneous(0.02, 0.5),
                &format!(
                    "[sun]\ndirection_to_sun = [0.3, 0.4, -0.866]\nilluminance = [{e:e}, {e:e}, {e:e}]\nshadows = false\ndimmed_by_medium = false\n"
                ),
            ),
            [32, 18],
            exact(2e-4),
        );
    }
    // Point lights: 1e6 W/sr, at a froxel centre, on the camera ray, at the camera.
    let light = |name: &str, pos: &str, tol: Option<f64>| {
        (
            name.to_string(),
            text(
                CAM,
                "resolution = [160, 90, 128]\nfar = 60.0",
                "scattering = [1e-6, 1e-6, 1e-6]",
                &format!("[[light]]\nkind = \"point\"\nposition = {pos}\nintensity = [1e6, 1e6, 1e6]\n"),
            ),
            Expect { tolerance: tol, core_deg: 2.0, ..Default::default() },
        )
    };
    for (name, t, e) in [
        light("point light 1e6 W/sr", "[2.0, 1.0, -10.0]", Some(0.05)),
        light("point light on the centre ray", "[0.0, 0.0, -10.0]", Some(0.05)),
        light("point light at the camera", "[0.0, 0.0, 0.0]", None),
    ] {
        gpu(name, ec, t, [160, 90], e);
    }
    // Henyey-Greenstein at its limits, the sun out of view (closed form) and in view (bound).
    for g in [-0.9999, 0.0, 0.9999] {
        gpu(
            format!("HG g = {g}, sun to the side"),
            ec,
            text(
                CAM,
                "resolution = [64, 36, 64]\nfar = 100.0",
                &homogeneous(0.02, g),
                "[sun]\ndirection_to_sun = [1.0, 0.0, 0.0]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = false\n",
            ),
            [64, 36],
            exact(2e-3),
        );
    }
    gpu(
        "HG g = 0.9999, sun in view".into(),
        ec,
        text(
            CAM,
            "resolution = [64, 36, 64]\nfar = 100.0",
            &homogeneous(0.02, 0.9999),
            "[sun]\ndirection_to_sun = [0.05, 0.05, 0.9975]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = false\n",
        ),
        [64, 36],
        Expect { sun_bound: true, ..Default::default() },
    );
    // Sun elevation: horizon, overhead, below the horizon (no ground: it lights the fog).
    for (name, dir) in [
        ("sun at the horizon", "[0.8, 0.0, -0.6]"),
        ("sun overhead", "[0.0, 1.0, 0.0]"),
        ("sun below the horizon", "[0.3, -0.5, -0.8124]"),
    ] {
        gpu(
            name.into(),
            ec,
            text(
                CAM,
                "resolution = [32, 18, 64]\nfar = 100.0",
                &homogeneous(0.02, 0.5),
                &format!("[sun]\ndirection_to_sun = {dir}\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\ndimmed_by_medium = false\n"),
            ),
            [32, 18],
            exact(1e-3),
        );
    }
    // Aspect ratios, output sizes and volume sizes.
    let g0 = homogeneous(0.02, 0.0);
    for (name, size) in [("aspect 1:8", [32, 256]), ("aspect 8:1", [256, 32]), ("output 1x1", [1, 1])] {
        gpu(name.into(), ec, text(CAM, "resolution = [16, 9, 32]\nfar = 100.0", &g0, SUN), size, exact(2e-4));
    }
    let big = if full { 8192 } else { 2048 };
    gpu(
        format!("output {big}x{big}"),
        ec,
        text(CAM, "resolution = [16, 9, 32]\nfar = 100.0", &g0, SUN),
        [big, big],
        exact(2e-4),
    );
    gpu(
        "volume 1x1x1".into(),
        ec,
        text(CAM, "resolution = [1, 1, 1]\nfar = 100.0", &g0, SUN),
        [32, 18],
        exact(2e-4),
    );
    // Thin ground fog seen from a hill far above it, 2 km of range: the density at the
    // segment starts underflows while the segment integrals overflow (0 * inf hazards).
    gpu(
        "steep ground fog 300 m below, range 2 km".into(),
        ec,
        text(
            "position = [0.0, 300.0, 0.0]\nlook_at = [0.0, 0.0, -1000.0]",
            "resolution = [32, 18, 64]\nfar = 2000.0",
            "scattering = [0.5, 0.5, 0.5]\nabsorption = [0.1, 0.1, 0.1]\nheight_falloff = 1.5",
            "[sun]\ndirection_to_sun = [0.3, 0.8, -0.5196]\nilluminance = [6.0, 5.5, 4.8]\nshadows = false\n\
             [[light]]\nkind = \"point\"\nposition = [0.0, 250.0, -300.0]\nintensity = [1e4, 1e4, 1e4]\n",
        ),
        [32, 18],
        Expect::default(),
    );
    // The camera inside a very dense bounded medium.
    gpu(
        "camera inside sigma_t = 1e4 bounds".into(),
        ec,
        text(
            CAM,
            "resolution = [32, 18, 64]\nfar = 100.0",
            &format!(
                "{}\nbounds = {{ min = [-5.0, -5.0, -5.0], max = [5.0, 5.0, 5.0] }}",
                homogeneous(1e4, 0.5)
            ),
            SUN,
        ),
        [32, 18],
        Expect { inside_bounds: true, ..exact(2e-4) },
    );
    // ESM: exponent sweep and a large depth range (shadowed, so no closed form: S is held
    // to the homogeneous bound (E·p_max + L)·σs/σt, which shadows can only lower).
    for k in [0.5, 4.0, 64.0, 1000.0] {
        for far in [100.0, 1e4] {
            gpu(
                format!("ESM sharpness {k}, range {far:e} m"),
                ec,
                text(
                    "position = [0.0, 2.0, 0.0]\nlook_at = [0.0, 3.0, -20.0]",
                    &format!("resolution = [32, 18, 64]\nfar = {far:e}\nsun_shadow_filter = \"esm\"\nesm_sharpness = {k}"),
                    &homogeneous(0.02, 0.5),
                    "[sun]\ndirection_to_sun = [0.2, 0.3, -0.932]\nilluminance = [6.0, 5.5, 4.8]\nshadows = true\ndimmed_by_medium = false\n\
                     [[box]]\nmin = [-30.0, 0.0, -31.0]\nmax = [-1.0, 20.0, -30.0]\n[[box]]\nmin = [1.0, 0.0, -31.0]\nmax = [30.0, 20.0, -30.0]\n\
                     [[box]]\nmin = [-3000.0, -1.0, -3000.0]\nmax = [3000.0, 0.0, 10.0]\n",
                ),
                [64, 36],
                Expect { sun_bound: true, ..Default::default() },
            );
        }
    }
    media_and_temporal(&mut gpu, ec);
    // Absurd input: refused with the field named, never sent to the GPU.
    let refuse = |name: &str, text: String, size, field| Case {
        name: name.into(),
        scheme: "input",
        kind: Kind::Refuse { text, size, field },
    };
    out.push(refuse(
        "volume 1024x1024x256",
        text(CAM, "resolution = [1024, 1024, 256]", &g0, SUN),
        [64, 36],
        "fog.resolution",
    ));
    out.push(refuse("output 16385x16", text(CAM, "", &g0, SUN), [16385, 16], "output_size"));
    out.push(refuse(
        "NaN scattering",
        text(CAM, "", "scattering = [nan, 0.0, 0.0]", SUN),
        [64, 36],
        "medium.scattering",
    ));
    out.push(refuse(
        "infinite sun",
        text(CAM, "", &g0, "[sun]\ndirection_to_sun = [0.0, 1.0, 0.0]\nilluminance = [inf, 1.0, 1.0]\n"),
        [64, 36],
        "sun.illuminance",
    ));
    out.push(refuse(
        "g = 1",
        text(CAM, "", "scattering = [0.1, 0.1, 0.1]\nanisotropy = 1.0", SUN),
        [64, 36],
        "medium.anisotropy",
    ));
    out.push(refuse(
        "fov 180",
        text(&format!("{CAM}\nfov_y_deg = 180.0"), "", &g0, SUN),
        [64, 36],
        "camera.fov_y_deg",
    ));
    out.push(refuse("fog range 1e6 m", text(CAM, "far = 1e6", &g0, SUN), [64, 36], "fog.far"));
    out.push(refuse(
        "sigma_t 1e300",
        text(CAM, "", "scattering = [1e300, 0.0, 0.0]", SUN),
        [64, 36],
        "medium.scattering",
    ));
    out.push(Case {
        name: "Rust API: NaN camera".into(),
        scheme: "input",
        kind: Kind::Api(api_nan_camera, "camera"),
    });
    out.push(Case {
        name: "Rust API: singular view matrix".into(),
        scheme: "input",
        kind: Kind::Api(api_singular_view, "camera.view"),
    });
    out.push(Case {
        name: "Rust API: NaN light".into(),
        scheme: "input",
        kind: Kind::Api(api_nan_light, "light[0].intensity"),
    });
    out
}

fn api_nan_camera() -> std::result::Result<(), brume_fog::InputError> {
    let mut s = FogScene::default();
    s.camera.position.x = f32::NAN;
    s.validate()
}

fn api_singular_view() -> std::result::Result<(), brume_fog::InputError> {
    let proj = glam::Mat4::perspective_infinite_reverse_rh(1.0, 1.0, 0.1);
    brume_fog::Camera::from_matrices(glam::Mat4::ZERO, proj).map(|_| ())
}

fn api_nan_light() -> std::result::Result<(), brume_fog::InputError> {
    let mut s = FogScene::default();
    s.lights
        .push(brume_fog::LocalLight { intensity: glam::Vec3::new(1.0, f32::NAN, 1.0), ..Default::default() });
    s.validate()
}

/// The closed form (S, T) of a pixel: homogeneous medium, undimmed unshadowed sun,
/// uniform ambient, point lights without extinction; the ray ends at `t_end`.
fn closed_form(fog: &FogScene, d: DVec3, t_end: f64) -> ([f64; 3], [f64; 3]) {
    let m = &fog.medium;
    let (ss, st) = (m.scattering.as_dvec3(), m.extinction().as_dvec3());
    let g = m.anisotropy as f64;
    let o = fog.camera.position.as_dvec3();
    let mut s = [0.0; 3];
    let mut t = [1.0; 3];
    for c in 0..3 {
        let ome = brume_reference::closed_form::one_minus_exp_over_x(st[c] * t_end);
        t[c] = (-st[c] * t_end).exp();
        let mut radiance = fog.ambient.as_dvec3()[c];
        if let Some(sun) = &fog.sun {
            let l = sun.direction_to_sun.as_dvec3().normalize();
            radiance += sun.illuminance.as_dvec3()[c] * phase_hg(g, l.dot(d));
        }
        s[c] = radiance * ss[c] * t_end * ome;
        for light in &fog.lights {
            s[c] += point_light_no_extinction(
                light.intensity.as_dvec3()[c] * light.volumetric_scale as f64,
                ss[c],
                o.into(),
                d.into(),
                0.0,
                t_end,
                light.position.as_dvec3().into(),
            );
        }
    }
    (s, t)
}

/// The largest S the medium under this sun and sky can give, per channel: the largest over
/// the global medium and every fog volume of ((E·p_max(g) + L)·σs + emission)/σt. At any
/// point the source is Σ σt_i·a_i ≤ σt·max a_i, and ∫σt·T = 1 − T ≤ 1; shadows, noise,
/// edge fades and density textures only scale σt_i, which leaves each a_i as it is.
fn sun_bound(fog: &FogScene) -> [f64; 3] {
    let e = |c: usize| fog.sun.as_ref().map(|s| s.illuminance.as_dvec3()[c]).unwrap_or(0.0);
    let l = fog.ambient.as_dvec3();
    let p_max = |g: f64| {
        let g = g.abs();
        (1.0 + g) / (4.0 * std::f64::consts::PI * (1.0 - g) * (1.0 - g))
    };
    let m = &fog.medium;
    let mut parts =
        vec![(m.scattering.as_dvec3(), m.extinction().as_dvec3(), DVec3::ZERO, m.anisotropy as f64)];
    for v in &fog.volumes {
        let st = (v.scattering + v.absorption).as_dvec3();
        parts.push((v.scattering.as_dvec3(), st, v.emission.as_dvec3(), v.anisotropy as f64));
    }
    std::array::from_fn(|c| {
        parts
            .iter()
            .map(|(ss, st, em, g)| match (st[c] > 0.0, em[c] > 0.0) {
                (true, _) => ((e(c) * p_max(*g) + l[c]) * ss[c] + em[c]) / st[c],
                (false, true) => f64::INFINITY,
                (false, false) => 0.0,
            })
            .fold(0.0, f64::max)
    })
}

fn run_case(case: &Case) -> Row {
    let row = |max_error, tolerance, non_finite, bounded, validation_errors, pass, note: String| Row {
        case: case.name.clone(),
        scheme: case.scheme,
        max_error,
        tolerance,
        non_finite,
        bounded,
        validation_errors,
        pass,
        gating: case.scheme != "riemann",
        note,
    };
    match &case.kind {
        Kind::Api(f, field) => match f() {
            Err(e) if e.field.starts_with(field) => row(None, None, 0, true, 0, true, e.to_string()),
            Err(e) => row(None, None, 0, true, 0, false, format!("error does not name {field}: {e}")),
            Ok(()) => row(None, None, 0, true, 0, false, "accepted".into()),
        },
        Kind::Refuse { text, size, field } => {
            let result = brume_scene::Scene::parse(text, std::path::Path::new("stability.toml"))
                .map_err(|e| e.to_string())
                .and_then(|s| {
                    let opts =
                        RenderOptions { width: Some(size[0]), height: Some(size[1]), ..Default::default() };
                    render(&s, &opts).map(|_| ()).map_err(|e| e.to_string())
                });
            match result {
                Err(e) if e.contains(field) => row(None, None, 0, true, 0, true, e),
                Err(e) => row(None, None, 0, true, 0, false, format!("error does not name {field}: {e}")),
                Ok(()) => row(None, None, 0, true, 0, false, "accepted".into()),
            }
        }
        Kind::Gpu { text, size, expect } => {
            let scene = match brume_scene::Scene::parse(text, std::path::Path::new("stability.toml")) {
                Ok(s) => s,
                Err(e) => return row(None, expect.tolerance, 0, false, 0, false, format!("refused: {e}")),
            };
            let opts = RenderOptions {
                width: Some(size[0]),
                height: Some(size[1]),
                frames: expect.frames.max(1),
                validation: true,
                poison_history_at: expect.poison_history_at,
                ..Default::default()
            };
            let r = match render(&scene, &opts) {
                Ok(r) => r,
                Err(e) => {
                    return row(None, expect.tolerance, 0, false, 0, false, format!("render failed: {e}"))
                }
            };
            check(&scene.with_size(size[0], size[1]).fog, &r, *size, expect, row)
        }
    }
}

#[allow(clippy::type_complexity)]
fn check(
    fog: &FogScene,
    r: &crate::render::RenderResult,
    [w, h]: [u32; 2],
    e: &Expect,
    row: impl Fn(Option<f64>, Option<f64>, usize, bool, u32, bool, String) -> Row,
) -> Row {
    let non_finite = [&r.inscatter, &r.transmittance, &r.final_color]
        .iter()
        .map(|i| i.pixels.iter().flatten().filter(|v| !v.is_finite()).count())
        .sum::<usize>();
    let bound = sun_bound(fog);
    let mut bounded = true;
    let mut worst_bound = String::new();
    for (s, t) in r.inscatter.pixels.iter().zip(&r.transmittance.pixels) {
        for c in 0..3 {
            let (s, t) = (s[c] as f64, t[c] as f64);
            let over = e.sun_bound && s > bound[c] * (1.0 + 1e-3) + 1e-30;
            if !(-1e-6..=1.0 + 1e-6).contains(&t) || s < 0.0 || over {
                if bounded {
                    worst_bound = format!("S {s:e} (bound {:e}), T {t:e}", bound[c]);
                }
                bounded = false;
            }
        }
    }
    let mut max_error = None;
    if let Some(_tol) = e.tolerance {
        let o = fog.camera.position.as_dvec3();
        let dirs: Vec<DVec3> = fog
            .lights
            .iter()
            .map(|l| (l.position.as_dvec3() - o).normalize_or_zero())
            .chain(fog.sun.as_ref().map(|s| s.direction_to_sun.as_dvec3().normalize()))
            .collect();
        let cos_core = e.core_deg.to_radians().cos();
        let mut expected = Vec::with_capacity((w * h) as usize);
        for j in 0..h {
            for i in 0..w {
                let (d, sec) = brume_reference::pixel_ray(fog, i, j, w, h);
                let mut t_end = fog.settings.far as f64 * sec;
                if let Some(wall) = e.wall {
                    t_end = t_end.min(wall * sec);
                }
                if e.inside_bounds {
                    if let Some(b) = &fog.medium.bounds {
                        let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
                        let exit = (0..3)
                            .map(|k| {
                                if d[k] > 0.0 {
                                    (hi[k] - o[k]) / d[k]
                                } else if d[k] < 0.0 {
                                    (lo[k] - o[k]) / d[k]
                                } else {
                                    f64::INFINITY
                                }
                            })
                            .fold(f64::INFINITY, f64::min);
                        t_end = t_end.min(exit);
                    }
                }
                let core = e.core_deg > 0.0 && dirs.iter().any(|l| l.dot(d) > cos_core);
                expected.push((closed_form(fog, d, t_end), core));
            }
        }
        let s_max = expected.iter().flat_map(|((s, _), _)| *s).fold(0.0, f64::max);
        let floor = (1e-4 * s_max).max(1e-300);
        let mut worst: f64 = 0.0;
        for (k, ((s_cf, t_cf), core)) in expected.iter().enumerate() {
            if *core {
                continue;
            }
            for c in 0..3 {
                let s_err = (r.inscatter.pixels[k][c] as f64 - s_cf[c]).abs() / s_cf[c].abs().max(floor);
                let t_err = (r.transmittance.pixels[k][c] as f64 - t_cf[c]).abs();
                worst = worst.max(s_err).max(t_err);
            }
        }
        max_error = Some(worst);
    }
    let within = match (max_error, e.tolerance) {
        (Some(m), Some(t)) => m <= t,
        _ => true,
    };
    let pass = non_finite == 0 && bounded && within && r.validation_errors == 0;
    let note = if !bounded {
        format!("out of bounds: {worst_bound}")
    } else if non_finite > 0 {
        format!("{non_finite} non-finite texels")
    } else if !within {
        "error above tolerance".into()
    } else {
        String::new()
    };
    row(max_error, e.tolerance, non_finite, bounded, r.validation_errors, pass, note)
}

/// Runs every case (`full`: the 8192² output too), printing each row as it finishes when
/// `progress`.
pub fn run(full: bool, progress: bool) -> Vec<Row> {
    cases(full)
        .iter()
        .map(|c| {
            let r = run_case(c);
            if progress {
                eprintln!("{}", line(&r));
            }
            r
        })
        .collect()
}

fn line(r: &Row) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:.2e}")).unwrap_or_else(|| "-".into());
    format!(
        "{:<40} {:<18} {:>10} {:>10} {:>10} {:>6} {:<5} {}",
        r.case,
        r.scheme,
        f(r.max_error),
        f(r.tolerance),
        r.non_finite,
        r.validation_errors,
        if r.pass {
            "pass"
        } else if r.gating {
            "FAIL"
        } else {
            "fail"
        },
        r.note
    )
}

/// The table as text.
pub fn table(rows: &[Row]) -> String {
    let mut out = format!(
        "{:<40} {:<18} {:>10} {:>10} {:>10} {:>6} {:<5} {}\n",
        "case", "scheme", "max error", "tolerance", "non-finite", "valid.", "", "note"
    );
    for r in rows {
        out.push_str(&line(r));
        out.push('\n');
    }
    out
}
