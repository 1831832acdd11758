//! Pick-and-Place (easy): navigate around obstacles, grasp the object from Table A, place it
//! into the container on the same table.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;

use super::delivery::{DeliveryTask, delivery_phases};
use super::mission::{Delivery, DeliveryGoal, GoalShape, PLUS_X, Pickup};
use super::{OnSupport, on};

/// The rules of `pick-place-easy`.
pub(super) const PICK_PLACE_EASY: DeliveryTask = DeliveryTask {
    name: "pick-place-easy",
    label: "Pick-and-Place (easy)",
    in_table_iii: true,
    scene: SceneId::TwoTable,
    time_limit: 90.0,
    robot: [0.0, 0.0, 0.0],
    obstacles: &[[1.0, -0.6], [1.1, 0.65]],
    obstacle_jitter: 0.15,
    delivery: Delivery {
        pickup: Some(Pickup {
            object: OnSupport { xy: [2.78, -0.2], support: "table_a_surface", yaw: FRAC_PI_2 },
            table: "table_a",
            facing: PLUS_X,
            depth: 0.4,
        }),
        goal: DeliveryGoal {
            body: "container",
            stand: on("table_a_surface", [2.8, 0.3]),
            shift: [0.25, 0.0],
            site: "container_inside",
            shape: GoalShape::Vessel,
            survey: "table_a_surface",
        },
        // the container stands on the table the object is picked from
        approach: None,
    },
    phases: delivery_phases,
};
