//! brume-vk on a real device (lavapipe in CI) with validation and synchronization
//! validation on. Each test owns its device, so each validation log is its own.
use brume_vk::{
    barrier, vk, Binding, BindingKind, Buffer, BufferDesc, ComputePipeline, ComputePipelineDesc, Device,
    MemoryLocation, Resource, TexelView,
};
use std::sync::Arc;

fn smoke_pipeline(device: &Arc<Device>) -> ComputePipeline {
    let spirv = brume_shaders::spirv("smoke_fill.cs").expect("smoke shader is built");
    ComputePipeline::new(
        device,
        &ComputePipelineDesc {
            name: "smoke_fill",
            spirv: &spirv,
            bindings: &[Binding::new(0, BindingKind::StorageBuffer)],
            push_constant_bytes: 8,
            specialization: &[],
        },
    )
    .expect("pipeline")
}

fn storage_buffer(device: &Arc<Device>, count: u32) -> Buffer {
    Buffer::new(
        device,
        &BufferDesc {
            name: "smoke output",
            size: 4 * count as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::GpuOnly,
        },
    )
    .expect("buffer")
}

fn push(bias: u32, count: u32) -> Vec<u8> {
    [bias, count].iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn smoke_dispatch_reads_back_real_values_and_leaves_no_leaks() {
    let device = Device::new_validated().expect("a Vulkan device (lavapipe)");
    let log = device.validation_log();
    {
        let count = 1000u32;
        let pipeline = smoke_pipeline(&device);
        let out = storage_buffer(&device, count);
        let set = pipeline.descriptor_set(&[(0, Resource::Buffer(&out))]).expect("set");
        device
            .submit_and_wait(|cmd| {
                pipeline.push(cmd, &push(7, count))?;
                pipeline.dispatch(cmd, &set, [count.div_ceil(64), 1, 1]);
                Ok(())
            })
            .expect("submit");
        let bytes = out.read_back(&device).expect("read back");
        let values: Vec<u32> =
            bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        for (i, v) in values.iter().enumerate() {
            assert_eq!(*v, (i * i) as u32 + 7, "element {i}");
        }
    }
    drop(device); // destroys device and instance: the leak report goes to the same log
    log.assert_clean();
}

#[test]
fn missing_barrier_between_dispatch_and_copy_is_caught() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    std::env::set_var("BRUME_VALIDATION_QUIET", "1");
    {
        let pipeline = smoke_pipeline(&device);
        let out = storage_buffer(&device, 64);
        let dst = Buffer::new(
            &device,
            &BufferDesc {
                name: "copy dst",
                size: 256,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuOnly,
            },
        )
        .expect("buffer");
        let set = pipeline.descriptor_set(&[(0, Resource::Buffer(&out))]).expect("set");
        device
            .submit_and_wait(|cmd| {
                pipeline.push(cmd, &push(0, 64))?;
                pipeline.dispatch(cmd, &set, [1, 1, 1]);
                // Deliberately no barrier here: the copy reads what the dispatch writes.
                let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: 256 }];
                // SAFETY: live buffers in a recording command buffer.
                unsafe { device.raw().cmd_copy_buffer(cmd, out.raw(), dst.raw(), &region) };
                Ok(())
            })
            .expect("submit");
    }
    assert!(log.error_count() > 0, "synchronization validation did not report the missing barrier");
    assert!(
        log.messages().iter().any(|m| m.contains("SYNC-HAZARD-READ-AFTER-WRITE")),
        "{:?}",
        log.messages()
    );
}

#[test]
fn the_same_sequence_with_a_barrier_is_clean() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    {
        let pipeline = smoke_pipeline(&device);
        let out = storage_buffer(&device, 64);
        let dst = Buffer::new(
            &device,
            &BufferDesc {
                name: "copy dst",
                size: 256,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocation::GpuOnly,
            },
        )
        .expect("buffer");
        let set = pipeline.descriptor_set(&[(0, Resource::Buffer(&out))]).expect("set");
        device
            .submit_and_wait(|cmd| {
                pipeline.push(cmd, &push(0, 64))?;
                pipeline.dispatch(cmd, &set, [1, 1, 1]);
                barrier::memory(
                    &device,
                    cmd,
                    (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_WRITE),
                    (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ),
                );
                let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: 256 }];
                // SAFETY: live buffers in a recording command buffer.
                unsafe { device.raw().cmd_copy_buffer(cmd, out.raw(), dst.raw(), &region) };
                Ok(())
            })
            .expect("submit");
    }
    drop(device);
    log.assert_clean();
}

#[test]
fn wrong_push_constant_size_is_an_error_not_a_crash() {
    let device = Device::new_validated().expect("device");
    let pipeline = smoke_pipeline(&device);
    let r = device.submit_and_wait(|cmd| pipeline.push(cmd, &[0u8; 4]));
    assert!(r.unwrap_err().to_string().contains("8"));
    assert!(brume_vk::Buffer::new(
        &device,
        &BufferDesc {
            name: "zero",
            size: 0,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuOnly
        }
    )
    .is_err());
}

