//! `brume demo` in a real window under Xvfb: it starts, presents frames with zero
//! validation errors (synchronization validation on) and the screenshot is not blank; and
//! after a flight (`--fly forward`, temporal on as colonnade.toml has it) its last frame is
//! the still camera's, with no ghost of the way there.
//! `cargo test demo` runs it; .ci/apt-packages.sh installs xvfb.
use std::process::Command;

/// A PNG's (width, height) and its pixel bytes.
fn read_png(path: &std::path::Path) -> ((u32, u32), Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("png file")));
    let mut reader = decoder.read_info().expect("png");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("frame");
    buf.truncate(info.buffer_size());
    ((info.width, info.height), buf)
}

/// `brume demo colonnade.toml` under Xvfb at 320×180 with validation on, for `frames`
/// frames with `extra` arguments: what it printed, once it exited cleanly with every frame
/// presented and no validation error.
fn run_demo(frames: u32, extra: &[&str]) -> String {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        panic!("xvfb-run is missing: bash .ci/apt-packages.sh installs it");
    }
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let runtime = std::env::temp_dir().join("brume-xdg");
    std::fs::create_dir_all(&runtime).expect("runtime dir");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24", env!("CARGO_BIN_EXE_brume"), "demo"])
        .args(["assets/scenes/colonnade.toml", "--size", "320", "180", "--validation"])
        .args(["--frames", &frames.to_string()])
        .args(extra)
        .env("XDG_RUNTIME_DIR", &runtime)
        .current_dir(root)
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(text.contains(&format!("{frames} frames presented, 0 validation errors")), "{text}");
    text
}

/// A path for this test process's `name`.png in the temp folder.
fn temp_png(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("brume-demo-{name}-{}.png", std::process::id()))
}

#[test]
fn demo_under_xvfb_presents_frames_clean_and_the_screenshot_is_not_blank() {
    let (shot, window) = (temp_png("shot"), temp_png("window"));
    let path = |p: &std::path::Path| p.to_str().expect("a UTF-8 temp path").to_string();
    let (shot_arg, window_arg) = (path(&shot), path(&window));
    let text = run_demo(4, &["--screenshot", &shot_arg, "--window-screenshot", &window_arg]);
    // The egui overlay (profiler, plan, fog controls) was drawn into the window.
    let vertices: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("overlay: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(vertices > 1000, "the overlay drew {vertices} vertices: {text}");
    let (size, pixels) = read_png(&shot);
    let lit = pixels.chunks(3).filter(|p| p.iter().any(|&c| c > 20)).count();
    assert_eq!(size, (320, 180));
    assert!(lit > pixels.len() / 3 / 4, "the screenshot is nearly blank: {lit} lit pixels");
    // The window as shown: the overlay's dark panel on the left, the scene on the right.
    let (size, shown) = read_png(&window);
    assert_eq!(size, (320, 180));
    let differs = shown
        .chunks(3)
        .zip(pixels.chunks(3))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 40))
        .count();
    assert!(
        differs > 320 * 180 / 10,
        "the window shows no overlay: {differs} pixels differ from the composite"
    );
    let _ = std::fs::remove_file(&shot);
    let _ = std::fs::remove_file(&window);
}

/// The demo's screenshot after `frames` frames with `extra` arguments: its RGB bytes and
/// what the demo printed.
fn demo_screenshot(frames: u32, extra: &[&str], name: &str) -> (Vec<u8>, String) {
    let shot = temp_png(name);
    let shot_arg = shot.to_str().expect("a UTF-8 temp path").to_string();
    let mut args = extra.to_vec();
    args.extend(["--screenshot", &shot_arg]);
    let text = run_demo(frames, &args);
    let (size, pixels) = read_png(&shot);
    assert_eq!(size, (320, 180));
    let _ = std::fs::remove_file(&shot);
    (pixels, text)
}

#[test]
fn demo_flying_forward_leaves_no_ghost_on_the_last_frame() {
    // 16 frames of 0.3 m a frame along the view, ending on the scene's own view, against
    // 17 frames held there. A history that smeared would leave the pillars' edges and the
    // shafts where they were (docs/temporal.md, "The demo in flight").
    let (flown, text) = demo_screenshot(17, &["--fly", "forward"], "flown");
    assert!(text.contains("camera: 4.80 m from where it started"), "the camera did not fly: {text}");
    let (still, _) = demo_screenshot(17, &[], "still");
    let largest = flown.iter().zip(&still).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
    let mean = flown.iter().zip(&still).map(|(x, y)| x.abs_diff(*y) as f64).sum::<f64>() / still.len() as f64;
    eprintln!("flown against still: mean {mean:.3}, max {largest} of 255");
    assert_eq!(flown.len(), still.len());
    assert!(largest <= 4 && mean < 0.5, "a ghost of the flight is left: mean {mean}, max {largest}");
}
