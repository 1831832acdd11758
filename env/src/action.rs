//! Actions: what an agent sends to `Env::step`, validated before anything changes.
//!
//! Every action has a flat form (a vector of numbers) with named fields, which is how the
//! command line, datasets and Python see it; finiteness checks and clipping work on that form.

use m4d_controllers::{darko, panda};

use crate::error::{EnvError, Result, parse_named};
use crate::physics::Pose;

/// How actions are interpreted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// Base twist in the base frame, arm joint velocities, gripper opening and camera pan rate:
    /// the Diffusion Policy baseline's action space.
    #[default]
    JointVelocity,
    /// A world-frame TCP goal pose, gripper opening and camera pan angle, executed by the
    /// whole-body controller: the paper's hybrid action space.
    EeGoal,
    /// A world-frame TCP twist, gripper opening and camera pan rate, executed by the whole-body
    /// controller: teleoperation.
    EeTwist,
}

/// A field of a flat action: name, length, lower and upper bound per value.
struct Field {
    name: &'static str,
    len: usize,
}

const JOINT_VELOCITY_FIELDS: [Field; 4] = [
    Field { name: "base", len: 3 },
    Field { name: "arm", len: 7 },
    Field { name: "gripper", len: 1 },
    Field { name: "cam_pan", len: 1 },
];
const EE_GOAL_FIELDS: [Field; 4] = [
    Field { name: "position", len: 3 },
    Field { name: "quaternion", len: 4 },
    Field { name: "gripper", len: 1 },
    Field { name: "cam_pan", len: 1 },
];
const EE_TWIST_FIELDS: [Field; 4] = [
    Field { name: "linear", len: 3 },
    Field { name: "angular", len: 3 },
    Field { name: "gripper", len: 1 },
    Field { name: "cam_pan", len: 1 },
];

/// Largest world coordinate of an EE goal (m).
const WORKSPACE: f64 = 50.0;
/// Largest TCP twist of teleoperation: linear (m/s) and angular (rad/s).
const TWIST_MAX: [f64; 2] = [1.0, 2.0];

impl ActionMode {
    /// Every action mode.
    pub const ALL: [ActionMode; 3] = [ActionMode::JointVelocity, ActionMode::EeGoal, ActionMode::EeTwist];

    /// The mode's name.
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::JointVelocity => "joint_velocity",
            ActionMode::EeGoal => "ee_goal",
            ActionMode::EeTwist => "ee_twist",
        }
    }

    fn fields(self) -> &'static [Field; 4] {
        match self {
            ActionMode::JointVelocity => &JOINT_VELOCITY_FIELDS,
            ActionMode::EeGoal => &EE_GOAL_FIELDS,
            ActionMode::EeTwist => &EE_TWIST_FIELDS,
        }
    }

    /// Number of values in the flat form of an action.
    pub fn flat_len(self) -> usize {
        self.fields().iter().map(|f| f.len).sum()
    }

    /// What each value of the flat form means.
    pub fn layout(self) -> &'static str {
        match self {
            ActionMode::JointVelocity => {
                "base vx, vy, wz (base frame); arm qd1..qd7; gripper opening 0..1; cam_pan rate"
            }
            ActionMode::EeGoal => {
                "TCP position x, y, z; quaternion w, x, y, z (world); gripper opening 0..1; cam_pan angle"
            }
            ActionMode::EeTwist => {
                "TCP linear velocity x, y, z; angular velocity x, y, z (world); gripper opening 0..1; cam_pan rate"
            }
        }
    }

    /// Lower and upper bounds of the flat form.
    pub fn bounds(self) -> (Vec<f64>, Vec<f64>) {
        let upper: Vec<f64> = match self {
            ActionMode::JointVelocity => {
                [&darko::BASE_VEL_MAX[..], &panda::QD_MAX[..], &[1.0, darko::CAM_PAN_VEL_MAX]].concat()
            }
            ActionMode::EeGoal => [&[WORKSPACE; 3][..], &[1.0; 4], &[1.0, darko::CAM_PAN_RANGE[1]]].concat(),
            ActionMode::EeTwist => {
                [&[TWIST_MAX[0]; 3][..], &[TWIST_MAX[1]; 3], &[1.0, darko::CAM_PAN_VEL_MAX]].concat()
            }
        };
        let mut lower: Vec<f64> = upper.iter().map(|v| -v).collect();
        let gripper = self.flat_len() - 2;
        lower[gripper] = 0.0;
        if self == ActionMode::EeGoal {
            lower[gripper + 1] = darko::CAM_PAN_RANGE[0];
        }
        (lower, upper)
    }

    /// Parses a mode name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("action mode", name, &Self::ALL, Self::name)
    }
}

/// A joint-level command, held for one env step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointVelocityAction {
    /// Base twist in the base frame: vx, vy (m/s), yaw rate (rad/s).
    pub base: [f64; 3],
    /// Arm joint velocities (rad/s).
    pub arm: [f64; 7],
    /// Gripper opening target: 0 closed, 1 open.
    pub gripper: f64,
    /// Rear camera pan rate (rad/s).
    pub cam_pan: f64,
}

