//! What the object tasks judge by: where the object is relative to its goal and the gripper.

use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::predicates::{
    distance, horizontal_distance, object_held, object_in_region, object_position, object_released, object_speed,
};

/// Largest object speed that counts as at rest (m/s).
const REST_SPEED: f64 = 0.05;
/// Horizontal distance of the object from the goal within which the task is placing (m).
const NEAR_GOAL: f64 = 0.35;
/// Distance of the TCP from the object within which the task is grasping (m).
const NEAR_OBJECT: f64 = 0.3;

/// The object's state in an object task.
pub(super) struct ObjectState {
    /// Released at rest inside the goal site: the success predicate.
    pub success: bool,
    /// Both fingers touch it.
    pub held: bool,
    /// Within [`NEAR_GOAL`] of the goal, horizontally.
    pub near_goal: bool,
    /// The TCP within [`NEAR_OBJECT`] of it.
    pub near_object: bool,
    /// Its position (m).
    pub position: [f64; 3],
}

impl ObjectState {
    /// Measures `object` against the goal site `site`.
    pub fn measure(physics: &Physics, object: ObjectKind, site: &str) -> Result<Self> {
        let inside = object_in_region(physics, object, site)?;
        let at_rest = object_speed(physics, object) < REST_SPEED;
        let goal = physics.data().site_xpos()[physics.scene().site(site)?];
        let position = object_position(physics, object);
        Ok(Self {
            success: inside && object_released(physics, object) && at_rest,
            held: object_held(physics, object),
            near_goal: horizontal_distance(position, goal) < NEAR_GOAL,
            near_object: distance(physics.ee_pose().pos, position) < NEAR_OBJECT,
            position,
        })
    }
}
