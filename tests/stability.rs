//! The stability suite (`brume stability`) in CI: every default-scheme row passes, the
//! Riemann sum shows where it breaks, and a bounded batch of random scenes renders
//! finite and physical on the GPU.
use brume_cli::stability::{run, table};
use brume_tests::{render_validated, scene};

#[test]
fn every_default_scheme_row_of_the_stability_suite_passes() {
    let rows = run(false, false);
    let text = table(&rows);
    eprintln!("{text}");
    let failed: Vec<&str> = rows.iter().filter(|r| r.gating && !r.pass).map(|r| r.case.as_str()).collect();
    assert!(failed.is_empty(), "failed: {failed:?}\n{text}");
    // The table must show the AC4 sum failing once slices are no longer thin, and the
    // energy-conserving form holding there.
    let riemann_fails = rows.iter().any(|r| r.scheme == "riemann" && r.case.contains("= 1e0") && !r.pass);
    assert!(riemann_fails, "the Riemann sum should break at sigma_t*d = 1\n{text}");
    assert!(rows.len() > 60, "{} rows", rows.len());
    // The heterogeneous and temporal rows are each there (a texture row whose file could
    // not be written would otherwise just be missing).
    for name in [
        "noise after 1.3e5 s of wind",
        "noise, camera at x = 1e6 m",
        "noise, 8 octaves at 10 cells/m",
        "camera inside a box volume of sigma_t 1e3",
        "sphere volume 1 mm across",
        "box volume 1e4 m across",
        "64 overlapping spheres",
        "emission only (absorbing 1e-2)",
        "density texture 1x1x1",
        "density texture 256x128x128",
        "density texture of 1e6",
        "density texture of denormals",
        "temporal 16 frames, homogeneous",
        "temporal 16 frames, NaN stored in the history at frame 8",
        "temporal 16 frames, noise and a dense volume",
    ] {
        assert!(rows.iter().any(|r| r.case == name), "no row {name:?}\n{text}");
    }
}

/// A small deterministic generator (xorshift), so the batch is the same in every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// 10^u for u uniform in [lo, hi].
    fn log(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(lo + (hi - lo) * self.next())
    }
}

#[test]
fn a_batch_of_random_extreme_scenes_renders_finite_and_physical() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for k in 0..8 {
        let st = rng.log(-6.0, 3.0);
        let g = (rng.next() * 2.0 - 1.0) * 0.9999;
        let e = rng.log(-6.0, 6.0);
        let i = rng.log(-3.0, 6.0);
        let far = rng.log(0.0, 5.0);
        let c = rng.next() * 40.0;
        let near = rng.log(-4.0, 0.0).min(far * 0.5);
        let falloff = rng.next() * 0.5;
        let (lx, ly, lz) = (rng.next() * 10.0 - 5.0, rng.next() * 4.0, -rng.next() * 20.0);
        let text = format!(
            "format = 1\n[camera]\nposition = [0.0, 1.0, 0.0]\nlook_at = [0.3, 1.2, -10.0]\nnear = {near:e}\n\
             [fog]\nresolution = [24, 14, 32]\nfar = {far:e}\ndepth_concentration = {c}\n\
             [medium]\nscattering = [{:e}, {:e}, {:e}]\nabsorption = [{:e}, 0.0, {:e}]\nanisotropy = {g}\nheight_falloff = {falloff}\n\
             [sun]\ndirection_to_sun = [0.2, 0.5, -0.8426]\nilluminance = [{e:e}, {e:e}, {e:e}]\n\
             [[light]]\nkind = \"point\"\nposition = [{lx}, {ly}, {lz}]\nintensity = [{i:e}, {i:e}, {i:e}]\nshadows = true\n\
             [[box]]\nmin = [-3.0, 0.0, -8.0]\nmax = [3.0, 3.0, -7.0]\n",
            0.8 * st,
            0.5 * st,
            0.2 * st,
            0.2 * st,
            0.1 * st
        );
        let s = scene(&text);
        let r = render_validated(&s, 48, 27, 1);
        for (what, img) in [("S", &r.inscatter), ("T", &r.transmittance), ("final", &r.final_color)] {
            for v in img.pixels.iter().flatten() {
                assert!(v.is_finite() && *v >= 0.0, "scene {k} ({text}): {what} has {v}");
            }
        }
        assert!(r.transmittance.pixels.iter().flatten().all(|&t| t <= 1.0 + 1e-6), "scene {k}: T > 1");
    }
}
