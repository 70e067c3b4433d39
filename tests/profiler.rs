//! The profiler on lavapipe: the scope tree of a frame, positive and ordered times per
//! queue, misuse reported at frame end, the Chrome trace's tracks, the budget check, and
//! the egui overlay rendered headless into an image. `cargo test profiler` runs them.
use brume_cli::render::{render, RenderOptions, FOG_SCOPE, SUBMIT_SCOPE};
use brume_profiler::overlay::{PlanView, ProfilerOverlay};
use brume_profiler::{Budgets, GpuProfiler, LiveStats, ProfilerError, ScopeTiming};
use brume_tests::{root, scene};
use brume_vk::Device;

fn small() -> brume_scene::Scene {
    brume_scene::Scene::load(&root().join("assets/scenes/default.toml")).expect("scene")
}

fn opts(frames: u32) -> RenderOptions {
    RenderOptions { width: Some(96), height: Some(54), frames, validation: true, ..Default::default() }
}

/// The last timed frame's scopes.
fn last_frame(r: &brume_cli::render::RenderResult) -> Vec<ScopeTiming> {
    let csv = r.trace.csv();
    let last: u64 =
        csv.lines().skip(1).filter_map(|l| l.split(',').next()?.parse().ok()).max().expect("frames");
    let json: serde_json::Value = serde_json::from_str(&r.trace.chrome_trace_json("x")).expect("trace json");
    json["traceEvents"]
        .as_array()
        .expect("events")
        .iter()
        .filter(|e| e["ph"] == "X" && e["args"]["frame"] == last)
        .map(|e| ScopeTiming {
            name: e["name"].as_str().unwrap_or_default().to_string(),
            queue: "graphics".into(),
            gpu_ms: e["dur"].as_f64().unwrap_or(-1.0) / 1e3,
            start_ms: 0.0,
            abs_start_ms: e["ts"].as_f64().unwrap_or(-1.0) / 1e3,
            depth: e["args"]["depth"].as_u64().unwrap_or(99) as u32,
            parent: None,
            leaf: e["cat"] == "pass",
            cpu_start_ns: e["args"]["cpu_monotonic_ns"].as_u64(),
        })
        .collect()
}

#[test]
fn profiler_scope_tree_times_and_trace_tracks() {
    let r = render(&small(), &opts(3)).expect("render");
    assert_eq!(r.validation_errors, 0);
    let frame = last_frame(&r);
    let names: Vec<(String, u32)> = frame.iter().map(|s| (s.name.clone(), s.depth)).collect();
    // The expected tree: the submission, the host's passes, the fog and its passes (the
    // frame plan's), the calibration.
    let mut expected: Vec<(String, u32)> = [
        (SUBMIT_SCOPE, 0),
        ("host_constants", 1),
        ("sun_cascades", 1),
        ("depth_prepass", 1),
        ("surface", 1),
        (FOG_SCOPE, 1),
    ]
    .iter()
    .map(|(n, d)| (n.to_string(), *d))
    .collect();
    for p in &r.plan.passes {
        expected.push((p.clone(), 2));
        if p == "depth_tiles" {
            expected.push(("depth_tiles_dilate".into(), 2));
        }
    }
    expected.push(("calibration".into(), 1));
    assert_eq!(names, expected);
    // Positive, ordered on the queue, children inside their parents.
    for w in frame.windows(2) {
        assert!(w[1].abs_start_ms >= w[0].abs_start_ms, "{} starts before {}", w[1].name, w[0].name);
    }
    for (i, s) in frame.iter().enumerate() {
        assert!(s.gpu_ms > 0.0, "{}: {} ms", s.name, s.gpu_ms);
        if s.depth > 0 {
            let parent = frame[..i].iter().rev().find(|p| p.depth == s.depth - 1).expect("parent");
            assert!(s.abs_start_ms >= parent.abs_start_ms - 1e-6, "{} before {}", s.name, parent.name);
            assert!(
                s.abs_start_ms + s.gpu_ms <= parent.abs_start_ms + parent.gpu_ms + 1e-3,
                "{} ends after {}",
                s.name,
                parent.name
            );
        }
    }
    // Frames follow each other on the GPU's time axis.
    let json: serde_json::Value = serde_json::from_str(&r.trace.chrome_trace_json(&r.device)).expect("json");
    let events = json["traceEvents"].as_array().expect("events");
    let submits: Vec<f64> =
        events.iter().filter(|e| e["name"] == SUBMIT_SCOPE).map(|e| e["ts"].as_f64().unwrap()).collect();
    assert_eq!(submits.len(), 2, "two timed frames");
    assert!(submits[1] > submits[0]);
    // One named track per queue.
    let tracks: Vec<&str> = events
        .iter()
        .filter(|e| e["ph"] == "M" && e["name"] == "thread_name")
        .map(|e| e["args"]["name"].as_str().unwrap())
        .collect();
    assert_eq!(tracks, ["graphics queue"]);
    assert!(events.iter().filter(|e| e["ph"] == "X").all(|e| e["tid"] == 1));
    // The totals count passes, not the scopes around them.
    let fog_scope = frame.iter().find(|s| s.name == FOG_SCOPE).unwrap().gpu_ms;
    let fog_passes: f64 = frame.iter().filter(|s| s.depth == 2).map(|s| s.gpu_ms).sum();
    assert!(fog_passes <= fog_scope * 1.001, "{fog_passes} vs {fog_scope}");
    // timings.json's budget_ms for the fog's passes, none for the host's.
    for p in &r.passes {
        assert_eq!(p.budget_ms.is_some(), p.owner == "fog", "{}: {:?}", p.name, p.budget_ms);
    }
}

