//! Reaching (easy): start holding the object, navigate around obstacles, place it into the
//! container on Table B.

use std::f64::consts::FRAC_PI_2;

use crate::assets::SceneId;

use super::delivery::{DeliveryTask, TABLE_B_APPROACH, TABLE_B_CONTAINER, delivery_phases};
use super::mission::Delivery;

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
        goal: TABLE_B_CONTAINER,
        approach: Some(TABLE_B_APPROACH),
    },
    phases: delivery_phases,
};
