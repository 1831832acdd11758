//! Pick-and-Place (easy): navigate around obstacles, grasp the object from Table A, place it
//! into the container on the same table.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::object_task::ObjectState;
use super::{OnSupport, ResetLayout, Task, TaskStatus, on};

/// The site the object must end in.
const GOAL_SITE: &str = "container_inside";

/// The rules of `pick-place-easy`.
pub struct PickPlaceEasy;

impl Task for PickPlaceEasy {
    fn scene(&self) -> SceneId {
        SceneId::TwoTable
    }

    fn time_limit(&self) -> f64 {
        90.0
    }

    fn layout(&self) -> ResetLayout {
        ResetLayout {
            robot: [0.0, 0.0, 0.0],
            object: Some(OnSupport { xy: [2.78, -0.2], support: "table_a_surface", yaw: FRAC_PI_2 }),
            goal: Some(("container", on("table_a_surface", [2.8, 0.3]), [0.25, 0.0])),
            obstacles: &[[1.0, -0.6], [1.1, 0.65]],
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
