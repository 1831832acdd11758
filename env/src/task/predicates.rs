//! State predicates of the tasks: where the object is, whether the gripper holds it, the door.

use mujoco_rs::prelude::MjtGeomBase;

use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

/// Whether the object's body origin lies inside the goal site (a box or a cylinder).
pub fn object_in_region(physics: &Physics, object: ObjectKind, site: &str) -> Result<bool> {
    let site = physics.scene().site(site)?;
    let p = physics.data().xpos()[physics.scene().object(object).body];
    let c = physics.data().site_xpos()[site];
    let m = physics.data().site_xmat()[site];
    // the object's position in the site frame
    let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let local: [f64; 3] = std::array::from_fn(|k| m[k] * d[0] + m[3 + k] * d[1] + m[6 + k] * d[2]);
    let size = physics.model().site_size()[site];
    Ok(match physics.model().site_type()[site] {
        MjtGeomBase::mjGEOM_CYLINDER => local[0].hypot(local[1]) <= size[0] && local[2].abs() <= size[1],
        _ => (0..3).all(|k| local[k].abs() <= size[k]),
    })
}

/// Object geoms in contact with each finger pad: (left, right).
fn finger_contacts(physics: &Physics, object: ObjectKind) -> (bool, bool) {
    let body = physics.scene().object(object).body;
    let [left, right] = physics.scene().finger_pads;
    let of_object = |g: usize| physics.model().geom_bodyid()[g] as usize == body;
    let (mut l, mut r) = (false, false);
    for (g1, g2) in physics.contact_geoms() {
        for (finger, other) in [(g1, g2), (g2, g1)] {
            if of_object(other) {
                l |= finger == left;
                r |= finger == right;
            }
        }
    }
    (l, r)
}

/// Whether both fingers touch the object.
pub fn object_held(physics: &Physics, object: ObjectKind) -> bool {
    let (l, r) = finger_contacts(physics, object);
    l && r
}

/// Whether no finger touches the object.
pub fn object_released(physics: &Physics, object: ObjectKind) -> bool {
    let (l, r) = finger_contacts(physics, object);
    !l && !r
}

/// Linear speed of the object (m/s).
pub fn object_speed(physics: &Physics, object: ObjectKind) -> f64 {
    let adr = physics.scene().object(object).dof_adr;
    let v = &physics.data().qvel()[adr..adr + 3];
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The object's position (m).
pub fn object_position(physics: &Physics, object: ObjectKind) -> [f64; 3] {
    physics.free_body_pose(physics.scene().object(object).joint).pos
}

/// How far the microwave door is open (rad, 0 closed).
pub fn door_angle(physics: &Physics) -> Result<f64> {
    Ok(-physics.data().qpos()[physics.scene().door()?.qpos_adr])
}

/// Euclidean distance (m).
pub(crate) fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance in the horizontal plane (m).
pub(crate) fn horizontal_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
