//! Name-to-index map of the DARKO robot inside a compiled model: the joints, actuators,
//! sites and cameras the environment drives and observes.

use mujoco_rs::prelude::*;

use crate::error::{EnvError, Result};

/// Base joints in the order of the base command: world x slide, world y slide, yaw hinge.
pub const BASE_JOINTS: [&str; 3] = ["base_x", "base_y", "base_yaw"];
/// The seven Panda joints.
pub const ARM_JOINTS: [&str; 7] = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"];
/// The two finger slides (each 0 closed to 0.04 open).
pub const FINGER_JOINTS: [&str; 2] = ["finger_left", "finger_right"];
/// The rear camera's pan joint (the paper's phi_cam).
pub const CAM_PAN_JOINT: &str = "cam_pan";
/// The gripper actuator (a position servo on the mean finger opening).
pub const GRIPPER_ACTUATOR: &str = "gripper";
/// The robot's cameras, in their default observation order.
pub const CAMERAS: [&str; 3] = ["wrist", "front", "rear"];
/// Site at the tool centre point.
pub const EE_SITE: &str = "ee";
/// The lidar origins, each casting a fan in its site's xy plane.
pub const LIDAR_SITES: [&str; 2] = ["lidar_front", "lidar_rear"];
/// The robot's root body; every geom below it belongs to the robot.
pub const BASE_BODY: &str = "base";

/// Indices of a joint in the model's arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointIndex {
    /// Joint id.
    pub id: usize,
    /// Address in `qpos`.
    pub qpos: usize,
    /// Address in `qvel`.
    pub dof: usize,
}

/// Indices of an actuator: its id (address in `ctrl`) and activation address, if stateful.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActuatorIndex {
    /// Actuator id, also its address in `ctrl`.
    pub id: usize,
    /// Address in `act` for integrated-velocity servos.
    pub act: Option<usize>,
}

/// Everything the environment needs to find the robot in a compiled model.
#[derive(Debug, Clone)]
pub struct RobotIndex {
    /// Base slides and yaw hinge.
    pub base: [JointIndex; 3],
    /// Arm joints 1 to 7.
    pub arm: [JointIndex; 7],
    /// Left and right finger slides.
    pub fingers: [JointIndex; 2],
    /// Rear camera pan joint.
    pub cam_pan: JointIndex,
    /// Base velocity actuators (world x, world y, yaw).
    pub base_act: [ActuatorIndex; 3],
    /// Arm integrated-velocity actuators.
    pub arm_act: [ActuatorIndex; 7],
    /// Gripper position actuator.
    pub gripper_act: ActuatorIndex,
    /// Camera pan integrated-velocity actuator.
    pub cam_pan_act: ActuatorIndex,
    /// The TCP site.
    pub ee_site: usize,
    /// Lidar sites.
    pub lidar_sites: [usize; 2],
    /// The robot's root body.
    pub base_body: usize,
    /// Ids of every camera in the model, by name.
    pub cameras: Vec<(String, usize)>,
}

impl RobotIndex {
    /// Looks every robot element up by name; `source_name` names the model in errors.
    pub fn new(model: &MjModel, source_name: &str) -> Result<Self> {
        let lookup = |kind: &'static str, obj: MjtObjBase, name: &str| {
            model.name_to_id(obj, name).ok_or_else(|| EnvError::MissingElement {
                source_name: source_name.to_owned(),
                kind,
                name: name.to_owned(),
            })
        };
        let joint = |name: &str| -> Result<JointIndex> {
            let id = lookup("joint", MjtObjBase::mjOBJ_JOINT, name)?;
            Ok(JointIndex { id, qpos: model.jnt_qposadr()[id] as usize, dof: model.jnt_dofadr()[id] as usize })
        };
        let actuator = |name: &str| -> Result<ActuatorIndex> {
            let id = lookup("actuator", MjtObjBase::mjOBJ_ACTUATOR, name)?;
            let adr = model.actuator_actadr()[id];
            Ok(ActuatorIndex { id, act: (adr >= 0).then_some(adr as usize) })
        };
        let base: Vec<JointIndex> = BASE_JOINTS.iter().map(|n| joint(n)).collect::<Result<_>>()?;
        let arm: Vec<JointIndex> = ARM_JOINTS.iter().map(|n| joint(n)).collect::<Result<_>>()?;
        let arm_act: Vec<ActuatorIndex> = ARM_JOINTS.iter().map(|n| actuator(n)).collect::<Result<_>>()?;
        let base_act: Vec<ActuatorIndex> = BASE_JOINTS.iter().map(|n| actuator(n)).collect::<Result<_>>()?;
        let cameras = (0..model.ffi().ncam as usize)
            .filter_map(|id| model.id_to_name(MjtObjBase::mjOBJ_CAMERA, id).map(|n| (n.to_owned(), id)))
            .collect::<Vec<_>>();
        for name in CAMERAS {
            lookup("camera", MjtObjBase::mjOBJ_CAMERA, name)?;
        }
        Ok(Self {
            base: base.try_into().expect("three base joints"),
            arm: arm.try_into().expect("seven arm joints"),
            fingers: [joint(FINGER_JOINTS[0])?, joint(FINGER_JOINTS[1])?],
            cam_pan: joint(CAM_PAN_JOINT)?,
            base_act: base_act.try_into().expect("three base actuators"),
            arm_act: arm_act.try_into().expect("seven arm actuators"),
            gripper_act: actuator(GRIPPER_ACTUATOR)?,
            cam_pan_act: actuator(CAM_PAN_JOINT)?,
            ee_site: lookup("site", MjtObjBase::mjOBJ_SITE, EE_SITE)?,
            lidar_sites: [
                lookup("site", MjtObjBase::mjOBJ_SITE, LIDAR_SITES[0])?,
                lookup("site", MjtObjBase::mjOBJ_SITE, LIDAR_SITES[1])?,
            ],
            base_body: lookup("body", MjtObjBase::mjOBJ_BODY, BASE_BODY)?,
            cameras,
        })
    }

    /// The `qvel` address of each whole-body coordinate `[x, y, yaw, q1..q7]`.
    pub fn whole_body_dofs(&self) -> [usize; 10] {
        std::array::from_fn(|k| if k < 3 { self.base[k].dof } else { self.arm[k - 3].dof })
    }

    /// The id of a camera, or an error listing the model's cameras.
    pub fn camera(&self, name: &str) -> Result<usize> {
        self.cameras.iter().find(|(n, _)| n == name).map(|(_, id)| *id).ok_or_else(|| EnvError::UnknownName {
            kind: "camera",
            value: name.to_owned(),
            valid: self.cameras.iter().map(|(n, _)| n.clone()).collect(),
        })
    }
}
