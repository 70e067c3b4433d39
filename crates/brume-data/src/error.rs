//! The one error plain data can have: a value that cannot be rendered, naming its field.

/// A scene or settings value that cannot be rendered.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid fog input: {field}: {problem}")]
pub struct InputError {
    /// The field, e.g. `settings.resolution` or `light[2].intensity`.
    pub field: String,
    /// What is wrong with it.
    pub problem: String,
}

impl InputError {
    /// An error naming `field`.
    pub fn invalid(field: impl Into<String>, problem: impl Into<String>) -> InputError {
        InputError { field: field.into(), problem: problem.into() }
    }
}

/// The result type of validation.
pub type Result<T> = std::result::Result<T, InputError>;