#[test]
fn profiler_misuse_is_an_error_at_frame_end() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let record = |f: &dyn Fn(&mut GpuProfiler, brume_vk::vk::CommandBuffer)| -> ProfilerError {
        let mut p = GpuProfiler::new(&device, 4, 1).expect("profiler");
        let err = device
            .submit_and_wait(|cmd| {
                Ok((|| {
                    p.begin_frame()?;
                    f(&mut p, cmd);
                    p.end_frame()
                })())
            })
            .expect("submit");
        err.expect_err("misuse must be reported")
    };
    // Query exhaustion: 6 scopes in a pool of 4.
    let e = record(&|p, cmd| {
        for k in 0..6 {
            let id = p.begin_scope(cmd, &format!("s{k}"), "graphics").expect("begin");
            p.end_scope(cmd, id);
        }
    });
    assert!(matches!(e, ProfilerError::TooManyScopes(4)), "{e}");
    let e = record(&|p, cmd| {
        p.begin_scope(cmd, "left open", "graphics").expect("begin");
    });
    assert!(matches!(&e, ProfilerError::UnclosedScope(n) if n == "left open"), "{e}");
    let e = record(&|p, cmd| {
        let outer = p.begin_scope(cmd, "outer", "graphics").expect("begin");
        let inner = p.begin_scope(cmd, "inner", "graphics").expect("begin");
        p.end_scope(cmd, outer);
        p.end_scope(cmd, inner);
    });
    assert!(e.to_string().contains("outer") && e.to_string().contains("inner"), "{e}");
    // A frame whose pool comes round again unresolved.
    let mut p = GpuProfiler::new(&device, 4, 1).expect("profiler");
    for frame in 0..2 {
        let r = device
            .submit_and_wait(|cmd| {
                Ok((|| {
                    p.begin_frame()?;
                    let id = p.begin_scope(cmd, "pass", "graphics")?;
                    p.end_scope(cmd, id);
                    p.end_frame()
                })())
            })
            .expect("submit");
        match frame {
            0 => assert_eq!(r.expect("first frame"), 0),
            _ => assert!(matches!(r, Err(ProfilerError::FrameNeverResolved(0))), "{r:?}"),
        }
    }
    // Resolved in time: fine, and the resolve does not wait.
    let mut p = GpuProfiler::new(&device, 4, 1).expect("profiler");
    for frame in 0..3u64 {
        let before = monotonic_ns();
        let f = device
            .submit_and_wait(|cmd| {
                Ok((|| {
                    p.begin_frame()?;
                    let id = p.begin_scope(cmd, "pass", "graphics")?;
                    p.end_scope(cmd, id);
                    p.end_frame()
                })())
            })
            .expect("submit")
            .expect("frame");
        let after = monotonic_ns();
        assert_eq!(f, frame);
        let t = p.try_resolve(f).expect("resolve").expect("available after the wait");
        assert_eq!(t.len(), 1);
        assert!(t[0].gpu_ms >= 0.0);
        // Calibrated timestamps (lavapipe offers them): the scope sits on the CPU clock
        // between before the submit and after the wait.
        eprintln!("calibrated timestamps: {:?}", device.calibrated_timestamps());
        if device.calibrated_timestamps().is_some() {
            let cpu = t[0].cpu_start_ns.expect("calibrated");
            assert!(cpu >= before && cpu <= after, "{before} <= {cpu} <= {after}");
        }
    }
    drop(p);
    assert_eq!(log.error_count(), 0, "{:?}", log.messages());
}

