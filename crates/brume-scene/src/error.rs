use std::path::{Path, PathBuf};

/// A scene file that cannot be used: names the file, the key and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{}: {}{problem}", file.display(), if key.is_empty() { String::new() } else { format!("{key}: ") })]
pub struct SceneError {
    /// The scene (or mesh) file.
    pub file: PathBuf,
    /// The key, e.g. `medium.scattering` or `light[2].intensity` (empty for the whole file).
    pub key: String,
    /// What is wrong.
    pub problem: String,
}

impl SceneError {
    pub(crate) fn new(file: &Path, key: impl Into<String>, problem: impl Into<String>) -> SceneError {
        SceneError { file: file.to_owned(), key: key.into(), problem: problem.into() }
    }

    /// Turns a TOML/serde error into one that names the line and the key on it.
    pub(crate) fn from_toml(file: &Path, text: &str, e: &toml::de::Error) -> SceneError {
        let message = e.message().trim().to_string();
        let Some(span) = e.span() else { return SceneError::new(file, "", message) };
        let line_no = text[..span.start.min(text.len())].matches('\n').count() + 1;
        let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
        let key =
            line.split('=').next().unwrap_or("").trim().trim_matches(|c| c == '[' || c == ']').to_string();
        SceneError::new(file, key, format!("{message} (line {line_no}: `{line}`)"))
    }
}
