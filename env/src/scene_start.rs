//! Where a scene without a task starts (the robot's nominal pose and the object's place on its
//! support, taken from the tasks set in the scene) and its seeded reset: robot start, arm pose
//! and object pose.

use rand_chacha::ChaCha8Rng;

use crate::assets::SceneId;
use crate::config::EnvConfig;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};
use crate::placing::{OnSupport, object_on_support, place_robot};
use crate::task::TaskId;

/// Where a bare scene starts, before its reset jitters it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneStart {
    /// Robot base start pose (x, y, yaw).
    pub robot_start: [f64; 3],
    /// The object's place on its support.
    pub object: OnSupport,
}

impl SceneStart {
    /// The start of a shipped scene: a bare scene starts as its tasks do, without their
    /// jitter, obstacles and goals.
    pub fn of(scene: SceneId) -> Self {
        let start_of = |task: TaskId| task.rules().start();
        let on_table = "the task starts with the object on a table";
        match scene {
            // robot at the origin facing Table A, object near its robot-side edge (the benchmark's start)
            SceneId::TwoTable => {
                let start = start_of(TaskId::WbcTwoTable);
                SceneStart { robot_start: start.robot, object: start.object.expect(on_table) }
            }
            // robot in the middle of the room facing the counter (the door task's start), object on
            // the dining table (where the kitchen pick-and-place finds it)
            SceneId::Kitchen => SceneStart {
                robot_start: start_of(TaskId::OpenDoorKitchen).robot,
                object: start_of(TaskId::PickPlaceKitchen).object.expect(on_table),
            },
        }
    }
}

/// Puts the robot and the objects at a random start drawn from `rng`, then recomputes poses.
pub fn randomize(physics: &mut Physics, config: &EnvConfig, start: &SceneStart, rng: &mut ChaCha8Rng) -> Result<()> {
    let noise = &config.reset_noise;
    place_robot(physics, start.robot_start, noise, rng);
    for object in ObjectKind::ALL {
        let ids = physics.scene().object(object);
        let pose = if object == config.object {
            object_on_support(physics, &start.object, object, noise, rng)?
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
