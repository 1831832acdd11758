//! Where things stand in a bare scene (no task): the robot's nominal start and the object's
//! place on its support, taken from the tasks set in the scene.

use crate::assets::SceneId;
use crate::placing::OnSupport;
use crate::task::TaskId;

/// Nominal placements of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneLayout {
    /// Robot base start pose (x, y, yaw).
    pub robot_start: [f64; 3],
    /// The object's place on its support.
    pub object: OnSupport,
}

impl SceneLayout {
    /// The layout of a shipped scene: a bare scene starts as its tasks do, without their
    /// jitter, obstacles and goals.
    pub fn of(scene: SceneId) -> Self {
        let layout = |task: TaskId| task.rules().layout();
        let on_table = "the task starts with the object on a table";
        match scene {
            // robot at the origin facing Table A, object near its robot-side edge (the benchmark's start)
            SceneId::TwoTable => {
                let start = layout(TaskId::WbcTwoTable);
                SceneLayout { robot_start: start.robot, object: start.object.expect(on_table) }
            }
            // robot in the middle of the room facing the counter (the door task's start), object on
            // the dining table (where the kitchen pick-and-place finds it)
            SceneId::Kitchen => SceneLayout {
                robot_start: layout(TaskId::OpenDoorKitchen).robot,
                object: layout(TaskId::PickPlaceKitchen).object.expect(on_table),
            },
        }
    }
}
