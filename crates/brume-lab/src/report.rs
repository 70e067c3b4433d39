//! `brume report`: error against run time. For each scene, sweeps what trades accuracy for
//! time in the froxel path (volume size, slices, depth concentration, integration scheme,
//! sun shadow filter and resolution) and, as the peer, the per-pixel ray march (steps,
//! stratified or jittered); times each at a stated output size and measures its S and T
//! against the CPU reference (cached per scene file and size); writes report.csv,
//! report.json, report.md and error_vs_time.{svg,png}.
use crate::compare::{comparison, Stats};
use crate::image_io::{read_exr, write_exr, RgbImage};
use crate::render::{render, RenderOptions};
use crate::{LabError, Result};
use brume_fog::{Integration, RayMarchSettings, SunShadowFilter};
use brume_scene::Scene;
use std::path::{Path, PathBuf};

/// How to run a report.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// The short sweep, at the quick sizes.
    pub quick: bool,
    /// Output size the GPU times are taken at.
    pub timing_size: [u32; 2],
    /// Output size the error is measured at (the reference's).
    pub error_size: [u32; 2],
    /// Frames per timing render (the first is not timed).
    pub frames: u32,
    /// Where cached references live.
    pub cache: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
}

impl ReportOptions {
    /// The defaults: full (1920×1080 timing, 576×324 error, 4 frames) or quick (640×360,
    /// 288×162, 3 frames). The error sizes are not multiples of the froxel widths swept
    /// (80, 160, 320), so pixels fall between froxel centres at every offset, as they do at
    /// 1080p: at a size equal to the grid, each pixel would sit on a column centre, where
    /// the froxel path is exact, and the interpolation error would not show.
    pub fn new(quick: bool, out: &Path) -> ReportOptions {
        ReportOptions {
            quick,
            timing_size: if quick { [640, 360] } else { [1920, 1080] },
            error_size: if quick { [288, 162] } else { [576, 324] },
            frames: if quick { 3 } else { 4 },
            cache: out.join("reference-cache"),
            progress: true,
        }
    }
}

/// One configuration of the sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// `froxel`, `march` (stratified) or `march-jittered`.
    pub method: String,
    /// Froxel volume width × height × slices.
    pub resolution: Option<[u32; 3]>,
    /// Froxel depth concentration.
    pub depth_concentration: Option<f32>,
    /// `energy_conserving` or `riemann`.
    pub integration: Option<String>,
    /// `pcf` or `esm`.
    pub sun_shadow_filter: Option<String>,
    /// Texels per side of each sun cascade.
    pub shadow_resolution: u32,
    /// Ray-march steps per pixel.
    pub steps: Option<u32>,
    /// Temporal reprojection: frames accumulated before the error is taken (of a still
    /// camera unless `motion` names a path). `None`: temporal off, one exact frame.
    #[serde(default)]
    pub temporal_frames: Option<u32>,
    /// The camera path ([`crate::motion::PATHS`]) the frames move along, ending on the
    /// scene's view. `None`: still.
    #[serde(default)]
    pub motion: Option<String>,
}

impl Config {
    /// A short label.
    pub fn label(&self) -> String {
        match (self.resolution, self.steps) {
            (Some([x, y, z]), _) => {
                let mut l = format!("froxel {x}x{y}x{z}");
                if let Some(c) = self.depth_concentration {
                    l += &format!(" c={c}");
                }
                if let Some(i) = &self.integration {
                    l += &format!(" {i}");
                }
                if let Some(f) = &self.sun_shadow_filter {
                    l += &format!(" {f}");
                }
                if self.shadow_resolution != DEFAULT_SHADOW {
                    l += &format!(" shadow {}", self.shadow_resolution);
                }
                if let Some(n) = self.temporal_frames {
                    l += &format!(" temporal {n} frames");
                }
                if let Some(m) = &self.motion {
                    l += &format!(" in motion ({m})");
                }
                l
            }
            (_, Some(n)) => format!("{} {n}", self.method),
            _ => self.method.clone(),
        }
    }
}

const DEFAULT_SHADOW: u32 = 1024;

/// One row of the report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Scene file stem.
    pub scene: String,
    /// The configuration (what the sweep changed; the rest is the scene's).
    pub config: Config,
    /// Every setting as rendered (the scene's values filled in).
    pub effective: Config,
    /// Label of the configuration.
    pub label: String,
    /// Fog GPU time per frame (median), ms, at the timing size.
    pub gpu_ms: f64,
    /// Per-pass medians, ms.
    pub passes: Vec<(String, f64)>,
    /// S against the reference outside the 2° light cores.
    pub inscatter: Stats,
    /// T against the reference outside the silhouettes.
    pub transmittance: Stats,
    /// On the scene's Pareto front of (time, S relative RMSE).
    pub pareto: bool,
    /// The Vulkan device it was rendered on.
    pub device: String,
}

