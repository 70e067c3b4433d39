//! The error in motion (docs/temporal.md): named camera paths that end on a scene's own
//! view, so a render along one compares with the reference at its last frame, which is the
//! view the file sets up.
use brume_scene::{CameraMotion, Motion, Scene};

/// The report's camera paths: strafing 0.3 m a frame while turning 1° a frame, and a
/// dolly 0.3 m a frame straight along the view (the case where history resampled across
/// depth slices shows first).
pub const PATHS: &[&str] = &["pan_turn", "forward"];

/// The per-frame camera motion of path `name` for `scene`'s camera.
pub fn camera_motion(scene: &Scene, name: &str) -> Option<CameraMotion> {
    let c = &scene.fog.camera;
    let forward = (c.look_at - c.position).normalize_or_zero();
    let right = forward.cross(c.up).normalize_or_zero();
    match name {
        "pan_turn" => Some(CameraMotion { translate: right * 0.3, forward: 0.0, yaw_deg: 1.0 }),
        "forward" => {
            Some(CameraMotion { translate: brume_fog::glam::Vec3::ZERO, forward: 0.3, yaw_deg: 0.0 })
        }
        _ => None,
    }
}

/// `scene` moving along path `name` for `frames` frames, starting where frame
/// `frames - 1` is the scene's own view.
pub fn along(scene: &Scene, name: &str, frames: u32) -> Option<Scene> {
    let camera = camera_motion(scene, name)?;
    let mut s = scene.clone();
    s.fog = Motion::ending_at(&scene.fog, camera, frames.saturating_sub(1));
    s.motion = Motion { camera, lights: scene.motion.lights.clone() };
    Some(s)
}
