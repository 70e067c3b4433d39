//! The soak: a scene rendered for hundreds of frames in a plain loop (host, fog, a
//! frames-in-flight ring; no validation, no profiler), with the process's resident memory
//! and the device allocator's holdings read after the warm-up and at the end. A frame must
//! cost no memory: what grows between the two is a leak, in Brume or in the driver
//! (docs/memory.md has the one lavapipe had).

use crate::render::Ring;
use crate::{LabError, Result};
use brume_fog::{Executor, FogMemory, FogPlugin, FogPluginDesc, RayMarchSettings};
use brume_host::{AsyncFrames, Host, HostDesc};
use brume_scene::Scene;
use brume_vk::{Device, DeviceDesc, FramesInFlight, InstanceDesc, MemoryUsage};
use std::sync::Arc;

/// Frames rendered before the first reading: pipelines, variants, history and the
/// driver's own caches are all made by then.
pub const WARM_UP_FRAMES: u32 = 50;

/// What to soak.
#[derive(Clone, Debug)]
pub struct SoakCase {
    /// A name for the report.
    pub name: String,
    /// The scene (its size and settings as they are).
    pub scene: Scene,
    /// Frames in all (> [`WARM_UP_FRAMES`]).
    pub frames: u32,
    /// Frames in flight.
    pub in_flight: usize,
    /// The async path: compute phase and apply in separate submissions.
    pub async_compute: bool,
    /// The per-pixel ray march instead of the froxels.
    pub ray_march: Option<RayMarchSettings>,
    /// Turn the camera a little every frame and advance the scene's time (the noise's
    /// wind), so temporal reprojection and the plan see a moving view.
    pub moving: bool,
}

/// Resident memory of this process, from /proc/self/status (Linux).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ProcessMemory {
    /// VmRSS: resident now, bytes.
    pub resident: u64,
    /// VmHWM: the peak resident so far, bytes.
    pub peak: u64,
}

impl ProcessMemory {
    /// Restarts the peak (VmHWM) at the resident memory now, so a reading after this one
    /// sees this run's peak, not an earlier one's. False where the kernel does not allow it.
    pub fn reset_peak() -> bool {
        std::fs::write("/proc/self/clear_refs", "5").is_ok()
    }

    /// Reads it now; `None` where /proc is not there.
    pub fn now() -> Option<ProcessMemory> {
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let field = |key: &str| -> Option<u64> {
            let line = status.lines().find(|l| l.starts_with(key))?;
            let kb: u64 = line[key.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
            Some(kb * 1024)
        };
        Some(ProcessMemory { resident: field("VmRSS:")?, peak: field("VmHWM:")? })
    }
}

/// One reading: the process, the device allocator, the plugin.
#[derive(Clone, Copy, Debug, Default)]
pub struct MemoryReading {
    /// Frames rendered when it was taken.
    pub frame: u32,
    /// The process.
    pub process: ProcessMemory,
    /// The device's allocator.
    pub device: MemoryUsage,
    /// The fog plugin's own.
    pub fog: FogMemory,
}

impl MemoryReading {
    /// Reads the process, `device`'s allocator and `fog` now; `None` where /proc is not there.
    pub fn take(frame: u32, device: &Device, fog: &FogPlugin) -> Option<MemoryReading> {
        Some(MemoryReading {
            frame,
            process: ProcessMemory::now()?,
            device: device.memory_usage().ok()?,
            fog: fog.device_memory(),
        })
    }

    /// The reading as timings.json shows it.
    pub fn to_json(&self) -> serde_json::Value {
        let f = &self.fog;
        serde_json::json!({
            "frame": self.frame,
            "process_resident_bytes": self.process.resident,
            "process_peak_bytes": self.process.peak,
            "device_allocations": self.device.allocations,
            "device_allocated_bytes": self.device.allocated_bytes,
            "device_block_bytes": self.device.block_bytes,
            "fog_bytes": {
                "volumes": f.volumes, "history": f.history, "per_frame": f.per_frame,
                "buffers": f.buffers, "debug": f.debug, "retired": f.retired, "total": f.total(),
            },
            "fog_descriptor_sets": f.descriptor_sets,
        })
    }
}

/// A soak's two readings.
#[derive(Clone, Debug)]
pub struct SoakResult {
    /// The case's name.
    pub name: String,
    /// After [`WARM_UP_FRAMES`].
    pub warm: MemoryReading,
    /// After the last frame.
    pub end: MemoryReading,
}

/// How much `what` of the readings grew per frame from `warm` to `end`, bytes.
pub fn growth_per_frame(
    warm: &MemoryReading,
    end: &MemoryReading,
    what: impl Fn(&MemoryReading) -> u64,
) -> f64 {
    let frames = end.frame.saturating_sub(warm.frame).max(1) as f64;
    (what(end) as f64 - what(warm) as f64) / frames
}

impl SoakResult {
    /// Growth of the peak resident memory per frame between the readings, bytes.
    pub fn peak_growth_per_frame(&self) -> f64 {
        growth_per_frame(&self.warm, &self.end, |m| m.process.peak)
    }

