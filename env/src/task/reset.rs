//! Seeded reset distributions of the tasks: robot start, object (on its support or in the
//! hand), obstacles between the start and the goal, and the goal's placement.

use m4d_controllers::panda;
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;

use crate::config::EnvConfig;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::{Physics, Pose};
use crate::reset::{jitter, place_robot, yaw_quat};

use super::{Placement, TaskId};

/// Physics steps to let the scene settle after placing everything (0.2 s).
const SETTLE_STEPS: usize = 100;

/// Nominal placements of one task.
struct Layout {
    /// Robot start (x, y, yaw).
    robot: [f64; 3],
    /// Object on its support (x, y, surface height, yaw); None when it starts in the hand.
    object: Option<[f64; 4]>,
    /// The goal's mocap body, its nominal position and the shift of the shifted placement.
    goal: Option<(&'static str, [f64; 3], [f64; 2])>,
    /// Centres of the obstacle slots (x, y) and the jitter of each.
    obstacles: &'static [[f64; 2]],
    obstacle_jitter: f64,
}

fn layout(task: TaskId) -> Layout {
    use std::f64::consts::FRAC_PI_2;
    match task {
        TaskId::WbcTwoTable => Layout {
            robot: [0.0, 0.0, 0.0],
            object: Some([2.78, 0.0, 0.75, FRAC_PI_2]),
            goal: Some(("container", [0.5, 2.85, 0.75], [0.3, 0.0])),
            obstacles: &[],
            obstacle_jitter: 0.0,
        },
        TaskId::ReachEasy => Layout {
            robot: [0.0, 0.0, FRAC_PI_2],
            object: None,
            goal: Some(("container", [0.5, 2.85, 0.75], [0.3, 0.0])),
            obstacles: &[[-0.2, 1.4], [1.2, 1.3]],
            obstacle_jitter: 0.15,
        },
        TaskId::PickPlaceEasy => Layout {
            robot: [0.0, 0.0, 0.0],
            object: Some([2.78, -0.2, 0.75, FRAC_PI_2]),
            goal: Some(("container", [2.8, 0.3, 0.75], [0.25, 0.0])),
            obstacles: &[[1.0, -0.6], [1.1, 0.65]],
            obstacle_jitter: 0.15,
        },
        TaskId::ReachKitchen => Layout {
            robot: [2.0, 0.6, FRAC_PI_2],
            object: None,
            goal: Some(("pot", [0.45, 2.85, 0.92], [0.3, 0.0])),
            obstacles: &[[1.2, 1.3]],
            obstacle_jitter: 0.15,
        },
        TaskId::PickPlaceKitchen => Layout {
            robot: [0.6, 0.5, 0.0],
            object: Some([2.72, 0.2, 0.75, FRAC_PI_2]),
            goal: Some(("target_mark", [1.3, 2.8, 0.9], [0.3, 0.0])),
            obstacles: &[[2.2, 1.3]],
            obstacle_jitter: 0.15,
        },
        TaskId::OpenDoorKitchen => Layout {
            robot: [1.5, 0.9, FRAC_PI_2],
            object: None,
            goal: None,
            obstacles: &[[3.0, 1.6]],
            obstacle_jitter: 0.15,
        },
    }
}

/// Puts the task's start state, drawn from `rng`, into `physics`.
pub fn reset(
    task: TaskId,
    physics: &mut Physics,
    config: &EnvConfig,
    placement: Placement,
    rng: &mut ChaCha8Rng,
) -> Result<()> {
    let noise = &config.reset_noise;
    let layout = layout(task);
    place_robot(physics, layout.robot, noise, rng);
    if let Some((body, nominal, shift)) = layout.goal {
        let id = physics.id_of("body", MjtObjBase::mjOBJ_BODY, body)?;
        let [sx, sy] = if placement == Placement::Shifted { shift } else { [0.0, 0.0] };
        physics.set_mocap_pose(
            id,
            Pose { pos: [nominal[0] + sx, nominal[1] + sy, nominal[2]], quat: [1.0, 0.0, 0.0, 0.0] },
        );
    }
    // obstacles: each slot in use, jittered; the rest wait off stage
    for index in 0.. {
        let Some(body) = physics.model().name_to_id(MjtObjBase::mjOBJ_BODY, &format!("obstacle_{index}")) else {
            break;
        };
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
        let joint = physics.id_of("free joint", MjtObjBase::mjOBJ_JOINT, object.name())?;
        let body = physics.id_of("body", MjtObjBase::mjOBJ_BODY, object.name())?;
        let in_use = object == config.object;
        let pose = match (in_use, layout.object) {
            (true, Some([ox, oy, surface, oyaw])) => Pose {
                pos: [
                    ox + jitter(rng, noise.object_xy),
                    oy + jitter(rng, noise.object_xy),
                    surface + object.rest_height(),
                ],
                quat: yaw_quat(oyaw + jitter(rng, noise.object_yaw)),
            },
            (true, None) => Pose { pos: [0.0, 0.0, -1.0], quat: [1.0, 0.0, 0.0, 0.0] },
            (false, _) => Pose { pos: object.parking_spot(), quat: [1.0, 0.0, 0.0, 0.0] },
        };
        physics.set_free_body_pose(joint, pose);
        physics.set_body_visible(body, in_use);
    }
    physics.forward();
    if task.starts_holding() {
        put_in_hand(physics, config.object)?;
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
    let joint = physics.id_of("free joint", MjtObjBase::mjOBJ_JOINT, object.name())?;
    physics.set_free_body_pose(joint, Pose::from_isometry(&pose));
    // fingers at the object's width, the servo closing further: the fingers squeeze
    physics.set_gripper_opening(object.grasp_width() / (2.0 * panda::FINGER_TRAVEL));
    let gripper = physics.robot().gripper_act.id;
    physics.data_mut().ctrl_mut()[gripper] = 0.0;
    physics.forward();
    Ok(())
}
