//! Nasty but valid settings render with zero validation errors and finite, physical
//! outputs (S ≥ 0, 0 ≤ T ≤ 1). The full stability suite is `brume stability` (later).
use brume_tests::{render_validated, scene};

fn case(name: &str, medium: &str, extra: &str) {
    let text = format!(
        "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.5, -20.0]\nnear = 0.001\n\
         [fog]\nresolution = [32, 18, 24]\nfar = 5000.0\ndepth_concentration = 30.0\n\
         [medium]\n{medium}\n\
         [sun]\ndirection_to_sun = [0.0, 0.2, -0.98]\nilluminance = [1e7, 1e7, 1e7]\ndimmed_by_medium = true\n\
         [[light]]\nkind = \"point\"\nposition = [0.0, 2.0, -0.5]\nintensity = [1e6, 1e6, 1e6]\n\
         [[box]]\nmin = [-5.0, 0.0, -12.0]\nmax = [5.0, 10.0, -11.0]\n{extra}"
    );
    let s = scene(&text);
    let r = render_validated(&s, 48, 27, 2);
    for (what, img) in [("S", &r.inscatter), ("T", &r.transmittance), ("final", &r.final_color)] {
        for v in img.pixels.iter().flatten() {
            assert!(v.is_finite() && *v >= 0.0, "{name}: {what} has {v}");
        }
    }
    assert!(r.transmittance.pixels.iter().flatten().all(|&t| t <= 1.0), "{name}: T > 1");
}

#[test]
fn stiff_medium() {
    case("stiff", "scattering = [80.0, 100.0, 120.0]\nabsorption = [20.0, 0.0, 0.0]\nanisotropy = 0.99", "");
}

#[test]
fn vanishing_medium() {
    case(
        "vanishing",
        "scattering = [1e-9, 0.0, 1e-12]\nabsorption = [0.0, 0.0, 0.0]\nanisotropy = -0.999",
        "",
    );
}

#[test]
fn steep_height_falloff_far_below_the_base() {
    case("falloff", "scattering = [0.05, 0.05, 0.05]\nheight_falloff = 3.0\nbase_height = 200.0", "");
}

#[test]
fn negative_falloff_in_a_bounded_medium() {
    case(
        "negative falloff",
        "scattering = [0.05, 0.05, 0.05]\nheight_falloff = -0.5\nbounds = { min = [-30.0, -1.0, -40.0], max = [30.0, 30.0, 5.0] }",
        "",
    );
}
