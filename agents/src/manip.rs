//! Manipulation geometry the expert, the planner and the controller benchmark share: top-down
//! grasp orientations, the handle grasp and the door's target angle.

use m4d_env::task::DOOR_OPEN_ANGLE;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Height of the pre-grasp and pre-place poses above the grasp and place points (m).
pub const APPROACH_HEIGHT: f64 = 0.12;
/// Height above the supports to lift to, carry at and retreat to (m): high enough that a
/// controller's tracking error while driving does not bring the object down to a table edge.
pub const CARRY_HEIGHT: f64 = 0.3;
/// Clearance of the fingertips (the TCP) above the support when grasping (m): the object's
/// axis then sits up the finger pads, where the grasp holds.
pub const FINGERTIP_CLEARANCE: f64 = 0.01;
/// Height of the object's lowest point above the support when it is released (m).
pub const RELEASE_CLEARANCE: f64 = 0.025;
/// Thickness of the container's and the pot's floor above their origin (m; the MJCF's
/// `container_floor` and `pot_floor`).
pub const GOAL_FLOOR: f64 = 0.01;

/// How far past the handle's axis the TCP (the fingertips) goes, so that the handle sits up
/// the finger pads rather than at their tips (m).
pub const HANDLE_DEPTH: f64 = 0.022;
/// Door angle the agents pull to: past the success angle (rad).
pub const DOOR_TARGET: f64 = DOOR_OPEN_ANGLE + 0.2;

/// Tool orientation for a top-down grasp across a horizontal axis `along`, the one of the two
/// symmetric choices closest to `current`.
pub fn top_down_across(along: Vector3<f64>, current: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let along = Vector3::new(along.x, along.y, 0.0).normalize();
    let z = -Vector3::z();
    closest_of(
        [1.0, -1.0].map(|sign| {
            let y = Vector3::new(-along.y, along.x, 0.0) * sign;
            frame(y.cross(&z), y, z)
        }),
        current,
    )
}

fn frame(x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

/// The tool orientation, in the frame of a door turned by `door` (world), that grasps its
/// upright handle: the tool points into the door (door y), its fingers close along the door
/// (door x); of the two such orientations, the one closest to `current` (world).
pub fn handle_grasp_rotation(door: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let (x, y) = (Vector3::x(), Vector3::y());
    closest_of([1.0, -1.0].map(|s| frame((x * s).cross(&y), x * s, y)), &(door.inverse() * current))
}

fn closest_of(candidates: [UnitQuaternion<f64>; 2], current: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let [a, b] = candidates;
    if a.angle_to(current) <= b.angle_to(current) { a } else { b }
}
