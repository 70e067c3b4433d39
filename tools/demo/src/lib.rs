//! brume-demo: `brume demo`, the interactive window — a free-fly camera over a scene, the
//! fog recorded into a swapchain through the host, and an egui overlay (F1) with the GPU
//! profiler per pass, the frame plan and live fog controls; the shaders reload when their
//! HLSL changes.
//!
//! Data flow: [`demo::run`] (winit event loop → per frame: input → camera → host + fog
//! record → blit to the swapchain image → [`demo_ui::DemoUi`] on top → present);
//! [`shader_reload::ShaderWatcher`] recompiles changed HLSL and the plugin is rebuilt only
//! when every module compiled.

#![warn(missing_docs)]

pub mod demo;
pub mod demo_ui;
pub mod shader_reload;
