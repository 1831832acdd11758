//! Actions: what an agent sends to `Env::step`, validated before anything changes.

use m4d_controllers::{darko, panda};

use crate::error::{EnvError, Result};

/// How actions are interpreted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// Base twist in the base frame, arm joint velocities, gripper opening and camera pan rate:
    /// the Diffusion Policy baseline's action space.
    #[default]
    JointVelocity,
}

impl ActionMode {
    /// Every action mode.
    pub const ALL: [ActionMode; 1] = [ActionMode::JointVelocity];

    /// The mode's name.
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::JointVelocity => "joint_velocity",
        }
    }

    /// Number of values in the flat form of an action.
    pub fn flat_len(self) -> usize {
        match self {
            ActionMode::JointVelocity => JointVelocityAction::LEN,
        }
    }

    /// What each value of the flat form means.
    pub fn layout(self) -> &'static str {
        match self {
            ActionMode::JointVelocity => JointVelocityAction::LAYOUT,
        }
    }

    /// Parses a mode name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| EnvError::UnknownName {
            kind: "action mode",
            value: name.to_owned(),
            valid: Self::ALL.iter().map(|m| m.name().to_owned()).collect(),
        })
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

impl JointVelocityAction {
    /// Length of the flat form.
    pub const LEN: usize = 12;
    /// Meaning of the flat form.
    pub const LAYOUT: &'static str = "base vx, vy, wz; arm qd1..qd7; gripper; cam_pan rate";

    /// Builds an action from its flat form, checking the length.
    pub fn from_flat(values: &[f64]) -> Result<Self> {
        if values.len() != Self::LEN {
            return Err(EnvError::ActionLength {
                mode: ActionMode::JointVelocity.name(),
                got: values.len(),
                expected: Self::LEN,
                layout: Self::LAYOUT,
            });
        }
        let mut action = Self::default();
        action.base.copy_from_slice(&values[0..3]);
        action.arm.copy_from_slice(&values[3..10]);
        action.gripper = values[10];
        action.cam_pan = values[11];
        Ok(action)
    }

    /// The flat form.
    pub fn to_flat(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(Self::LEN);
        v.extend_from_slice(&self.base);
        v.extend_from_slice(&self.arm);
        v.push(self.gripper);
        v.push(self.cam_pan);
        v
    }

    /// Lower and upper bounds of the flat form.
    pub fn bounds() -> (Vec<f64>, Vec<f64>) {
        let upper =
            Self { base: darko::BASE_VEL_MAX, arm: panda::QD_MAX, gripper: 1.0, cam_pan: darko::CAM_PAN_VEL_MAX }
                .to_flat();
        let mut lower: Vec<f64> = upper.iter().map(|v| -v).collect();
        lower[10] = 0.0;
        (lower, upper)
    }

    fn fields(&self) -> [(&'static str, &[f64]); 4] {
        [
            ("base", &self.base[..]),
            ("arm", &self.arm[..]),
            ("gripper", std::slice::from_ref(&self.gripper)),
            ("cam_pan", std::slice::from_ref(&self.cam_pan)),
        ]
    }
}

/// An action of any mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Action {
    /// See [`JointVelocityAction`].
    JointVelocity(JointVelocityAction),
}

impl Action {
    /// The mode of this action.
    pub fn mode(&self) -> ActionMode {
        match self {
            Action::JointVelocity(_) => ActionMode::JointVelocity,
        }
    }

    /// Builds an action of `mode` from its flat form.
    pub fn from_flat(mode: ActionMode, values: &[f64]) -> Result<Self> {
        match mode {
            ActionMode::JointVelocity => JointVelocityAction::from_flat(values).map(Action::JointVelocity),
        }
    }

    /// The flat form.
    pub fn to_flat(&self) -> Vec<f64> {
        match self {
            Action::JointVelocity(a) => a.to_flat(),
        }
    }

    /// Rejects NaN and infinite values, naming the first offending field.
    pub fn check_finite(&self) -> Result<()> {
        let Action::JointVelocity(a) = self;
        for (field, values) in a.fields() {
            if let Some((index, value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(EnvError::NonFiniteAction { field, index, value: *value });
            }
        }
        Ok(())
    }

    /// The action clipped to its bounds, and the names of the fields that were clipped.
    pub fn clipped(&self) -> (Action, Vec<&'static str>) {
        let Action::JointVelocity(a) = self;
        let (lower, upper) = JointVelocityAction::bounds();
        let flat = a.to_flat();
        let clipped: Vec<f64> =
            flat.iter().zip(lower.iter().zip(&upper)).map(|(v, (lo, hi))| v.clamp(*lo, *hi)).collect();
        let out = JointVelocityAction::from_flat(&clipped).expect("same length");
        let mut names = Vec::new();
        for ((field, before), (_, after)) in a.fields().into_iter().zip(out.fields()) {
            if before != after {
                names.push(field);
            }
        }
        (Action::JointVelocity(out), names)
    }
}
