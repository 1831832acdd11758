//! Pick-and-Place (kitchen): navigate around obstacles, grasp the object from the dining table,
//! deliver it to the marked place on the counter.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;

use super::delivery::{DeliveryTask, delivery_phases};
use super::mission::{Approach, Delivery, DeliveryGoal, GoalShape, PLUS_X, PLUS_Y, Pickup};
use super::{OnSupport, on};

/// The rules of `pick-place-kitchen`.
pub(super) const PICK_PLACE_KITCHEN: DeliveryTask = DeliveryTask {
    name: "pick-place-kitchen",
    label: "Pick-and-Place (kitchen)",
    in_table_iii: true,
    scene: SceneId::Kitchen,
    time_limit: 90.0,
    robot: [0.6, 0.5, 0.0],
    obstacles: &[[2.2, 1.3]],
    obstacle_jitter: 0.15,
    delivery: Delivery {
        pickup: Some(Pickup {
            object: OnSupport { xy: [2.72, 0.2], support: "table_surface", yaw: FRAC_PI_2 },
            table: "table",
            facing: PLUS_X,
            depth: 0.45,
        }),
        goal: DeliveryGoal {
            body: "target_mark",
            stand: on("counter_surface", [1.3, 2.8]),
            shift: [0.3, 0.0],
            site: "target_zone",
            shape: GoalShape::Mark,
            survey: "counter_surface",
        },
        // the mark may be anywhere along the counter: the base aims at it once it is seen
        approach: Some(Approach { landmark: "counter", facing: PLUS_Y, depth: 0.3, aim_at_goal: true }),
    },
    phases: delivery_phases,
};