fn froxel(resolution: [u32; 3]) -> Config {
    Config {
        method: "froxel".into(),
        resolution: Some(resolution),
        depth_concentration: None,
        integration: None,
        sun_shadow_filter: None,
        shadow_resolution: DEFAULT_SHADOW,
        steps: None,
        temporal_frames: None,
        motion: None,
    }
}

fn march(steps: u32, jitter: bool) -> Config {
    Config {
        method: if jitter { "march-jittered" } else { "march" }.into(),
        resolution: None,
        depth_concentration: None,
        integration: None,
        sun_shadow_filter: None,
        shadow_resolution: DEFAULT_SHADOW,
        steps: Some(steps),
        temporal_frames: None,
        motion: None,
    }
}

/// The configurations swept for `scene`.
pub fn sweep(scene: &Scene, quick: bool) -> Vec<Config> {
    let base = [160, 90, 64];
    let mut v = Vec::new();
    let (sizes, slices): (&[[u32; 2]], &[u32]) = if quick {
        (&[[80, 45], [160, 90], [320, 180]], &[32, 64, 128])
    } else {
        (&[[80, 45], [160, 90], [320, 180]], &[32, 64, 128, 256])
    };
    if quick {
        v.extend([froxel([80, 45, 32]), froxel(base), froxel([320, 180, 128])]);
        v.extend([froxel([160, 90, 32]), froxel([160, 90, 128])]);
    } else {
        for &[x, y] in sizes {
            for &z in slices {
                v.push(froxel([x, y, z]));
            }
        }
    }
    for c in if quick { &[2.0, 8.0][..] } else { &[1.0, 2.0, 8.0][..] } {
        v.push(Config { depth_concentration: Some(*c), ..froxel(base) });
    }
    let riemann = |r| Config { integration: Some("riemann".into()), ..froxel(r) };
    if quick {
        v.push(riemann(base));
    } else {
        v.extend([riemann([80, 45, 32]), riemann(base), riemann([320, 180, 128])]);
    }
    if scene.fog.sun.as_ref().is_some_and(|s| s.shadows) {
        v.push(Config { sun_shadow_filter: Some("esm".into()), ..froxel(base) });
        for r in [512, 2048] {
            v.push(Config { shadow_resolution: r, ..froxel(base) });
        }
    }
    // Temporal accumulation (one node per cell per frame): the error after N frames of a
    // still camera, and after 16 frames along each camera path.
    for n in if quick { &[1, 8, 16][..] } else { &[1, 4, 8, 16, 64][..] } {
        v.push(Config { temporal_frames: Some(*n), ..froxel(base) });
    }
    for m in crate::motion::PATHS {
        v.push(Config { temporal_frames: Some(16), motion: Some(m.to_string()), ..froxel(base) });
    }
    let steps: &[u32] = if quick { &[8, 32, 128] } else { &[8, 16, 32, 64, 128, 256, 512] };
    v.extend(steps.iter().map(|&n| march(n, false)));
    if quick {
        v.push(march(32, true));
    } else {
        v.extend(steps.iter().map(|&n| march(n, true)));
    }
    v
}

/// The scene with `c`'s froxel settings applied.
fn configured(scene: &Scene, c: &Config) -> Scene {
    let mut s = scene.clone();
    let f = &mut s.fog.settings;
    if let Some(r) = c.resolution {
        f.resolution = r;
    }
    if let Some(d) = c.depth_concentration {
        f.depth_concentration = d;
    }
    if c.integration.as_deref() == Some("riemann") {
        f.integration = Integration::Riemann;
    }
    if c.sun_shadow_filter.as_deref() == Some("esm") {
        f.sun_shadow_filter = SunShadowFilter::Esm;
    }
    // Temporal reprojection only in the rows that accumulate frames: every other row is
    // one exact frame, whatever the scene says.
    f.temporal = c.temporal_frames.map(|_| brume_fog::DEFAULT_TEMPORAL_WEIGHT);
    match c.motion.as_deref().and_then(|m| crate::motion::along(&s, m, c.temporal_frames.unwrap_or(1))) {
        Some(moving) => moving,
        None => s,
    }
}

fn render_options(c: &Config, size: [u32; 2], frames: u32) -> RenderOptions {
    RenderOptions {
        width: Some(size[0]),
        height: Some(size[1]),
        frames,
        shadow_resolution: c.shadow_resolution,
        ray_march: c.steps.map(|steps| RayMarchSettings { steps, jitter: c.method == "march-jittered" }),
        ..Default::default()
    }
}

