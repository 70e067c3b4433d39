//! brume-vk: the thin ash layer every other Brume crate stands on.
//!
//! Data flow: [`Instance`] (loader, validation layers, a debug messenger that counts what
//! validation reports into a [`ValidationLog`]) → [`Device`] (physical-device choice,
//! graphics queue plus async-compute queue where one exists, gpu-allocator memory, a
//! pipeline cache) → resources ([`Buffer`], [`Image`], [`Sampler`], [`TexelView`]), pipelines
//! ([`ComputePipeline`], [`GraphicsPipeline`]) and [`DescriptorSet`]s, all of which hold an
//! `Arc<Device>` and destroy themselves when dropped → recording ([`CommandBuffer`],
//! [`barrier`], debug labels) → submission ([`TimelineSemaphore`], [`FramesInFlight`],
//! [`Device::submit_and_wait`]).
//!
//! Every fallible call returns [`Result`]; nothing here unwraps a driver result.

#![warn(missing_docs)]

mod buffer;
mod command;
mod debug;
mod descriptor;
mod device;
mod error;
mod image;
mod instance;
mod physical;
mod pipeline;
mod queues;
mod sampler;
pub mod spirv;
mod swapchain;
mod sync;
mod texel_view;
mod transfer;

pub mod barrier;

pub use ash;
pub use ash::vk;
pub use buffer::{Buffer, BufferDesc};
pub use command::CommandBuffer;
pub use debug::{ForeignMessenger, ValidationLog};
pub use descriptor::{Binding, BindingKind, DescriptorSet, Resource};
pub use device::{Device, DeviceDesc, ForeignDeviceDesc, MemoryUsage, Queue};
pub use error::{Error, Result};
pub use gpu_allocator::MemoryLocation;
pub use image::{Image, ImageDesc};
pub use instance::{Instance, InstanceDesc};
pub use physical::{choose_physical_device, DeviceKind, PhysicalDeviceInfo};
pub use pipeline::{
    ComputePipeline, ComputePipelineDesc, DepthDesc, GraphicsPipeline, GraphicsPipelineDesc, VertexLayout,
};
pub use queues::{plan_queues, QueueFamilyDesc, QueuePlan};
pub use sampler::{Sampler, SamplerDesc};
pub use swapchain::{BinarySemaphore, Swapchain};
pub use sync::{submit, FramesInFlight, TimelineSemaphore};
pub use texel_view::TexelView;