    /// Growth of the resident memory per frame between the readings, bytes.
    pub fn resident_growth_per_frame(&self) -> f64 {
        growth_per_frame(&self.warm, &self.end, |m| m.process.resident)
    }

    /// One line for a report.
    pub fn line(&self) -> String {
        let mb = |b: u64| b as f64 / (1024.0 * 1024.0);
        format!(
            "{:<28} RSS {:7.1} -> {:7.1} MB ({:+8.0} B/frame, peak {:+8.0} B/frame), device {} allocations {:.2} MB -> {} {:.2} MB, fog {:.2} MB",
            self.name,
            mb(self.warm.process.resident),
            mb(self.end.process.resident),
            self.resident_growth_per_frame(),
            self.peak_growth_per_frame(),
            self.warm.device.allocations,
            mb(self.warm.device.allocated_bytes),
            self.end.device.allocations,
            mb(self.end.device.allocated_bytes),
            mb(self.end.fog.total()),
        )
    }
}

/// Runs the case on a device of its own (no validation: the layers' own bookkeeping grows).
pub fn run(case: &SoakCase) -> Result<SoakResult> {
    let device = soak_device()?;
    let result = run_on(&device, case);
    drop(device);
    result
}

/// A device for soaking: no validation (the layers' own bookkeeping grows).
pub fn soak_device() -> Result<Arc<Device>> {
    let instance = InstanceDesc { validation: false, sync_validation: false, ..InstanceDesc::default() };
    Ok(Device::new(&DeviceDesc { instance, device_name: None, extensions: Vec::new() })?)
}

/// Runs the case on `device` (shared by several cases: lavapipe 22.3 has crashed tearing
/// devices down, docs/toolchain.md, so the test makes one).
pub fn run_on(device: &Arc<Device>, case: &SoakCase) -> Result<SoakResult> {
    if case.frames <= WARM_UP_FRAMES {
        return Err(LabError::Usage(format!("soak {:?}: frames must exceed {WARM_UP_FRAMES}", case.name)));
    }
    case.scene.fog.validate()?;
    let scene = &case.scene;
    let size = [scene.width, scene.height];
    let host = Host::new(&HostDesc {
        device,
        geometry: &scene.geometry,
        size,
        shadow_resolution: 512,
        light_shadow_faces: brume_host::light_shadows::face_count(&scene.fog),
        light_shadow_resolution: 256,
    })?;
    let mut fog = FogPlugin::new(&FogPluginDesc {
        device,
        settings: &scene.fog.settings,
        scene: Some(&scene.fog),
        output_size: size,
        frames_in_flight: case.in_flight as u32,
        sun_atlas: Some(host.sun_atlas_desc()),
        debug_outputs: false,
    })?;
    fog.set_ray_march(case.ray_march)?;
    let mut ring = if case.async_compute {
        Ring::Async(AsyncFrames::new(device, case.in_flight)?)
    } else {
        Ring::Inline(FramesInFlight::new(device, device.graphics_queue().family, case.in_flight)?)
    };
    let mut fog_scene = scene.fog.clone();
    let reading = |frame: u32, fog: &FogPlugin| -> Result<MemoryReading> {
        MemoryReading::take(frame, device, fog)
            .ok_or_else(|| LabError::Other("soak: /proc/self/status cannot be read".into()))
    };
    let mut warm = None;
    for f in 0..case.frames {
        if f == WARM_UP_FRAMES {
            ring.wait_all()?;
            ProcessMemory::reset_peak();
            warm = Some(reading(f, &fog)?);
        }
        if case.moving {
            moved(&mut fog_scene, &scene.fog, f);
        }
        let cmds = ring.begin()?;
        if let Some(a) = cmds.1 {
            let shadows =
                host.record_shadows(&mut Executor::new(device, a.shadows, None, "graphics"), &fog_scene)?;
            let inputs = host.frame_inputs(&shadows, ring.serial()?);
            fog.record_compute(&mut Executor::new(device, a.compute, None, "compute"), &fog_scene, &inputs)?;
            host.record_surfaces(&mut Executor::new(device, a.surfaces, None, "graphics"), &fog_scene)?;
            fog.record_apply(&mut Executor::new(device, a.apply, None, "graphics"), &inputs)?;
        } else {
            let mut exec = Executor::new(device, cmds.0, None, "graphics");
            let shadows = host.record(&mut exec, &fog_scene)?;
            fog.record(&mut exec, &fog_scene, &host.frame_inputs(&shadows, ring.serial()?))?;
        }
        ring.submit(device)?;
    }
    ring.wait_all()?;
    // The queue fully idle before this case's ring, plugin and host are destroyed: after
    // the async case (timeline semaphores), lavapipe 22.3's queue thread deadlocked on the
    // next case's first submission in 2 of 3 runs. The cause was the ring's semaphores
    // destroyed under Mesa's submit thread, which the rings' own drop now prevents
    // (docs/toolchain.md); this stays as the plain rule for a host.
    device.wait_idle()?;
    let end = reading(case.frames, &fog)?;
    let warm = warm.ok_or_else(|| LabError::Other("soak: no warm reading".into()))?;
    Ok(SoakResult { name: case.name.clone(), warm, end })
}

/// The scene at frame `f` of a moving soak: the camera turned about its position by up to
/// ±3° (a slow sway, so the view stays the scene's) and the time advanced at 60 Hz.
fn moved(now: &mut brume_fog::FogScene, start: &brume_fog::FogScene, f: u32) {
    let cam = &start.camera;
    let angle = 0.05 * (f as f32 * 0.1).sin();
    let turn = brume_fog::glam::Quat::from_axis_angle(cam.up.normalize_or(brume_fog::glam::Vec3::Y), angle);
    now.camera.look_at = cam.position + turn * (cam.look_at - cam.position);
    now.time = start.time + f as f64 / 60.0;
}

/// The bound a frame must stay under: resident and peak resident growth per frame between
/// the readings, bytes (issue "A frame costs no memory").
pub const GROWTH_BOUND_BYTES_PER_FRAME: f64 = 16.0 * 1024.0;

/// Whether `r` stays within the bounds: resident and peak resident growth under
/// [`GROWTH_BOUND_BYTES_PER_FRAME`], and the device allocator and the plugin holding what
/// they held after the warm-up. `Err` says which and by how much.
pub fn check(r: &SoakResult) -> std::result::Result<(), String> {
    let mut problems = Vec::new();
    if r.peak_growth_per_frame() >= GROWTH_BOUND_BYTES_PER_FRAME {
        problems.push(format!("peak RSS grows {:.0} B a frame", r.peak_growth_per_frame()));
    }
    if r.resident_growth_per_frame() >= GROWTH_BOUND_BYTES_PER_FRAME {
        problems.push(format!("RSS grows {:.0} B a frame", r.resident_growth_per_frame()));
    }
    if r.end.device != r.warm.device {
        problems.push(format!("device memory {:?} -> {:?}", r.warm.device, r.end.device));
    }
    if r.end.fog != r.warm.fog {
        problems.push(format!("fog memory {:?} -> {:?}", r.warm.fog, r.end.fog));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("{}: {}", r.name, problems.join("; ")))
    }
}