/// FNV-1a, 64 bits: the cache key of a scene file's text (and its geometry files').
fn fnv(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The reference S and T of `scene` (loaded from `path`) at `size`: from the cache when
/// the scene file, its geometry and the size are unchanged, else rendered and cached.
pub fn cached_reference(
    path: &Path,
    scene: &Scene,
    size: [u32; 2],
    cache: &Path,
) -> Result<(RgbImage, RgbImage)> {
    cached_reference_of(path, scene, size, cache, "")
}

/// [`cached_reference`] of `scene` as changed from its file by `variant` (part of the key).
fn cached_reference_of(
    path: &Path,
    scene: &Scene,
    size: [u32; 2],
    cache: &Path,
    variant: &str,
) -> Result<(RgbImage, RgbImage)> {
    let io =
        |p: &Path, e: std::io::Error| LabError::Io { path: p.display().to_string(), problem: e.to_string() };
    let text = std::fs::read(path).map_err(|e| io(path, e))?;
    let mut key = fnv(&text, 0xcbf2_9ce4_8422_2325);
    // Geometry files the scene names, next to it.
    for line in String::from_utf8_lossy(&text).lines() {
        if let Some(rest) = line.trim().strip_prefix("path") {
            let name = rest.trim_start_matches([' ', '=']).trim().trim_matches('"');
            if let Ok(bytes) = std::fs::read(path.with_file_name(name)) {
                key = fnv(&bytes, key);
            }
        }
    }
    key = fnv(format!("{size:?} {:?}", brume_reference::ReferenceOptions::default()).as_bytes(), key);
    key = fnv(variant.as_bytes(), key);
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let dir = cache.join(format!("{stem}-{key:016x}-{}x{}", size[0], size[1]));
    let (s_path, t_path) = (dir.join("inscatter.exr"), dir.join("transmittance.exr"));
    if s_path.exists() && t_path.exists() {
        return Ok((read_exr(&s_path)?, read_exr(&t_path)?));
    }
    let scene = scene.clone().with_size(size[0], size[1]);
    let image = brume_reference::render(&scene, size[0], size[1], &Default::default(), None);
    let rgb = |v: &[[f64; 3]]| crate::reference::to_rgb(size[0], size[1], v);
    let (s, t) = (rgb(&image.inscatter), rgb(&image.transmittance));
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
    write_exr(&s_path, &s)?;
    write_exr(&t_path, &t)?;
    Ok((s, t))
}

/// Runs the sweep over `scenes` (paths), returning every row with the Pareto front marked.
pub fn run(scenes: &[PathBuf], opts: &ReportOptions) -> Result<Vec<Row>> {
    let loaded: Vec<(PathBuf, Scene)> =
        scenes.iter().map(|p| Ok((p.clone(), Scene::load(p)?))).collect::<Result<_>>()?;
    let total: usize = loaded.iter().map(|(_, s)| sweep(s, opts.quick).len() + 1).sum();
    let bar = crate::progress_bar(total as u64, opts.progress, "rows");
    let mut rows = Vec::new();
    for (path, scene) in &loaded {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_string();
        bar.set_message(format!("{stem}: reference {}x{}", opts.error_size[0], opts.error_size[1]));
        let (s_ref, t_ref) = cached_reference(path, scene, opts.error_size, &opts.cache)?;
        bar.inc(1);
        let mut scene_rows = Vec::new();
        for c in sweep(scene, opts.quick) {
            bar.set_message(format!("{stem}: {}", c.label()));
            let s = configured(scene, &c);
            let timed = render(&s, &render_options(&c, opts.timing_size, opts.frames.max(2)))?;
            let measured = render(&s, &render_options(&c, opts.error_size, c.temporal_frames.unwrap_or(1)))?;
            // In motion: the reference at the path's last frame, the scene's own view (its
            // lights may have moved with it).
            let moved_ref;
            let (s_ref, t_ref) = match &c.motion {
                Some(m) if !s.motion.lights.iter().all(|l| *l == Default::default()) => {
                    let last = s.at_frame(c.temporal_frames.unwrap_or(1) - 1);
                    moved_ref = cached_reference_of(path, &last, opts.error_size, &opts.cache, m)?;
                    (&moved_ref.0, &moved_ref.1)
                }
                _ => (&s_ref, &t_ref),
            };
            let cmp = comparison(
                &s.clone().with_size(opts.error_size[0], opts.error_size[1]).fog,
                (&measured.inscatter, &measured.transmittance),
                (s_ref, t_ref),
            )?;
            scene_rows.push(Row {
                scene: stem.clone(),
                label: c.label(),
                gpu_ms: timed.total_gpu_ms.map(|t| t.median).unwrap_or(f64::NAN),
                passes: timed
                    .passes
                    .iter()
                    .filter(|p| p.owner == "fog")
                    .map(|p| (p.name.clone(), p.gpu_ms.median))
                    .collect(),
                inscatter: cmp.inscatter_outside_cores,
                transmittance: cmp.transmittance_outside_silhouettes,
                effective: Config {
                    temporal_frames: c.temporal_frames,
                    motion: c.motion.clone(),
                    ..config_of(
                        &s.fog.settings,
                        c.shadow_resolution,
                        render_options(&c, [1, 1], 1).ray_march,
                        1,
                    )
                },
                config: c,
                pareto: false,
                device: timed.device.clone(),
            });
            bar.inc(1);
        }
        mark_pareto(&mut scene_rows);
        rows.extend(scene_rows);
    }
    bar.finish_and_clear();
    Ok(rows)
}

/// Marks the rows no other row beats in both time and S error.
pub fn mark_pareto(rows: &mut [Row]) {
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.gpu_ms, r.inscatter.relative_rmse)).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, e) = points[i];
        r.pareto = !points
            .iter()
            .enumerate()
            .any(|(j, &(tj, ej))| j != i && tj <= t && ej <= e && (tj < t || ej < e));
    }
}