#[test]
fn profiler_budget_check_fails_below_and_passes_above_the_measured_time() {
    let r = render(&scene(SMALL), &opts(3)).expect("render");
    let measured = r.passes.iter().find(|p| p.name == "density_lighting").expect("pass").gpu_ms.median;
    let table = |ms: f64, total: f64| {
        Budgets::parse(
            &format!(
                "[[device]]\nname = 'test'\nmatch = '*'\ntotal_ms = {total}\n\
                 [[device.pass]]\nname = 'lighting'\nms = {ms}\nscopes = ['density_lighting']\n"
            ),
            "test.toml",
        )
        .expect("table")
    };
    let check = |b: &Budgets| {
        let t = b.for_device(&r.device).expect("matches");
        let medians: Vec<(String, f64)> =
            r.passes.iter().map(|p| (p.name.clone(), p.gpu_ms.median)).collect();
        t.check(t.scale(None).expect("absolute"), &medians)
    };
    let below = check(&table(measured * 0.5, 1e6));
    assert!(!below.within() && below.rows[0].over(), "{below}");
    let above = check(&table(measured * 2.0, 1e6));
    assert!(above.within(), "{above}");
    let total_over = check(&table(measured * 2.0, measured * 0.5));
    assert!(!total_over.within() && total_over.total.over(), "{total_over}");
}

/// CLOCK_MONOTONIC now, ns (what calibrated timestamps map GPU time to).
fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

const SMALL: &str = "format = 1\n[camera]\nposition = [0.0, 2.0, 0.0]\nlook_at = [0.0, 2.0, -10.0]\nwidth = 64\nheight = 36\n\
     [fog]\nresolution = [32, 18, 16]\n[medium]\nscattering = [0.02, 0.02, 0.02]\n\
     [sun]\ndirection_to_sun = [0.0, 0.6, -0.8]\nilluminance = [5.0, 5.0, 5.0]\n";

type Textures = std::collections::HashMap<egui::TextureId, egui::ColorImage>;

/// Applies egui's texture updates (whole images and patches) to `store`.
fn apply_textures(store: &mut Textures, delta: &mut egui::TexturesDelta) {
    for (id, deltas) in &delta.set {
        for d in deltas {
            let egui::ImageData::Color(image) = &d.image;
            match d.pos {
                None => {
                    store.insert(*id, (**image).clone());
                }
                Some([x0, y0]) => {
                    if let Some(t) = store.get_mut(id) {
                        for y in 0..image.size[1] {
                            for x in 0..image.size[0] {
                                t.pixels[(y0 + y) * t.size[0] + x0 + x] = image.pixels[y * image.size[0] + x];
                            }
                        }
                    }
                }
            }
        }
    }
    delta.clear();
}