/// The soak suite: every asset scene, then the ray march, temporal reprojection with a
/// moving camera (noise and fog volumes), and the async path, `frames` each, at 96×54.
/// With `small_volume` the froxel grid is 40×24×32: what leaks per dispatch leaks at any
/// size, and the suite then fits the normal test run.
pub fn standard_cases(assets: &std::path::Path, frames: u32, small_volume: bool) -> Result<Vec<SoakCase>> {
    let load = |name: &str| -> Result<Scene> {
        let mut s = Scene::load(&assets.join("scenes").join(name))?.with_size(96, 54);
        if small_volume {
            s.fog.settings.resolution = [40, 24, 32];
        }
        Ok(s)
    };
    let case = |name: &str, scene: Scene| SoakCase {
        name: name.to_string(),
        scene,
        frames,
        in_flight: 2,
        async_compute: false,
        ray_march: None,
        moving: false,
    };
    let mut cases = Vec::new();
    let mut files: Vec<String> = std::fs::read_dir(assets.join("scenes"))
        .map_err(|e| LabError::Io { path: assets.display().to_string(), problem: e.to_string() })?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    for f in &files {
        cases.push(case(f, load(f)?));
    }
    let temporal = |name: &str| -> Result<Scene> {
        let mut s = load(name)?;
        s.fog.settings.temporal = Some(0.9);
        Ok(s)
    };
    cases.push(SoakCase {
        moving: true,
        ..case("fog_volumes.toml temporal moving", temporal("fog_volumes.toml")?)
    });
    cases.push(SoakCase {
        moving: true,
        ..case("noise_fog.toml temporal moving", temporal("noise_fog.toml")?)
    });
    cases.push(SoakCase {
        ray_march: Some(RayMarchSettings { steps: 32, jitter: true }),
        ..case("default.toml march 32", load("default.toml")?)
    });
    cases.push(SoakCase { async_compute: true, ..case("default.toml async", load("default.toml")?) });
    cases.push(SoakCase {
        in_flight: 3,
        moving: true,
        ..case("height_fog.toml 3 in flight moving", load("height_fog.toml")?)
    });
    Ok(cases)
}

/// The repository's assets/ folder, found from this crate's source location.
pub fn assets_dir() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    dir.canonicalize().unwrap_or(dir)
}