/// The fastest row of `rows` with S relative RMSE below `threshold` whose method starts
/// with `method` (any method when empty).
fn fastest<'a>(rows: &[&'a Row], threshold: f64, method: &str) -> Option<&'a Row> {
    rows.iter()
        .filter(|r| r.inscatter.relative_rmse < threshold && r.config.method.starts_with(method))
        .min_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms))
        .copied()
}

/// The plain march's steps and GPU ms at S error `error`, from the two march rows that
/// bracket it: error as a power law in steps through them (the march converges as
/// steps^-k), time linear in steps between them (each step is the same work). `None` when
/// no two rows bracket it.
pub fn march_at_error(rows: &[&Row], error: f64) -> Option<(f64, f64)> {
    let mut m: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter(|r| r.config.method == "march")
        .filter_map(|r| r.config.steps.map(|n| (n as f64, r.inscatter.relative_rmse, r.gpu_ms)))
        .filter(|&(_, e, t)| e > 0.0 && e.is_finite() && t.is_finite())
        .collect();
    m.sort_by(|a, b| a.0.total_cmp(&b.0));
    m.windows(2).find_map(|w| {
        let ((na, ea, ta), (nb, eb, tb)) = (w[0], w[1]);
        if !(ea >= error && error >= eb && eb < ea) {
            return None;
        }
        let k = (ea / eb).ln() / (nb / na).ln();
        let n = na * (ea / error).powf(1.0 / k);
        Some((n, ta + (tb - ta) * (n - na) / (nb - na)))
    })
}

/// The printed summary: per scene, the fastest configuration under 1%, 3% and 10% S
/// relative RMSE, and froxels against the march at equal error.
pub fn summary(rows: &[Row], opts: &ReportOptions) -> String {
    let mut out = format!(
        "GPU time at {}x{}, error at {}x{} against the CPU reference (S outside the 2 degree light cores)\n",
        opts.timing_size[0], opts.timing_size[1], opts.error_size[0], opts.error_size[1]
    );
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    for scene in scenes {
        let rs: Vec<&Row> = rows.iter().filter(|r| r.scene == scene).collect();
        out += &format!("{scene}:\n");
        for t in [0.01, 0.03, 0.10] {
            let pct = t * 100.0;
            let best = fastest(&rs, t, "");
            let (f, m) = (fastest(&rs, t, "froxel"), fastest(&rs, t, "march"));
            let best = match best {
                Some(b) => format!(
                    "fastest {} ({:.1} ms, {:.2}%)",
                    b.label,
                    b.gpu_ms,
                    100.0 * b.inscatter.relative_rmse
                ),
                None => "nothing reaches it".into(),
            };
            let versus = match (f, m) {
                (Some(f), Some(m)) if f.gpu_ms <= m.gpu_ms => {
                    format!("froxels {:.1}x faster than the march", m.gpu_ms / f.gpu_ms)
                }
                (Some(f), Some(m)) => format!("the march wins here, {:.1}x faster", f.gpu_ms / m.gpu_ms),
                (Some(_), None) => "the march does not reach it".into(),
                (None, Some(_)) => "only the march reaches it".into(),
                (None, None) => String::new(),
            };
            out += &format!("  under {pct:>2.0}%: {best}; {versus}\n");
        }
        // The default froxels (160x90x64, one exact frame) against the march at their own
        // error, the march's steps interpolated between the two rows that bracket it.
        if let Some(f) = rs.iter().find(|r| r.config == froxel([160, 90, 64])) {
            let e = f.inscatter.relative_rmse;
            out += &match march_at_error(&rs, e) {
                Some((n, ms)) => format!(
                    "  at the default froxels' error ({}, {:.1} ms, {:.2}%): the march needs about {n:.0} steps, \
                     about {ms:.0} ms; froxels {:.1}x faster than the march\n",
                    f.label,
                    f.gpu_ms,
                    100.0 * e,
                    ms / f.gpu_ms
                ),
                None => format!(
                    "  at the default froxels' error ({:.2}%): no two march rows bracket it\n",
                    100.0 * e
                ),
            };
        }
        // Where the froxels bottom out: below it only the march goes.
        let floor = |m: &str| {
            rs.iter()
                .filter(|r| r.config.method.starts_with(m))
                .map(|r| r.inscatter.relative_rmse)
                .fold(f64::MAX, f64::min)
        };
        let (f_floor, m_floor) = (floor("froxel"), floor("march"));
        if m_floor < f_floor {
            out += &format!(
                "  the march wins below {:.2}% (the best froxel setting swept); it reaches {:.3}%\n",
                100.0 * f_floor,
                100.0 * m_floor
            );
        }
    }
    out
}