/// Rasterises egui's meshes (premultiplied colour, textures sampled nearest) into RGBA8.
fn rasterise(
    ctx: &egui::Context,
    out: egui::FullOutput,
    textures: &Textures,
    size: [usize; 2],
) -> Vec<[u8; 4]> {
    let mut px = vec![[0u8, 0, 0, 255]; size[0] * size[1]];
    for prim in ctx.tessellate(out.shapes, out.pixels_per_point) {
        let egui::epaint::Primitive::Mesh(mesh) = prim.primitive else { continue };
        let texture = textures.get(&mesh.texture_id);
        for tri in mesh.indices.chunks_exact(3) {
            let v = [
                &mesh.vertices[tri[0] as usize],
                &mesh.vertices[tri[1] as usize],
                &mesh.vertices[tri[2] as usize],
            ];
            let (x0, x1) = (
                v.iter().map(|v| v.pos.x).fold(f32::MAX, f32::min),
                v.iter().map(|v| v.pos.x).fold(f32::MIN, f32::max),
            );
            let (y0, y1) = (
                v.iter().map(|v| v.pos.y).fold(f32::MAX, f32::min),
                v.iter().map(|v| v.pos.y).fold(f32::MIN, f32::max),
            );
            let area = (v[1].pos.x - v[0].pos.x) * (v[2].pos.y - v[0].pos.y)
                - (v[2].pos.x - v[0].pos.x) * (v[1].pos.y - v[0].pos.y);
            if area.abs() < 1e-12 {
                continue;
            }
            let clip = prim.clip_rect;
            for y in (y0.max(clip.top()).max(0.0) as usize)
                ..(y1.min(clip.bottom()).ceil().min(size[1] as f32) as usize)
            {
                for x in (x0.max(clip.left()).max(0.0) as usize)
                    ..(x1.min(clip.right()).ceil().min(size[0] as f32) as usize)
                {
                    let (px_, py) = (x as f32 + 0.5, y as f32 + 0.5);
                    let w = |a: &egui::epaint::Vertex, b: &egui::epaint::Vertex| {
                        ((b.pos.x - a.pos.x) * (py - a.pos.y) - (px_ - a.pos.x) * (b.pos.y - a.pos.y)) / area
                    };
                    let (w0, w1, w2) = (w(v[1], v[2]), w(v[2], v[0]), w(v[0], v[1]));
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let mut c = [0f32; 4];
                    for (k, wk) in [w0, w1, w2].iter().enumerate() {
                        let col = v[k].color.to_array();
                        for ch in 0..4 {
                            c[ch] += wk * col[ch] as f32 / 255.0;
                        }
                    }
                    if let Some(t) = texture {
                        let u = w0 * v[0].uv.x + w1 * v[1].uv.x + w2 * v[2].uv.x;
                        let s = w0 * v[0].uv.y + w1 * v[1].uv.y + w2 * v[2].uv.y;
                        let tx = ((u * t.size[0] as f32) as usize).min(t.size[0] - 1);
                        let ty = ((s * t.size[1] as f32) as usize).min(t.size[1] - 1);
                        let texel = t.pixels[ty * t.size[0] + tx].to_array();
                        for ch in 0..4 {
                            c[ch] *= texel[ch] as f32 / 255.0;
                        }
                    }
                    let dst = &mut px[y * size[0] + x];
                    for ch in 0..3 {
                        dst[ch] =
                            ((c[ch] + dst[ch] as f32 / 255.0 * (1.0 - c[3])).clamp(0.0, 1.0) * 255.0) as u8;
                    }
                }
            }
        }
    }
    px
}

fn run_overlay(overlay: &ProfilerOverlay, size: [usize; 2]) -> (Vec<[u8; 4]>, Vec<String>) {
    let ctx = egui::Context::default();
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(size[0] as f32, size[1] as f32),
        )),
        ..Default::default()
    };
    // Two passes: egui lays text out on the first.
    let mut textures = Textures::new();
    let mut first = ctx.run_ui(input.clone(), |ui| overlay.show(ui));
    apply_textures(&mut textures, &mut first.textures_delta);
    let mut out = ctx.run_ui(input, |ui| overlay.show(ui));
    apply_textures(&mut textures, &mut out.textures_delta);
    let mut texts = Vec::new();
    for clipped in &out.shapes {
        collect_text(&clipped.shape, &mut texts);
    }
    (rasterise(&ctx, out, &textures, size), texts)
}

