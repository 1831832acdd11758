//! Pick-and-Place (kitchen): navigate around obstacles, grasp the object from the dining table,
//! deliver it to the marked place on the counter.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::object_task::ObjectState;
use super::{OnSupport, ResetLayout, Task, TaskStatus, on};

/// The site the object must end in.
const GOAL_SITE: &str = "target_zone";

/// The rules of `pick-place-kitchen`.
pub struct PickPlaceKitchen;

impl Task for PickPlaceKitchen {
    fn scene(&self) -> SceneId {
        SceneId::Kitchen
    }

    fn time_limit(&self) -> f64 {
        90.0
    }

    fn layout(&self) -> ResetLayout {
        ResetLayout {
            robot: [0.6, 0.5, 0.0],
            object: Some(OnSupport { xy: [2.72, 0.2], support: "table_surface", yaw: FRAC_PI_2 }),
            goal: Some(("target_mark", on("counter_surface", [1.3, 2.8]), [0.3, 0.0])),
            obstacles: &[[2.2, 1.3]],
            obstacle_jitter: 0.15,
        }
    }

    fn goal_site(&self) -> Option<&'static str> {
        Some(GOAL_SITE)
    }

    fn status(&self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        Ok(ObjectState::measure(physics, object, GOAL_SITE)?.delivery_status(false))
    }
}
