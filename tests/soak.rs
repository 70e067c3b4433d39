//! A frame costs no memory: every asset scene, the ray march, temporal reprojection with a
//! moving camera (noise, fog volumes), the async path and three frames in flight, each for
//! 200 frames in a plain loop without validation (the layers' own bookkeeping grows). The
//! process's resident and peak memory may grow by less than 16 KB a frame between frame
//! 50 and the end, and the device allocator and the plugin must hold what they held at
//! frame 50. Before the fix, lavapipe compiled a shader a frame for the light bins
//! (≈330 KB a frame) and for night_street's surfaces (≈1 MB a frame): docs/memory.md.
use brume_cli::soak;

#[test]
fn no_frame_costs_memory() {
    let cases = soak::standard_cases(&soak::assets_dir(), 200, true).expect("soak cases");
    assert!(cases.len() >= 15, "every asset scene and the variations: {}", cases.len());
    let mut failures = Vec::new();
    // One device for every case: lavapipe 22.3 once aborted tearing one down (docs/toolchain.md).
    let device = soak::soak_device().expect("device");
    for case in &cases {
        let r = soak::run_on(&device, case).expect("soak run");
        eprintln!("{}", r.line());
        // The plugin holds its volumes, history, per-frame slots and buffers.
        assert!(r.end.fog.volumes > 0 && r.end.fog.per_frame > 0 && r.end.fog.buffers > 0, "{:?}", r.end.fog);
        // A temporal history (on by default) unless the per-pixel march replaces the froxels.
        let history = case.scene.fog.settings.temporal.is_some() && case.ray_march.is_none();
        assert_eq!(r.end.fog.history > 0, history, "{}", case.name);
        assert!(
            r.end.device.allocated_bytes >= r.end.fog.total(),
            "{}: the plugin's memory is the device's",
            case.name
        );
        if let Err(e) = soak::check(&r) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "memory grows:\n  {}", failures.join("\n  "));
}

/// The check itself fails on growth: a reading 200 frames later with 4 MB more resident
/// memory (20 KB a frame), or one more device allocation, is refused.
#[test]
fn the_check_refuses_growth() {
    let reading = |frame: u32, resident: u64, allocations: u64| soak::MemoryReading {
        frame,
        process: soak::ProcessMemory { resident, peak: resident },
        device: brume_vk::MemoryUsage {
            allocations,
            allocated_bytes: allocations * 1024,
            blocks: 1,
            block_bytes: 1 << 20,
        },
        fog: Default::default(),
    };
    let r = |end_resident: u64, end_allocations: u64| soak::SoakResult {
        name: "probe".into(),
        warm: reading(50, 100 << 20, 10),
        end: reading(250, end_resident, end_allocations),
    };
    assert!(soak::check(&r(100 << 20, 10)).is_ok());
    assert!(soak::check(&r((100 << 20) + 200 * 8 * 1024, 10)).is_ok(), "8 KB a frame is under the bound");
    assert!(soak::check(&r((100 << 20) + 200 * 20 * 1024, 10)).is_err(), "20 KB a frame is over it");
    assert!(soak::check(&r(100 << 20, 11)).is_err(), "a device allocation more");
}
