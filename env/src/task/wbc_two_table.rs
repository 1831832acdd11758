//! The four-phase controller benchmark (Sec. IV-B): carry the object from Table A into the
//! container on Table B.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;
use crate::error::Result;
use crate::physics::Physics;

use super::delivery::{DeliveryTask, TABLE_B_APPROACH, TABLE_B_CONTAINER};
use super::mission::{Delivery, PLUS_X, Pickup};
use super::object_task::ObjectState;
use super::predicates::horizontal_distance;
use super::{OnSupport, Phase};

/// Horizontal distance of the held object from Table A's centre within which the benchmark is
/// still at the desk (m).
const AT_TABLE_A: f64 = 0.7;

/// The rules of `wbc-two-table`.
pub(super) const WBC_TWO_TABLE: DeliveryTask = DeliveryTask {
    name: "wbc-two-table",
    label: "WBC benchmark (two tables)",
    in_table_iii: false,
    scene: SceneId::TwoTable,
    time_limit: 180.0,
    robot: [0.0, 0.0, 0.0],
    obstacles: &[],
    obstacle_jitter: 0.0,
    delivery: Delivery {
        pickup: Some(Pickup {
            object: OnSupport { xy: [2.78, 0.0], support: "table_a_surface", yaw: FRAC_PI_2 },
            table: "table_a",
            facing: PLUS_X,
            depth: 0.4,
        }),
        goal: TABLE_B_CONTAINER,
        approach: Some(TABLE_B_APPROACH),
    },
    phases: benchmark_phases,
};

/// The benchmark's four phases: to Table A, at Table A, to Table B, at Table B.
fn benchmark_phases(state: &ObjectState, physics: &Physics, _delivery: &Delivery) -> Result<Phase> {
    let table_a = physics.data().xpos()[physics.scene().body("table_a")?];
    Ok(match (state.held, state.near_goal) {
        (_, true) => Phase::DeskB,
        (true, false) if horizontal_distance(state.position, table_a) < AT_TABLE_A => Phase::DeskA,
        (true, false) => Phase::NavB,
        (false, false) if state.near_object => Phase::DeskA,
        (false, false) => Phase::NavA,
    })
}