#[test]
fn timeline_and_frames_in_flight() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    {
        let pipeline = smoke_pipeline(&device);
        let out = storage_buffer(&device, 64);
        let set = pipeline.descriptor_set(&[(0, Resource::Buffer(&out))]).expect("set");
        let mut frames =
            brume_vk::FramesInFlight::new(&device, device.graphics_queue().family, 2).expect("ring");
        for bias in 0..5u32 {
            let cmd = frames.begin().expect("begin");
            device.begin_label(cmd, "smoke frame");
            if bias > 0 {
                brume_vk::barrier::compute_to_compute(&device, cmd);
            }
            pipeline.push(cmd, &push(bias, 64)).expect("push");
            pipeline.dispatch(cmd, &set, [1, 1, 1]);
            device.end_label(cmd);
            frames.submit(device.graphics_queue()).expect("submit");
        }
        frames.wait_all().expect("wait");
        let bytes = out.read_back(&device).expect("read");
        assert_eq!(
            u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]),
            9 + 4,
            "last frame's bias wins"
        );
        let t = brume_vk::TimelineSemaphore::new(&device, 3, "t").expect("timeline");
        t.signal(5).expect("signal");
        assert_eq!(t.value().expect("value"), 5);
        t.wait(5, 1_000_000).expect("already reached");
    }
    drop(device);
    log.assert_clean();
}

#[test]
fn every_spirv_module_passes_spirv_val() {
    let dir = std::env::temp_dir().join(format!("brume-spirv-val-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    assert!(!brume_shaders::MODULES.is_empty());
    for (name, _stage, bytes) in brume_shaders::MODULES {
        let path = dir.join(format!("{name}.spv"));
        std::fs::write(&path, bytes).expect("write");
        let out = std::process::Command::new("spirv-val")
            .args(["--target-env", "vulkan1.3"])
            .arg(&path)
            .output()
            .expect("spirv-val is installed (Debian package spirv-tools)");
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

#[test]
fn specialization_constants_reach_the_shader() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    {
        let spirv = brume_shaders::spirv("smoke_spec.cs").expect("built");
        let pipeline = ComputePipeline::new(
            &device,
            &ComputePipelineDesc {
                name: "smoke_spec",
                spirv: &spirv,
                bindings: &[Binding::new(0, BindingKind::StorageBuffer)],
                push_constant_bytes: 0,
                specialization: &[(0, 3), (1, 11)],
            },
        )
        .expect("pipeline");
        let out = storage_buffer(&device, 256);
        let set = pipeline.descriptor_set(&[(0, Resource::Buffer(&out))]).expect("set");
        device
            .submit_and_wait(|cmd| {
                pipeline.dispatch(cmd, &set, [4, 1, 1]);
                Ok(())
            })
            .expect("submit");
        let bytes = out.read_back(&device).expect("read");
        for i in [0usize, 1, 100, 255] {
            let v = u32::from_le_bytes([bytes[4 * i], bytes[4 * i + 1], bytes[4 * i + 2], bytes[4 * i + 3]]);
            assert_eq!(v, i as u32 * 3 + 11);
        }
    }
    drop(device);
    log.assert_clean();
}

#[test]
fn a_leaked_object_shows_up_in_the_leak_report() {
    std::env::set_var("BRUME_VALIDATION_QUIET", "1");
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    let info = vk::BufferCreateInfo::default().size(64).usage(vk::BufferUsageFlags::STORAGE_BUFFER);
    // SAFETY: a valid device; the buffer is deliberately never destroyed.
    let _leaked = unsafe { device.raw().create_buffer(&info, None) }.expect("buffer");
    drop(device);
    assert!(log.error_count() > 0, "the validation layer's leak report did not reach the log");
    assert!(
        log.messages().iter().any(|m| m.contains("VkBuffer") || m.contains("BUFFER")),
        "{:?}",
        log.messages()
    );
}

#[test]
fn a_texel_view_is_made_checked_and_destroyed() {
    let device = Device::new_validated().expect("device");
    let log = device.validation_log();
    {
        let buffer = Buffer::new(
            &device,
            &BufferDesc {
                name: "texel table",
                size: 256,
                usage: vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
                location: MemoryLocation::GpuOnly,
            },
        )
        .expect("buffer");
        let view = TexelView::new(&device, &buffer, vk::Format::R32G32B32A32_SFLOAT, "table").expect("view");
        assert_ne!(view.raw(), vk::BufferView::null());
        // A format outside the three every device reads as uniform texels: an error naming the view.
        let err = TexelView::new(&device, &buffer, vk::Format::R8G8B8A8_UNORM, "bytes")
            .err()
            .expect("an unsupported format is an error");
        assert!(err.to_string().contains("bytes"), "{err}");
        drop(view);
    }
    drop(device); // the leak report: the view was destroyed
    log.assert_clean();
}
