/// Errors of the fog plugin.
#[derive(Debug, thiserror::Error)]
pub enum FogError {
    /// A scene or settings value that cannot be rendered; names the field.
    #[error("invalid fog input: {field}: {problem}")]
    Invalid {
        /// The field, e.g. `settings.resolution`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A shader the plugin needs was not built.
    #[error("shader {0} is missing from brume-shaders")]
    MissingShader(&'static str),
    /// Vulkan failed.
    #[error(transparent)]
    Vk(#[from] brume_vk::Error),
    /// The profiler reported misuse or failed.
    #[cfg(feature = "profiler")]
    #[error(transparent)]
    Profiler(#[from] brume_profiler::ProfilerError),
    /// An engine's own [`crate::PassScopes`] failed.
    #[error("pass scopes: {0}")]
    Scopes(String),
}

impl FogError {
    /// An [`FogError::Invalid`] naming `field`.
    pub fn invalid(field: impl Into<String>, problem: impl Into<String>) -> FogError {
        FogError::Invalid { field: field.into(), problem: problem.into() }
    }
}

impl From<brume_data::InputError> for FogError {
    fn from(e: brume_data::InputError) -> Self {
        FogError::Invalid { field: e.field, problem: e.problem }
    }
}

impl From<brume_vk::vk::Result> for FogError {
    fn from(e: brume_vk::vk::Result) -> Self {
        FogError::Vk(e.into())
    }
}

/// The plugin's result type.
pub type Result<T> = std::result::Result<T, FogError>;
