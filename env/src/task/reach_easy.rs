//! Reaching (easy): start holding the object, navigate around obstacles, place it into the
//! container on Table B.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::object_task::ObjectState;
use super::{ResetLayout, Task, TaskStatus, on};

/// The site the object must end in.
const GOAL_SITE: &str = "container_inside";

/// The rules of `reach-easy`.
pub struct ReachEasy;

impl Task for ReachEasy {
    fn scene(&self) -> SceneId {
        SceneId::TwoTable
    }

    fn time_limit(&self) -> f64 {
        60.0
    }

    fn layout(&self) -> ResetLayout {
        ResetLayout {
            robot: [0.0, 0.0, FRAC_PI_2],
            object: None,
            goal: Some(("container", on("table_b_surface", [0.5, 2.85]), [0.3, 0.0])),
            obstacles: &[[-0.2, 1.4], [1.2, 1.3]],
            obstacle_jitter: 0.15,
        }
    }

    fn starts_holding(&self) -> bool {
        true
    }

    fn goal_site(&self) -> Option<&'static str> {
        Some(GOAL_SITE)
    }

    fn status(&self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        Ok(ObjectState::measure(physics, object, GOAL_SITE)?.delivery_status(true))
    }
}
