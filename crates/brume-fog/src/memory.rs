//! What the fog plugin holds in device memory, by what it is for ([`FogPlugin::device_memory`]).
//!
//! Every figure is the size of the gpu-allocator allocations behind the plugin's own
//! images and buffers, so an engine can put the fog against its memory budget. It changes
//! only on `FogPlugin::new`, `resize`, the first temporal frame (history), a larger
//! density-texture upload, and while `resize` keeps replaced resources for frames in flight.
//!
//! [`FogPlugin::device_memory`]: crate::FogPlugin::device_memory

/// The plugin's device memory in bytes, by what it is for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FogMemory {
    /// The froxel volumes every frame shares: source J and extinction σt, the early-out
    /// depth tiles, the extinction volume and the ESM atlas pair.
    pub volumes: u64,
    /// Temporal reprojection's two (J, σt) history pairs (0 until a temporal frame).
    pub history: u64,
    /// Per frame in flight: the constants and the scatter volume (q, τ).
    pub per_frame: u64,
    /// Host-written and binned data: the light table, light shadow faces, light bins, fog
    /// volumes and density texels.
    pub buffers: u64,
    /// The debug S and T images (0 without `debug_outputs`).
    pub debug: u64,
    /// Resources `resize` replaced, kept until no frame in flight can use them.
    pub retired: u64,
    /// Descriptor sets held by the frames in flight (a count, not bytes: their pools are
    /// the driver's memory, not the allocator's).
    pub descriptor_sets: u64,
}

impl FogMemory {
    /// All the bytes above.
    pub fn total(&self) -> u64 {
        self.volumes + self.history + self.per_frame + self.buffers + self.debug + self.retired
    }
}