fn csv_row(r: &Row) -> String {
    let c = &r.config;
    let opt = |v: Option<String>| v.unwrap_or_default();
    format!(
        "{},{},{},{},{},{},{},{},{},{:.4},{:.6e},{:.6},{:.6e},{:.6e},{:.6e},{:.6},{:.6e},{:.6e},{}",
        r.scene,
        c.method,
        opt(c.resolution.map(|r| format!("{}x{}x{}", r[0], r[1], r[2]))),
        opt(c.depth_concentration.map(|v| v.to_string())),
        opt(c.integration.clone()),
        opt(c.sun_shadow_filter.clone()),
        c.shadow_resolution,
        opt(c.steps.map(|v| v.to_string())),
        r.label,
        r.gpu_ms,
        r.inscatter.relative_rmse,
        r.inscatter.mean_ratio - 1.0,
        r.inscatter.p99_abs,
        r.inscatter.max_abs,
        r.transmittance.relative_rmse,
        r.transmittance.mean_ratio - 1.0,
        r.transmittance.p99_abs,
        r.transmittance.max_abs,
        r.pareto
    )
}

/// The CSV header (columns documented in docs/report.md).
pub const CSV_HEADER: &str = "scene,method,resolution,depth_concentration,integration,sun_shadow_filter,shadow_resolution,steps,label,gpu_ms,s_rrmse,s_bias,s_p99_abs,s_max_abs,t_rrmse,t_bias,t_p99_abs,t_max_abs,pareto";

/// Writes report.csv, report.json, report.md and the plots into `dir`.
pub fn write(dir: &Path, rows: &[Row], opts: &ReportOptions) -> Result<()> {
    let io =
        |p: &Path, e: std::io::Error| LabError::Io { path: p.display().to_string(), problem: e.to_string() };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut csv = String::from(CSV_HEADER) + "\n";
    for r in rows {
        csv += &csv_row(r);
        csv.push('\n');
    }
    std::fs::write(dir.join("report.csv"), csv).map_err(|e| io(dir, e))?;
    let json = serde_json::json!({
        "timing_size": opts.timing_size,
        "error_size": opts.error_size,
        "timed_frames": opts.frames.max(2) - 1,
        "quick": opts.quick,
        "rows": rows,
    });
    std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&json).unwrap_or_default())
        .map_err(|e| io(dir, e))?;
    let mut md = format!(
        "# Error against run time\n\nGPU time: fog passes per frame, median, at {}x{}. Error: at {}x{} against \
         `brume reference`; S outside the 2° light cores, T outside silhouettes. ★: on the Pareto front \
         of (time, S relative RMSE).\n\n",
        opts.timing_size[0], opts.timing_size[1], opts.error_size[0], opts.error_size[1]
    );
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    for scene in &scenes {
        md += &format!("## {scene}\n\n| | configuration | GPU ms | S rRMSE | S bias | S p99 | T rRMSE | T max |\n|---|---|---|---|---|---|---|---|\n");
        let mut rs: Vec<&Row> = rows.iter().filter(|r| r.scene == *scene).collect();
        rs.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
        for r in rs {
            md += &format!(
                "| {} | {} | {:.1} | {:.2}% | {:+.2}% | {:.2e} | {:.2e} | {:.2e} |\n",
                if r.pareto { "★" } else { "" },
                r.label,
                r.gpu_ms,
                100.0 * r.inscatter.relative_rmse,
                100.0 * (r.inscatter.mean_ratio - 1.0),
                r.inscatter.p99_abs,
                r.transmittance.relative_rmse,
                r.transmittance.max_abs
            );
        }
        md.push('\n');
    }
    md += "## Summary\n\n```\n";
    md += &summary(rows, opts);
    md += "```\n";
    std::fs::write(dir.join("report.md"), md).map_err(|e| io(dir, e))?;
    let calibration = Calibration {
        provenance: Some(Provenance::now(rows.first().map(|r| r.device.as_str()).unwrap_or("unknown"))),
        error_size: opts.error_size,
        rows: rows
            .iter()
            .map(|r| CalibrationRow {
                scene: r.scene.clone(),
                config: r.effective.clone(),
                s_relative_rmse: r.inscatter.relative_rmse,
                t_relative_rmse: r.transmittance.relative_rmse,
            })
            .collect(),
    };
    std::fs::write(
        dir.join("calibration.json"),
        serde_json::to_string_pretty(&calibration).unwrap_or_default(),
    )
    .map_err(|e| io(dir, e))?;
    let points: Vec<crate::plot::Point> = rows
        .iter()
        .map(|r| crate::plot::Point {
            scene: &r.scene,
            method: &r.config.method,
            gpu_ms: r.gpu_ms,
            error: r.inscatter.relative_rmse,
            pareto: r.pareto,
        })
        .collect();
    crate::plot::error_vs_time(dir, &points)
}

