//! Seeded reset randomisation: robot start, arm pose and object pose.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use m4d_controllers::panda;

use crate::config::{EnvConfig, ResetNoise};
use crate::error::Result;
use crate::layout::SceneLayout;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};
use crate::task::OnSupport;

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

/// Puts the robot and the objects at a random start drawn from `rng`, then recomputes poses.
pub fn randomize(physics: &mut Physics, config: &EnvConfig, layout: &SceneLayout, rng: &mut ChaCha8Rng) -> Result<()> {
    let noise = &config.reset_noise;
    place_robot(physics, layout.robot_start, noise, rng);
    for object in ObjectKind::ALL {
        let ids = physics.scene().object(object);
        let pose = if object == config.object {
            object_on_support(physics, &layout.object, object, noise, rng)?
        } else {
            Pose { pos: object.parking_spot(), quat: [1.0, 0.0, 0.0, 0.0] }
        };
        physics.set_free_body_pose(ids.joint, pose);
        physics.set_body_visible(ids.body, object == config.object);
    }
    // Obstacles wait off stage unless a task places them.
    for body in physics.scene().obstacles.clone() {
        physics.set_body_visible(body, false);
    }
    physics.forward();
    Ok(())
}
