//! Seeded reset distributions of the tasks: robot start, object (on its support or in the
//! hand), obstacles between the start and the goal, and the goal's placement.

use m4d_controllers::panda;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;

use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};
use crate::placing::{OnSupport, ResetNoise, jitter, object_on_support, place_robot, yaw_quat};

use super::{Placement, TaskId};

/// Physics steps to let the scene settle after placing everything (0.2 s).
const SETTLE_STEPS: usize = 100;

/// A goal standing at `xy` on the surface site `support` (goals stand square: yaw 0).
pub(super) const fn on(support: &'static str, xy: [f64; 2]) -> OnSupport {
    OnSupport { xy, support, yaw: 0.0 }
}

/// Nominal placements of one task, which its reset jitters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskStart {
    /// Robot start (x, y, yaw).
    pub robot: [f64; 3],
    /// The object on its support; None when it starts in the hand.
    pub object: Option<OnSupport>,
    /// The goal's mocap body, where it stands (its yaw unused: goals stand square), and the
    /// shift of the shifted placement.
    pub goal: Option<(&'static str, OnSupport, [f64; 2])>,
    /// Centres of the obstacle slots (x, y).
    pub obstacles: &'static [[f64; 2]],
    /// The jitter of each obstacle's position (m).
    pub obstacle_jitter: f64,
}

/// Puts the task's start state, drawn from `rng`, into `physics`.
pub fn reset(
    task: TaskId,
    physics: &mut Physics,
    object_in_use: ObjectKind,
    noise: &ResetNoise,
    placement: Placement,
    rng: &mut ChaCha8Rng,
) -> Result<()> {
    let layout = task.rules().start();
    place_robot(physics, layout.robot, noise, rng);
    if let Some((body, stand, shift)) = layout.goal {
        let nominal = stand.position(physics)?;
        let id = physics.scene().body(body)?;
        let [sx, sy] = if placement == Placement::Shifted { shift } else { [0.0, 0.0] };
        physics.set_mocap_pose(
            id,
            Pose { pos: [nominal[0] + sx, nominal[1] + sy, nominal[2]], quat: [1.0, 0.0, 0.0, 0.0] },
        );
    }
    // obstacles: each slot in use, jittered; the rest wait off stage
    for (index, body) in physics.scene().obstacles.clone().into_iter().enumerate() {
        match layout.obstacles.get(index) {
            Some(&[ox, oy]) => {
                let pos = [ox + jitter(rng, layout.obstacle_jitter), oy + jitter(rng, layout.obstacle_jitter), 0.0];
                physics.set_mocap_pose(body, Pose { pos, quat: yaw_quat(jitter(rng, 0.5)) });
                physics.set_body_visible(body, true);
            }
            None => physics.set_body_visible(body, false),
        }
    }
    for object in ObjectKind::ALL {
        let ids = physics.scene().object(object);
        let in_use = object == object_in_use;
        let pose = match (in_use, layout.object) {
            (true, Some(start)) => object_on_support(physics, &start, object, noise, rng)?,
            (true, None) => Pose { pos: [0.0, 0.0, -1.0], quat: [1.0, 0.0, 0.0, 0.0] },
            (false, _) => Pose { pos: object.parking_spot(), quat: [1.0, 0.0, 0.0, 0.0] },
        };
        physics.set_free_body_pose(ids.joint, pose);
        physics.set_body_visible(ids.body, in_use);
    }
    physics.forward();
    if task.starts_holding() {
        put_in_hand(physics, object_in_use)?;
    }
    physics.step(SETTLE_STEPS);
    physics.forward();
    Ok(())
}

/// Places the object between the open fingers, its grasp point at the tool centre point and
/// its long axis across the fingers, and closes the gripper on it.
fn put_in_hand(physics: &mut Physics, object: ObjectKind) -> Result<()> {
    let tcp = physics.ee_pose().to_isometry();
    // object frame: x across the fingers (tool x), z up (against the tool z, which points down)
    let orientation = tcp.rotation * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    // lift the object a little up the finger pads, as a grasp from a table would
    let lift = tcp.rotation * Vector3::new(0.0, 0.0, -(object.rest_height() - 0.005));
    let grasp_local = Point3::from(Vector3::from(object.grasp_point()));
    let origin = tcp.translation.vector + lift - orientation * grasp_local.coords;
    let pose = Isometry3::from_parts(origin.into(), orientation);
    physics.set_free_body_pose(physics.scene().object(object).joint, Pose::from_isometry(&pose));
    // fingers at the object's width, the servo closing further: the fingers squeeze
    physics.set_gripper_opening(object.grasp_width() / (2.0 * panda::FINGER_TRAVEL));
    let gripper = physics.robot().gripper_act.id;
    physics.data_mut().ctrl_mut()[gripper] = 0.0;
    physics.forward();
    Ok(())
}
