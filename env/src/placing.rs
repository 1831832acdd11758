//! Placing the robot and the objects at a seeded reset: the ranges of its randomisation,
//! where something stands on a support, and the jittered draws (the scene's reset in `reset`
//! and the tasks' in `task` share them).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use m4d_controllers::panda;

use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};

/// Ranges of the seeded reset randomisation (uniform, symmetric about the nominal pose).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResetNoise {
    /// Base start position, each axis (m). Default 0.1.
    pub base_xy: f64,
    /// Base start yaw (rad). Default 0.1.
    pub base_yaw: f64,
    /// Arm joints around the ready pose (rad). Default 0.05.
    pub arm: f64,
    /// Object position on its support, each axis (m). Default 0.04.
    pub object_xy: f64,
    /// Object yaw (rad). Default 0.3.
    pub object_yaw: f64,
}

impl Default for ResetNoise {
    fn default() -> Self {
        Self { base_xy: 0.1, base_yaw: 0.1, arm: 0.05, object_xy: 0.04, object_yaw: 0.3 }
    }
}

/// Where something stands on a support: (x, y) on the table top (a `<name>_surface` site of
/// the MJCF, whose height the reset reads) and its yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnSupport {
    /// Position in the plane (m).
    pub xy: [f64; 2],
    /// The support's surface site.
    pub support: &'static str,
    /// Yaw (rad).
    pub yaw: f64,
}

impl OnSupport {
    /// The position on the support's top in `physics` (m).
    pub fn position(&self, physics: &Physics) -> Result<[f64; 3]> {
        Ok([self.xy[0], self.xy[1], physics.scene().surface(self.support)?.height])
    }
}

/// A uniform draw in [-range, range] (no draw for a zero range).
pub(crate) fn jitter(rng: &mut ChaCha8Rng, range: f64) -> f64 {
    if range > 0.0 { rng.random_range(-range..=range) } else { 0.0 }
}

/// Unit quaternion (w, x, y, z) of a rotation by `yaw` about the world z axis.
pub fn yaw_quat(yaw: f64) -> [f64; 4] {
    let (s, c) = (yaw / 2.0).sin_cos();
    [c, 0.0, 0.0, s]
}

/// Resets the simulation and puts the robot near `start` (x, y, yaw) in the ready pose, both
/// jittered by `noise`, with the gripper open and the camera facing forward.
pub(crate) fn place_robot(physics: &mut Physics, start: [f64; 3], noise: &ResetNoise, rng: &mut ChaCha8Rng) {
    physics.reset();
    let [x, y, yaw] = start;
    physics.set_base_pose([
        x + jitter(rng, noise.base_xy),
        y + jitter(rng, noise.base_xy),
        yaw + jitter(rng, noise.base_yaw),
    ]);
    let arm: [f64; 7] =
        std::array::from_fn(|i| (panda::READY[i] + jitter(rng, noise.arm)).clamp(panda::Q_MIN[i], panda::Q_MAX[i]));
    physics.set_arm_qpos(arm);
    physics.set_gripper_opening(1.0);
    physics.set_cam_angle(0.0);
}

/// The pose of `object` resting at `start`, jittered by `noise`.
pub(crate) fn object_on_support(
    physics: &Physics,
    start: &OnSupport,
    object: ObjectKind,
    noise: &ResetNoise,
    rng: &mut ChaCha8Rng,
) -> Result<Pose> {
    let [x, y, surface] = start.position(physics)?;
    Ok(Pose {
        pos: [x + jitter(rng, noise.object_xy), y + jitter(rng, noise.object_xy), surface + object.rest_height()],
        quat: yaw_quat(start.yaw + jitter(rng, noise.object_yaw)),
    })
}