/// The error each configuration had on each scene of a report: what `brume render` looks
/// its own settings up in (`error_estimate` in timings.json).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Calibration {
    /// Where the table came from (absent in tables written before it was recorded).
    #[serde(default)]
    pub provenance: Option<Provenance>,
    /// Output size the errors were measured at.
    pub error_size: [u32; 2],
    /// One row per scene and configuration.
    pub rows: Vec<CalibrationRow>,
}

impl Calibration {
    /// Reads a table `brume report` wrote; an error names the file and what is wrong.
    pub fn load(path: &Path) -> Result<Calibration> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| LabError::Io { path: path.display().to_string(), problem: e.to_string() })?;
        serde_json::from_str(&text).map_err(|e| LabError::Io {
            path: path.display().to_string(),
            problem: format!("not a calibration table: {e}"),
        })
    }

    /// Where it came from, in a few words.
    pub fn provenance_line(&self) -> String {
        match &self.provenance {
            Some(p) => format!("written {} at {} on {}", p.date, p.commit, p.device),
            None => "of unrecorded provenance".into(),
        }
    }
}

/// Where a calibration table came from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// The commit the numbers come from: what tools/calibrate.sh built (`BRUME_BUILT_COMMIT`),
    /// else the HEAD of the working directory `brume report` ran in ("unknown" outside a
    /// checkout), with "+changes" when it had uncommitted changes.
    pub commit: String,
    /// The day it was written, UTC, YYYY-MM-DD.
    pub date: String,
    /// The Vulkan device the rows were rendered on.
    pub device: String,
}

impl Provenance {
    /// This checkout, today, on `device`.
    pub fn now(device: &str) -> Provenance {
        let git = |args: &[&str]| {
            std::process::Command::new("git")
                .args(args)
                .output()
                .ok()
                .filter(|o| o.status.success())
                .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        };
        // tools/calibrate.sh names the commit it built (the tree may move on while the
        // report runs); otherwise the checkout's HEAD now.
        let built = std::env::var("BRUME_BUILT_COMMIT").ok().filter(|c| !c.is_empty());
        let commit = match built {
            Some(c) => c,
            None => {
                match (git(&["rev-parse", "HEAD"]), git(&["status", "--porcelain", "--untracked-files=no"])) {
                    (Some(c), Some(changes)) if !changes.is_empty() => format!("{c}+changes"),
                    (Some(c), _) => c,
                    (None, _) => "unknown".into(),
                }
            }
        };
        let days = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() / 86_400)
            .unwrap_or(0) as i64;
        Provenance { commit, date: civil_date(days), device: device.to_string() }
    }
}

/// YYYY-MM-DD of `days` since 1970-01-01 (the proleptic Gregorian calendar).
fn civil_date(days: i64) -> String {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!("{year:04}-{month:02}-{day:02}")
}

/// One calibrated configuration on one scene.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CalibrationRow {
    /// Scene file stem.
    pub scene: String,
    /// The configuration.
    pub config: Config,
    /// S relative RMSE outside the light cores.
    pub s_relative_rmse: f64,
    /// T relative RMSE outside silhouettes.
    pub t_relative_rmse: f64,
}

