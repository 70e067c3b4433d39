use ash::vk;

/// Everything that can go wrong in brume-vk.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The Vulkan loader could not be loaded.
    #[error("the Vulkan loader (libvulkan.so.1) could not be loaded: {0}; install the Debian package `libvulkan1`")]
    Loader(String),
    /// No usable physical device.
    #[error("no usable Vulkan device: {0}; for a CPU device install the Debian package `mesa-vulkan-drivers` (lavapipe)")]
    NoDevice(String),
    /// The validation layer was asked for and is missing.
    #[error("the validation layer VK_LAYER_KHRONOS_validation is not installed; install the Debian package `vulkan-validationlayers`")]
    NoValidationLayer,
    /// A Vulkan call returned an error code.
    #[error("Vulkan call failed: {0}")]
    Vk(#[from] vk::Result),
    /// gpu-allocator failed.
    #[error("GPU memory allocation failed: {0}")]
    Alloc(#[from] gpu_allocator::AllocationError),
    /// An argument that cannot work (size, format, binding ...).
    #[error("invalid request: {0}")]
    Invalid(String),
    /// The validation layer reported errors.
    #[error("the validation layer reported {count} error(s):\n{messages}")]
    Validation {
        /// How many errors.
        count: u32,
        /// Their text, one per line.
        messages: String,
    },
}

/// brume-vk's result type.
pub type Result<T> = std::result::Result<T, Error>;
