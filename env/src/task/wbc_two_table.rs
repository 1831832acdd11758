//! The four-phase controller benchmark (Sec. IV-B): carry the object from Table A into the
//! container on Table B.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::object_task::ObjectState;
use super::predicates::horizontal_distance;
use super::{OnSupport, Phase, ResetLayout, Task, TaskStatus, on};

/// The site the object must end in.
const GOAL_SITE: &str = "container_inside";
/// Horizontal distance of the held object from Table A's centre within which the benchmark is
/// still at the desk (m).
const AT_TABLE_A: f64 = 0.7;

/// The rules of `wbc-two-table`.
pub struct WbcTwoTable;

impl Task for WbcTwoTable {
    fn scene(&self) -> SceneId {
        SceneId::TwoTable
    }

    fn time_limit(&self) -> f64 {
        180.0
    }

    fn layout(&self) -> ResetLayout {
        ResetLayout {
            robot: [0.0, 0.0, 0.0],
            object: Some(OnSupport { xy: [2.78, 0.0], support: "table_a_surface", yaw: FRAC_PI_2 }),
            goal: Some(("container", on("table_b_surface", [0.5, 2.85]), [0.3, 0.0])),
            obstacles: &[],
            obstacle_jitter: 0.0,
        }
    }

    fn goal_site(&self) -> Option<&'static str> {
        Some(GOAL_SITE)
    }

    fn status(&self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        let state = ObjectState::measure(physics, object, GOAL_SITE)?;
        let table_a = physics.data().xpos()[physics.scene().body("table_a")?];
        let phase = match (state.held, state.near_goal) {
            (_, true) => Phase::DeskB,
            (true, false) if horizontal_distance(state.position, table_a) < AT_TABLE_A => Phase::DeskA,
            (true, false) => Phase::NavB,
            (false, false) if state.near_object => Phase::DeskA,
            (false, false) => Phase::NavA,
        };
        Ok(TaskStatus { success: state.success, phase })
    }
}