fn collect_text(shape: &egui::Shape, out: &mut Vec<String>) {
    match shape {
        egui::Shape::Text(t) => out.push(t.galley.text().to_string()),
        egui::Shape::Vec(v) => v.iter().for_each(|s| collect_text(s, out)),
        _ => {}
    }
}

#[test]
fn profiler_overlay_draws_bars_labels_timeline_and_plan_headless() {
    let timing = |name: &str, start: f64, ms: f64, depth: u32, leaf: bool| ScopeTiming {
        name: name.into(),
        queue: "graphics".into(),
        gpu_ms: ms,
        start_ms: start,
        abs_start_ms: start,
        depth,
        parent: None,
        leaf,
        cpu_start_ns: None,
    };
    let mut stats = LiveStats::new(60);
    for k in 0..30 {
        let jitter = k as f64 * 0.001;
        stats.add_frame(&[
            timing("graphics_submit", 0.0, 2.0, 0, false),
            timing("surface", 0.0, 0.3, 1, true),
            timing("density_lighting", 0.3, 0.9 + jitter, 1, true), // over its 0.43 ms
            timing("scatter", 1.2, 0.1, 1, true),
            timing("apply", 1.3, 0.1, 1, true),
        ]);
    }
    let budgets = Budgets::default();
    let table = budgets.for_device("any").expect("table");
    let plan = PlanView {
        passes: vec!["density_lighting".into(), "scatter".into(), "apply".into()],
        omitted: vec![("shadow_downsample".into(), "PCF reads the raw cascades".into())],
    };
    let hitches = vec![("fog_inject.cs variant 0x1a5".to_string(), 120.0)];
    let size = [420, 560];
    let overlay = ProfilerOverlay {
        stats: &stats,
        budget: Some((table, 1.0)),
        plan: Some(&plan),
        hitches: &hitches,
        enabled: true,
    };
    let (pixels, texts) = run_overlay(&overlay, size);
    if let Some(path) = std::env::var_os("BRUME_OVERLAY_PNG") {
        // For looking at it: the rasterised overlay.
        let image = brume_cli::image_io::RgbImage {
            width: size[0] as u32,
            height: size[1] as u32,
            pixels: pixels.iter().map(|p| [0, 1, 2].map(|c| (p[c] as f32 / 255.0).powf(2.2))).collect(),
        };
        brume_cli::image_io::write_png(std::path::Path::new(&path), &image, |p| p).expect("png");
    }
    let red = pixels.iter().filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90).count();
    let green = pixels.iter().filter(|p| p[1] > 140 && p[0] < 100 && p[2] < 120).count();
    eprintln!("overlay: {red} red and {green} green pixels, texts {texts:?}");
    assert!(red > 300, "the over-budget bar (density_lighting, and the total) is red: {red} px");
    assert!(green > 300, "the bars within budget are green: {green} px");
    for label in ["density_lighting", "scatter", "apply", "total", "surface", "graphics", "Frame plan"] {
        assert!(texts.iter().any(|t| t.contains(label)), "no label {label:?} in {texts:?}");
    }
    assert!(texts.iter().any(|t| t.contains("left out shadow_downsample")), "{texts:?}");
    assert!(
        texts.iter().any(|t| t.contains("Hitches: 1 pipelines built inside frames, 120 ms")),
        "{texts:?}"
    );
    // Text is drawn: light pixels in the label column.
    let light = (0..size[1])
        .flat_map(|y| (0..120).map(move |x| (x, y)))
        .filter(|&(x, y)| pixels[y * size[0] + x][0] > 200)
        .count();
    assert!(light > 200, "label glyphs rasterised: {light} px");

    // Disabled: the overlay adds nothing to the frame.
    let off = ProfilerOverlay {
        stats: &stats,
        budget: Some((table, 1.0)),
        plan: Some(&plan),
        hitches: &hitches,
        enabled: false,
    };
    let (pixels_off, texts_off) = run_overlay(&off, size);
    assert!(texts_off.is_empty(), "{texts_off:?}");
    assert_eq!(pixels_off.iter().filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90).count(), 0);
}
