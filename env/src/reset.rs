//! The seeded reset of a scene without a task: robot start, arm pose and object pose.

use rand_chacha::ChaCha8Rng;

use crate::config::EnvConfig;
use crate::error::Result;
use crate::layout::SceneLayout;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};
use crate::placing::{object_on_support, place_robot};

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
