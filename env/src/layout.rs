//! Where things stand in a bare scene (no task): the robot's nominal start and the object's
//! place on its support, taken from the tasks set in the scene.

use crate::assets::SceneId;
use crate::task::TaskId;

/// Nominal placements of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneLayout {
    /// Robot base start pose (x, y, yaw).
    pub robot_start: [f64; 3],
    /// Object start position on its support (x, y) and the support's surface height.
    pub object_start: [f64; 3],
    /// Nominal object yaw (rad).
    pub object_yaw: f64,
}

impl SceneLayout {
    /// The layout of a shipped scene: a bare scene starts as its tasks do, without their
    /// jitter, obstacles and goals.
    pub fn of(scene: SceneId) -> Self {
        let layout = |task: TaskId| task.rules().layout();
        let (robot_start, [x, y, surface, object_yaw]) = match scene {
            // robot at the origin facing Table A, object near its robot-side edge (the benchmark's start)
            SceneId::TwoTable => {
                let start = layout(TaskId::WbcTwoTable);
                (start.robot, start.object.expect("the benchmark starts with the object on Table A"))
            }
            // robot in the middle of the room facing the counter (the door task's start), object on
            // the dining table (where the kitchen pick-and-place finds it)
            SceneId::Kitchen => (
                layout(TaskId::OpenDoorKitchen).robot,
                layout(TaskId::PickPlaceKitchen)
                    .object
                    .expect("the kitchen pick-and-place starts with the object on the table"),
            ),
        };
        SceneLayout { robot_start, object_start: [x, y, surface], object_yaw }
    }
}