/// The configuration a render with `settings`, `shadow_resolution` and `march` is, after
/// `frames` frames (a temporal render is its own configuration: the frames it accumulated).
pub fn config_of(
    settings: &brume_fog::FogSettings,
    shadow_resolution: u32,
    march: Option<RayMarchSettings>,
    frames: u32,
) -> Config {
    match march {
        Some(m) => Config { shadow_resolution, ..self::march(m.steps, m.jitter) },
        None => Config {
            method: "froxel".into(),
            resolution: Some(settings.resolution),
            depth_concentration: Some(settings.depth_concentration),
            integration: Some(match settings.integration {
                Integration::Riemann => "riemann".into(),
                _ => "energy_conserving".into(),
            }),
            sun_shadow_filter: Some(match settings.sun_shadow_filter {
                SunShadowFilter::Esm => "esm".into(),
                _ => "pcf".into(),
            }),
            shadow_resolution,
            steps: None,
            temporal_frames: settings.temporal.map(|_| frames),
            motion: None,
        },
    }
}

/// Whether calibrated `c` is the same configuration as `want` (both as rendered; the
/// march ignores the froxel settings), whatever the temporal frames: both temporal or
/// both not (`error_estimate` picks the frame count).
fn same(c: &Config, want: &Config) -> bool {
    c.shadow_resolution == want.shadow_resolution && same_but_cascades(c, want)
}

/// [`same`] but for the host's cascade resolution.
fn same_but_cascades(c: &Config, want: &Config) -> bool {
    c.method == want.method
        && c.steps == want.steps
        && c.temporal_frames.is_some() == want.temporal_frames.is_some()
        && c.motion == want.motion
        && (c.steps.is_some()
            || (c.resolution == want.resolution
                && c.depth_concentration == want.depth_concentration
                && c.integration == want.integration
                && c.sun_shadow_filter == want.sun_shadow_filter))
}