/// A TCP goal for the whole-body controller, held for one env step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EeGoalAction {
    /// Goal pose of the TCP in the world.
    pub pose: Pose,
    /// Gripper opening target: 0 closed, 1 open.
    pub gripper: f64,
    /// Rear camera pan angle target phi_cam (rad).
    pub cam_pan: f64,
}

/// A TCP twist for the whole-body controller (teleoperation), held for one env step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EeTwistAction {
    /// World-frame TCP twist: linear (m/s) then angular (rad/s).
    pub twist: [f64; 6],
    /// Gripper opening target: 0 closed, 1 open.
    pub gripper: f64,
    /// Rear camera pan rate (rad/s).
    pub cam_pan: f64,
}

/// An action of any mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Action {
    /// See [`JointVelocityAction`].
    JointVelocity(JointVelocityAction),
    /// See [`EeGoalAction`].
    EeGoal(EeGoalAction),
    /// See [`EeTwistAction`].
    EeTwist(EeTwistAction),
}

impl Action {
    /// The mode of this action.
    pub fn mode(&self) -> ActionMode {
        match self {
            Action::JointVelocity(_) => ActionMode::JointVelocity,
            Action::EeGoal(_) => ActionMode::EeGoal,
            Action::EeTwist(_) => ActionMode::EeTwist,
        }
    }

    /// Builds an action of `mode` from its flat form, checking the length.
    pub fn from_flat(mode: ActionMode, v: &[f64]) -> Result<Self> {
        if v.len() != mode.flat_len() {
            return Err(EnvError::ActionLength {
                mode: mode.name(),
                got: v.len(),
                expected: mode.flat_len(),
                layout: mode.layout(),
            });
        }
        let array = |range: std::ops::Range<usize>| -> Vec<f64> { v[range].to_vec() };
        Ok(match mode {
            ActionMode::JointVelocity => Action::JointVelocity(JointVelocityAction {
                base: array(0..3).try_into().expect("3 values"),
                arm: array(3..10).try_into().expect("7 values"),
                gripper: v[10],
                cam_pan: v[11],
            }),
            ActionMode::EeGoal => Action::EeGoal(EeGoalAction {
                pose: Pose {
                    pos: array(0..3).try_into().expect("3 values"),
                    quat: array(3..7).try_into().expect("4 values"),
                },
                gripper: v[7],
                cam_pan: v[8],
            }),
            ActionMode::EeTwist => Action::EeTwist(EeTwistAction {
                twist: array(0..6).try_into().expect("6 values"),
                gripper: v[6],
                cam_pan: v[7],
            }),
        })
    }

    /// The flat form.
    pub fn to_flat(&self) -> Vec<f64> {
        match self {
            Action::JointVelocity(a) => [&a.base[..], &a.arm, &[a.gripper, a.cam_pan]].concat(),
            Action::EeGoal(a) => [&a.pose.pos[..], &a.pose.quat, &[a.gripper, a.cam_pan]].concat(),
            Action::EeTwist(a) => [&a.twist[..], &[a.gripper, a.cam_pan]].concat(),
        }
    }

    /// Rejects NaN and infinite values (naming the first offending field) and goal quaternions
    /// too short to normalise.
    pub fn check(&self) -> Result<()> {
        let flat = self.to_flat();
        let mut start = 0;
        for field in self.mode().fields() {
            let values = &flat[start..start + field.len];
            if let Some((index, value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(EnvError::NonFiniteAction { field: field.name, index, value: *value });
            }
            start += field.len;
        }
        if let Action::EeGoal(goal) = self {
            let norm = goal.pose.quat.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm < 1e-6 {
                return Err(EnvError::InvalidAction {
                    field: "quaternion",
                    reason: format!(
                        "{:?} cannot be normalised; expected a non-zero quaternion (w, x, y, z)",
                        goal.pose.quat
                    ),
                });
            }
        }
        Ok(())
    }

    /// The action with a normalised goal quaternion and every value clipped to its bounds, and
    /// the names of the fields that were clipped. Call after [`Action::check`].
    pub fn clipped(&self) -> (Action, Vec<&'static str>) {
        let mode = self.mode();
        let mut flat = self.to_flat();
        if mode == ActionMode::EeGoal {
            let norm = flat[3..7].iter().map(|v| v * v).sum::<f64>().sqrt();
            flat[3..7].iter_mut().for_each(|v| *v /= norm);
        }
        let (lower, upper) = mode.bounds();
        let mut names = Vec::new();
        let mut start = 0;
        for field in mode.fields() {
            let mut clipped = false;
            for k in start..start + field.len {
                let value = flat[k].clamp(lower[k], upper[k]);
                clipped |= value != flat[k];
                flat[k] = value;
            }
            if clipped {
                names.push(field.name);
            }
            start += field.len;
        }
        (Action::from_flat(mode, &flat).expect("same length"), names)
    }
}
