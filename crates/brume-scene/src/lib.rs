//! brume-scene: scene files, format 1 (see docs/scene-format.md).
//!
//! Data flow: a `.toml` file → [`file`] (serde structs that mirror the file, unknown keys
//! rejected) → checks that name the key (finite numbers, non-negative coefficients,
//! non-zero directions) → [`Scene`]: the plain-data [`brume_data::FogScene`] plus the
//! opaque [`Geometry`] (boxes, and triangles loaded from OBJ files with tobj) and the
//! default output size.

#![warn(missing_docs)]

mod convert;
mod error;
mod file;
mod geometry;
mod gltf_mesh;
mod motion;

pub use error::SceneError;
pub use geometry::{BoxShape, Geometry, Triangle};
pub use motion::{CameraMotion, LightMotion, Motion};

use std::path::{Path, PathBuf};

/// A loaded scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The file it came from.
    pub path: PathBuf,
    /// What the fog needs.
    pub fog: brume_data::FogScene,
    /// Opaque geometry.
    pub geometry: Geometry,
    /// Default output width, pixels.
    pub width: u32,
    /// Default output height, pixels.
    pub height: u32,
    /// How the camera and lights move from frame to frame (still by default).
    pub motion: Motion,
}

impl Scene {
    /// Loads and checks a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::new(path, "", format!("cannot read the file: {e}")))?;
        Self::parse(&text, path)
    }

    /// Parses scene text; `path` names it in errors and anchors relative mesh paths.
    pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let file: file::SceneFile =
            toml::from_str(text).map_err(|e| SceneError::from_toml(path, text, &e))?;
        convert::scene(file, path)
    }

    /// A copy with the output size (and the camera's aspect) changed.
    pub fn with_size(mut self, width: u32, height: u32) -> Scene {
        self.width = width;
        self.height = height;
        self.fog.camera.aspect = width as f32 / height as f32;
        self
    }

    /// The fog at frame `k` of the scene's motion (frame 0: `self.fog`).
    pub fn fog_at(&self, k: u32) -> brume_data::FogScene {
        self.motion.fog_at(&self.fog, k)
    }

    /// The scene as it stands at frame `k` (what `brume reference --frame K` renders).
    pub fn at_frame(&self, k: u32) -> Scene {
        Scene { fog: self.fog_at(k), ..self.clone() }
    }
}
