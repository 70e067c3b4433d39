//! Motion along frames: the file's camera and lights are frame 0; each frame after it
//! moves the camera and lights by their per-frame keys (docs/scene-format.md, "Motion").
//! `brume render --frames N` renders along it, `brume reference --frame K` takes frame K.
use brume_data::{FogScene, LightKind};
use glam::{Quat, Vec3};

/// The camera's motion per frame. Default: still.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraMotion {
    /// World-space translation per frame, metres. Default zero.
    pub translate: Vec3,
    /// Metres per frame along the current view direction (a dolly). Default 0.
    pub forward: f32,
    /// Turn per frame about the camera's up hint, degrees (positive: to the left). Default 0.
    pub yaw_deg: f32,
}

/// A local light's motion per frame. Default: still, always on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightMotion {
    /// World-space translation per frame, metres. Default zero.
    pub translate: Vec3,
    /// Carried by the camera (a flashlight): the light keeps its frame-0 place and
    /// direction relative to the camera. Default false.
    pub follow_camera: bool,
    /// From this frame on the light is off (intensity 0). Default `None`: never.
    pub off_from_frame: Option<u32>,
}

/// Everything that moves, per frame. `lights[i]` belongs to the scene's light `i` (lights
/// from glTF files, after the file's own, stay still).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    /// The camera's.
    pub camera: CameraMotion,
    /// The file's `[[light]]`s', in order.
    pub lights: Vec<LightMotion>,
}

impl Motion {
    /// Nothing moves or changes.
    pub fn is_still(&self) -> bool {
        self.camera == CameraMotion::default() && self.lights.iter().all(|l| *l == LightMotion::default())
    }

    /// `fog` with its camera moved back along `camera` so that frame `last` of that motion
    /// is `fog`'s own camera again (a path that ends on the view the file sets up).
    pub fn ending_at(fog: &FogScene, camera: CameraMotion, last: u32) -> FogScene {
        let mut start = fog.clone();
        let c = &fog.camera;
        let up = c.up.normalize_or_zero();
        let turn = |j: f32| Quat::from_axis_angle(up, (camera.yaw_deg * j).to_radians());
        let look = turn(-(last as f32)) * (c.look_at - c.position);
        let mut position = c.position - camera.translate * last as f32;
        for j in 0..last {
            position -= turn(j as f32) * look.normalize_or_zero() * camera.forward;
        }
        start.camera.position = position;
        start.camera.look_at = position + look;
        start
    }

    /// The scene's fog at frame `k` (frame 0 is `fog0`, the file's own).
    pub fn fog_at(&self, fog0: &FogScene, k: u32) -> FogScene {
        let mut fog = fog0.clone();
        if k == 0 {
            return fog;
        }
        let c0 = &fog0.camera;
        let m = &self.camera;
        let up = c0.up.normalize_or_zero();
        let turn = |j: u32| Quat::from_axis_angle(up, (m.yaw_deg * j as f32).to_radians());
        let look0 = c0.look_at - c0.position;
        let mut position = c0.position + m.translate * k as f32;
        for j in 0..k {
            position += turn(j) * look0.normalize_or_zero() * m.forward;
        }
        let rotation = turn(k);
        fog.camera.position = position;
        fog.camera.look_at = position + rotation * look0;
        for (light, motion) in fog.lights.iter_mut().zip(&self.lights) {
            if motion.follow_camera {
                light.position = position + rotation * (light.position - c0.position);
                if let LightKind::Spot { direction, .. } = &mut light.kind {
                    *direction = rotation * *direction;
                }
            }
            light.position += motion.translate * k as f32;
            if motion.off_from_frame.is_some_and(|off| k >= off) {
                light.intensity = Vec3::ZERO;
            }
        }
        fog
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dolly_with_a_turn_moves_along_the_turned_view_and_carries_the_flashlight() {
        let mut fog = FogScene::default();
        fog.camera.position = Vec3::ZERO;
        fog.camera.look_at = Vec3::NEG_Z;
        fog.lights.push(brume_data::LocalLight {
            position: Vec3::new(0.5, 0.0, 0.0),
            kind: LightKind::Spot { direction: Vec3::NEG_Z, inner_angle_deg: 10.0, outer_angle_deg: 20.0 },
            ..Default::default()
        });
        let motion = Motion {
            camera: CameraMotion { forward: 1.0, yaw_deg: 90.0, ..Default::default() },
            lights: vec![LightMotion { follow_camera: true, off_from_frame: Some(3), ..Default::default() }],
        };
        assert_eq!(motion.fog_at(&fog, 0), fog);
        let f2 = motion.fog_at(&fog, 2);
        // Frame 0 steps 1 m along -z, frame 1 along -x (turned 90° left).
        assert!(
            (f2.camera.position - Vec3::new(-1.0, 0.0, -1.0)).length() < 1e-5,
            "{:?}",
            f2.camera.position
        );
        // Looking along +z after two quarter turns; the light kept its place to the right.
        assert!((f2.camera.look_at - f2.camera.position - Vec3::Z).length() < 1e-5);
        assert!((f2.lights[0].position - (f2.camera.position + Vec3::new(-0.5, 0.0, 0.0))).length() < 1e-5);
        let LightKind::Spot { direction, .. } = f2.lights[0].kind else { panic!() };
        assert!((direction - Vec3::Z).length() < 1e-5);
        assert!(f2.lights[0].intensity.length() > 0.0);
        assert_eq!(motion.fog_at(&fog, 3).lights[0].intensity, Vec3::ZERO);
    }

    #[test]
    fn a_path_ending_on_the_file_camera_ends_there() {
        let mut fog = FogScene::default();
        fog.camera.position = Vec3::new(1.0, 2.0, 3.0);
        fog.camera.look_at = Vec3::new(-4.0, 2.5, -20.0);
        let camera = CameraMotion { translate: Vec3::new(0.3, 0.0, 0.0), forward: 0.2, yaw_deg: 1.0 };
        let start = Motion::ending_at(&fog, camera, 15);
        let end = Motion { camera, lights: Vec::new() }.fog_at(&start, 15);
        assert!((end.camera.position - fog.camera.position).length() < 1e-4, "{:?}", end.camera.position);
        assert!((end.camera.look_at - fog.camera.look_at).length() < 1e-3, "{:?}", end.camera.look_at);
        assert!((start.camera.position - fog.camera.position).length() > 4.0);
    }
}