/// timings.json's `error_estimate`: the largest S error `want` had over the calibration's
/// scenes, with each scene's, or `None` when the table does not have these settings. A
/// temporal render of N frames takes the rows of the most frames calibrated that are not
/// more than N (a still history only converges with more frames, so that is an upper
/// estimate); none below N: no estimate.
pub fn error_estimate(table: &Calibration, want: &Config) -> Option<serde_json::Value> {
    let mut alike: Vec<&CalibrationRow> = table.rows.iter().filter(|r| same(&r.config, want)).collect();
    if alike.is_empty() {
        // The table's base rows, at the report's cascade resolution (the table may predate
        // a host's new default).
        alike = table
            .rows
            .iter()
            .filter(|r| r.config.shadow_resolution == DEFAULT_SHADOW && same_but_cascades(&r.config, want))
            .collect();
    }
    let frames = match want.temporal_frames {
        Some(n) => alike.iter().filter_map(|r| r.config.temporal_frames).filter(|&f| f <= n).max(),
        None => None,
    };
    let hits: Vec<&CalibrationRow> =
        alike.into_iter().filter(|r| r.config.temporal_frames == frames).collect();
    let worst = hits.iter().map(|r| r.s_relative_rmse).fold(f64::NAN, f64::max);
    if hits.is_empty() {
        return None;
    }
    Some(serde_json::json!({
        "s_relative_rmse": worst,
        "what": "an estimate, not a measurement of this scene: the largest S relative RMSE (outside the light cores) these settings had on the calibration scenes",
        "measured_at": table.error_size,
        "cascades_calibrated": hits[0].config.shadow_resolution,
        "calibrated_on": hits.iter().map(|r| serde_json::json!({"scene": r.scene, "s_relative_rmse": r.s_relative_rmse, "t_relative_rmse": r.t_relative_rmse})).collect::<Vec<_>>(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_march_at_the_froxels_error_follows_a_power_law_between_its_rows() {
        let stats0 = Stats {
            relative_rmse: 0.0,
            mean_ratio: 1.0,
            p99_abs: 0.0,
            max_abs: 0.0,
            rmse: 0.0,
            off_fraction: 0.0,
        };
        let row = |method: &str, steps, e: f64, ms| Row {
            scene: "s".into(),
            config: Config { steps: Some(steps), ..march(steps, method == "march-jittered") },
            effective: march(steps, false),
            label: String::new(),
            gpu_ms: ms,
            passes: Vec::new(),
            inscatter: Stats { relative_rmse: e, ..stats0 },
            transmittance: stats0,
            pareto: false,
            device: String::new(),
        };
        // error = 0.16 * steps^-0.5: 32 steps 2.83%, 128 steps 1.41%; 1.6% sits at 100 steps,
        // and time linear in steps between 1000 ms at 32 and 4000 ms at 128 gives 3125 ms.
        let rows = [
            row("march", 8, 0.16 / 8f64.sqrt(), 250.0),
            row("march", 32, 0.16 / 32f64.sqrt(), 1000.0),
            row("march", 128, 0.16 / 128f64.sqrt(), 4000.0),
            row("march-jittered", 64, 0.001, 1.0), // another method: left out
        ];
        let refs: Vec<&Row> = rows.iter().collect();
        let (n, ms) = march_at_error(&refs, 0.016).expect("bracketed");
        assert!((n - 100.0).abs() < 1e-9, "{n}");
        assert!((ms - 3125.0).abs() < 1e-6, "{ms}");
        // Below the best plain march row nothing brackets it.
        assert!(march_at_error(&refs, 0.01).is_none());
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_date(0), "1970-01-01");
        assert_eq!(civil_date(20_804), "2026-12-17");
        assert_eq!(civil_date(11_016), "2000-02-29");
    }

    #[test]
    fn the_committed_calibration_table_reads_with_todays_schema() {
        let assets = crate::soak::assets_dir();
        let table = Calibration::load(&assets.join("error_calibration.json")).expect("reads");
        assert!(table.rows.len() > 50, "{} rows", table.rows.len());
        for r in &table.rows {
            assert!(
                ["froxel", "march", "march-jittered"].contains(&r.config.method.as_str()),
                "{:?}",
                r.config
            );
            assert!(r.s_relative_rmse.is_finite() && r.s_relative_rmse >= 0.0);
        }
        // It says where it came from (tools/calibrate.sh writes the commit it built).
        let p = table.provenance.as_ref().expect("the table records its provenance");
        assert!(p.commit.len() >= 40 && !p.device.is_empty() && p.date.len() == 10, "{p:?}");
        // The default scene's exact frame is in it (`brume render --temporal 0`), and so is
        // the default render: temporal on, 10 frames (it takes the 8-frame rows).
        let scene = Scene::load(&assets.join("scenes/default.toml")).expect("scene");
        let mut exact = scene.fog.settings.clone();
        exact.temporal = None;
        let want = config_of(&exact, DEFAULT_SHADOW, None, 10);
        assert!(error_estimate(&table, &want).is_some(), "{want:?}");
        assert!(scene.fog.settings.temporal.is_some());
        let want = config_of(&scene.fog.settings, DEFAULT_SHADOW, None, 10);
        assert!(error_estimate(&table, &want).is_some(), "no temporal rows: {want:?}");
        assert!(table.rows.iter().any(|r| r.config.motion.is_some()), "no rows in motion");
    }

    #[test]
    fn a_temporal_render_is_not_matched_to_single_frame_rows() {
        let mut settings = brume_fog::FogSettings { temporal: None, ..Default::default() };
        let row = |config| CalibrationRow {
            scene: "s".into(),
            config,
            s_relative_rmse: 0.01,
            t_relative_rmse: 0.0,
        };
        let table = Calibration {
            provenance: None,
            error_size: [1, 1],
            rows: vec![row(config_of(&settings, DEFAULT_SHADOW, None, 10))],
        };
        assert!(error_estimate(&table, &config_of(&settings, DEFAULT_SHADOW, None, 10)).is_some());
        settings.temporal = Some(0.9);
        assert!(error_estimate(&table, &config_of(&settings, DEFAULT_SHADOW, None, 10)).is_none());
    }

    #[test]
    fn a_temporal_render_takes_the_rows_of_the_most_frames_not_above_its_own() {
        let settings = brume_fog::FogSettings { temporal: Some(0.9), ..Default::default() };
        let row = |frames, s| CalibrationRow {
            scene: format!("s{frames}"),
            config: config_of(&settings, DEFAULT_SHADOW, None, frames),
            s_relative_rmse: s,
            t_relative_rmse: 0.0,
        };
        let table = Calibration {
            provenance: None,
            error_size: [1, 1],
            rows: vec![row(1, 0.05), row(8, 0.02), row(16, 0.015)],
        };
        let at = |n| {
            error_estimate(&table, &config_of(&settings, DEFAULT_SHADOW, None, n))
                .map(|e| e["s_relative_rmse"].as_f64().unwrap_or(f64::NAN))
        };
        assert_eq!(at(1), Some(0.05));
        assert_eq!(at(10), Some(0.02));
        assert_eq!(at(16), Some(0.015));
        assert_eq!(at(100), Some(0.015));
    }
}
