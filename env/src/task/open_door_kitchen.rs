//! Open Door (kitchen): navigate to the microwave and open its door past 60 degrees.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::predicates::{distance, door_angle};
use super::mission::{DoorOpening, Mission};
use super::{DOOR_OPEN_ANGLE, Phase, TaskStart, Task, TaskStatus};

/// Distance of the TCP from the handle within which the task is grasping (m).
const NEAR_HANDLE: f64 = 0.25;
/// Door angle from which the task is opening (rad; 10 degrees).
const DOOR_MOVED: f64 = 0.17;

/// The rules of `open-door-kitchen`.
pub(super) struct OpenDoorKitchen;

impl Task for OpenDoorKitchen {
    fn name(&self) -> &'static str {
        "open-door-kitchen"
    }

    fn label(&self) -> &'static str {
        "Open Door (kitchen)"
    }

    fn in_table_iii(&self) -> bool {
        true
    }

    fn mission(&self) -> Mission<'_> {
        Mission::OpenDoor(DoorOpening { appliance: "microwave" })
    }

    fn scene(&self) -> SceneId {
        SceneId::Kitchen
    }

    fn time_limit(&self) -> f64 {
        60.0
    }

    fn start(&self) -> TaskStart {
        TaskStart {
            robot: [1.5, 0.9, FRAC_PI_2],
            object: None,
            goal: None,
            obstacles: &[[3.0, 1.6]],
            obstacle_jitter: 0.15,
        }
    }

    fn goal_site(&self) -> Option<&'static str> {
        None
    }

    fn touchable(&self) -> &'static [&'static str] {
        &["handle", "door_panel"]
    }

    fn status(&self, physics: &Physics, _object: ObjectKind) -> Result<TaskStatus> {
        let angle = door_angle(physics)?;
        let handle = physics.data().site_xpos()[physics.scene().door()?.handle_site];
        let phase = if angle >= DOOR_MOVED {
            Phase::Open
        } else if distance(physics.ee_pose().pos, handle) < NEAR_HANDLE {
            Phase::Grasp
        } else {
            Phase::Navigate
        };
        Ok(TaskStatus { success: angle >= DOOR_OPEN_ANGLE, phase })
    }
}
