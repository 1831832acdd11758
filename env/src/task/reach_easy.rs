//! Reaching (easy): start holding the object, navigate around obstacles, place it into the
//! container on Table B.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;

use super::delivery::{DeliveryTask, delivery_phases};
use super::mission::{Approach, Delivery, DeliveryGoal, GoalShape, PLUS_Y};
use super::on;

/// The rules of `reach-easy`.
pub(super) const REACH_EASY: DeliveryTask = DeliveryTask {
    name: "reach-easy",
    label: "Reaching (easy)",
    in_table_iii: true,
    scene: SceneId::TwoTable,
    time_limit: 60.0,
    robot: [0.0, 0.0, FRAC_PI_2],
    obstacles: &[[-0.2, 1.4], [1.2, 1.3]],
    obstacle_jitter: 0.15,
    delivery: Delivery {
        pickup: None,
        goal: DeliveryGoal {
            body: "container",
            stand: on("table_b_surface", [0.5, 2.85]),
            shift: [0.3, 0.0],
            site: "container_inside",
            shape: GoalShape::Vessel,
            survey: "table_b_surface",
        },
        approach: Some(Approach { landmark: "table_b", facing: PLUS_Y, depth: 0.4, aim_at_goal: false }),
    },
    phases: delivery_phases,
};
