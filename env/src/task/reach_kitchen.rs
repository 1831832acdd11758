//! Reaching (kitchen): start holding the object, navigate around obstacles, place it into the
//! pot on the stove.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;

use super::delivery::{DeliveryTask, delivery_phases};
use super::mission::{Approach, Delivery, DeliveryGoal, GoalShape, PLUS_Y};
use super::on;

/// The rules of `reach-kitchen`.
pub(super) const REACH_KITCHEN: DeliveryTask = DeliveryTask {
    name: "reach-kitchen",
    label: "Reaching (kitchen)",
    in_table_iii: true,
    scene: SceneId::Kitchen,
    time_limit: 60.0,
    robot: [2.0, 0.6, FRAC_PI_2],
    obstacles: &[[1.2, 1.3]],
    obstacle_jitter: 0.15,
    delivery: Delivery {
        pickup: None,
        goal: DeliveryGoal {
            body: "pot",
            stand: on("stove_surface", [0.45, 2.85]),
            shift: [0.3, 0.0],
            site: "pot_inside",
            shape: GoalShape::Vessel,
            // the pot stands on the stove, which stands on the counter: survey from the counter
            survey: "counter_surface",
        },
        approach: Some(Approach { landmark: "stove", facing: PLUS_Y, depth: 0.25, aim_at_goal: false }),
    },
    phases: delivery_phases,
};
