//! The HoMeR agent: its keypose policy picks, from a point cloud, where the TCP goes next and
//! in which mode; keyposes are executed by interpolated motion of the TCP goal, dense segments
//! by the dense diffusion policy until its mode scalar hands back (five outputs below 0.5) or
//! ends the episode (above 1.3). Its whole-body controller is the `diff-ik` preset, and its
//! rear camera stays where the episode started it (HoMeR's cameras are fixed).
//!
//! A HoMeR checkpoint folder holds `keypose/` (`m4d train-keypose`) and `dense/` (`m4d train`
//! with `mode_scalar`).

use std::path::Path;

use m4d_controllers::Preset;
use m4d_env::{Action, ActionMode, EeGoalAction, Observation, Physics, Pose};
use m4d_policy::dataset::keyposes::KeyposeMode;
use m4d_policy::train::keypose::{Keypose, KeyposePolicy};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::point_cloud::observed_cloud;
use super::switching::{DenseDecision, ModeSwitch};
use crate::agent::Agent;
use crate::error::{AgentError, Result};
use crate::policy_agent::PolicyAgent;

/// The keypose policy's subfolder of a HoMeR checkpoint.
pub const KEYPOSE_DIR: &str = "keypose";
/// The dense policy's subfolder of a HoMeR checkpoint.
pub const DENSE_DIR: &str = "dense";

/// How far the interpolated goal moves in one env step (m).
const GOAL_STEP: f64 = 0.04;
/// How far it turns in one env step (rad).
const GOAL_TURN: f64 = 0.2;
/// A keypose is reached within this distance (m) ...
const REACHED_DISTANCE: f64 = 0.02;
/// ... and this angle (rad).
const REACHED_ANGLE: f64 = 0.1;
/// Steps the goal may rest at a keypose not yet reached before the keypose policy is asked
/// again.
const SETTLE_STEPS: usize = 20;

/// Whether `dir` is a HoMeR checkpoint folder.
pub fn is_homer_checkpoint(dir: &Path) -> bool {
    [KEYPOSE_DIR, DENSE_DIR].iter().all(|sub| dir.join(sub).join("config.json").is_file())
}

/// What the agent is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Asking the keypose policy at the next step.
    Query,
    /// Moving the goal from `start` to the keypose, `step` env steps in.
    Moving { start: Pose, keypose: Keypose, step: usize, steps: usize },
    /// The dense policy acts.
    Dense,
    /// The episode's task is done: hold still.
    Done,
}

/// The HoMeR agent.
pub struct HomerAgent {
    name: String,
    keypose: KeyposePolicy,
    dense: PolicyAgent,
    switch: ModeSwitch,
    phase: Phase,
    seed: u64,
    dense_runs: u64,
    /// The camera angle of the episode's start, held.
    cam_pan: Option<f64>,
    /// The gripper target of the last action.
    gripper: f64,
}

fn rotation(quat: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(quat[0], quat[1], quat[2], quat[3]))
}

impl HomerAgent {
    /// The agent of the HoMeR checkpoint in `dir`, reported as `name`.
    pub fn load(name: &str, dir: &Path) -> Result<Self> {
        let keypose_dir = dir.join(KEYPOSE_DIR);
        let keypose = KeyposePolicy::load(&keypose_dir)
            .map_err(|source| AgentError::Policy { name: format!("{name} (keypose)"), source })?;
        let dense = PolicyAgent::load(name, &dir.join(DENSE_DIR))?;
        if !dense.config().mode_scalar || dense.action_mode() != ActionMode::EeGoal {
            return Err(AgentError::Checkpoint {
                dir: dir.join(DENSE_DIR),
                problem:
                    "HoMeR's dense policy predicts ee_goal actions with the mode scalar (config mode_scalar: true)"
                        .into(),
            });
        }
        Ok(Self {
            name: name.to_owned(),
            keypose,
            dense,
            switch: ModeSwitch::default(),
            phase: Phase::Query,
            seed: 0,
            dense_runs: 0,
            cam_pan: None,
            gripper: 1.0,
        })
    }

    /// The goal `step` of `steps` on the way from `start` to the keypose.
    fn waypoint(start: &Pose, keypose: &Keypose, step: usize, steps: usize) -> Pose {
        let s = (step as f64 / steps as f64).min(1.0);
        let from = Vector3::from(start.pos);
        let pos = from + (Vector3::from(keypose.position) - from) * s;
        let (a, b) = (rotation(start.quat), rotation(keypose.rotation));
        let turned = a.try_slerp(&b, s, 1e-9).unwrap_or(b);
        Pose { pos: pos.into(), quat: [turned.w, turned.i, turned.j, turned.k] }
    }

    /// The action that moves the goal on towards a keypose, or None when it is reached (or the
    /// goal has rested there long enough).
    fn keep_moving(&mut self, physics: &Physics) -> Option<Action> {
        let Phase::Moving { start, keypose, step, steps } = self.phase else { return None };
        let tcp = physics.ee_pose();
        let distance = (Vector3::from(tcp.pos) - Vector3::from(keypose.position)).norm();
        let angle = rotation(tcp.quat).angle_to(&rotation(keypose.rotation));
        if step >= steps && (distance < REACHED_DISTANCE && angle < REACHED_ANGLE || step >= steps + SETTLE_STEPS) {
            return None;
        }
        self.phase = Phase::Moving { start, keypose, step: step + 1, steps };
        self.gripper = if keypose.gripper_open > 0.5 { 1.0 } else { 0.0 };
        Some(self.goal(Self::waypoint(&start, &keypose, step + 1, steps), physics))
    }

    fn goal(&self, pose: Pose, physics: &Physics) -> Action {
        Action::EeGoal(EeGoalAction {
            pose,
            gripper: self.gripper,
            cam_pan: self.cam_pan.unwrap_or_else(|| physics.cam_angle()),
        })
    }

    /// Asks the keypose policy what to do from here.
    fn query(&mut self, obs: &Observation, physics: &Physics) -> Result<()> {
        let policy = |source| AgentError::Policy { name: format!("{} (keypose)", self.name), source };
        let cloud = observed_cloud(obs, physics, self.keypose.config().points)?;
        let keypose = self.keypose.predict(&cloud, &obs.proprio()).map_err(policy)?;
        self.phase = match keypose.mode {
            KeyposeMode::ArmKeypose | KeyposeMode::BaseKeypose => {
                let start = physics.ee_pose();
                let distance = (Vector3::from(start.pos) - Vector3::from(keypose.position)).norm();
                let angle = rotation(start.quat).angle_to(&rotation(keypose.rotation));
                let steps = ((distance / GOAL_STEP).max(angle / GOAL_TURN).ceil() as usize).max(1);
                Phase::Moving { start, keypose, step: 0, steps }
            }
            KeyposeMode::Dense => {
                self.dense_runs += 1;
                self.dense.reset(self.seed ^ self.dense_runs.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                self.switch.reset();
                Phase::Dense
            }
            KeyposeMode::Terminate => Phase::Done,
        };
        Ok(())
    }
}

impl Agent for HomerAgent {
    fn name(&self) -> &str {
        &self.name
    }

    fn action_mode(&self) -> ActionMode {
        ActionMode::EeGoal
    }

    fn image_size(&self) -> Option<usize> {
        self.dense.image_size()
    }

    fn needs_depth(&self) -> bool {
        true
    }

    fn controller(&self) -> Option<Preset> {
        Some(Preset::DiffIk)
    }

    fn reset(&mut self, seed: u64) {
        self.dense.reset(seed);
        self.switch.reset();
        (self.phase, self.seed, self.dense_runs, self.cam_pan, self.gripper) = (Phase::Query, seed, 0, None, 1.0);
    }

    fn act(&mut self, obs: &Observation, physics: &Physics) -> Result<Action> {
        self.cam_pan.get_or_insert_with(|| physics.cam_angle());
        if let Some(action) = self.keep_moving(physics) {
            return Ok(action);
        }
        // a keypose reached, or nothing under way: the keypose policy says what comes next
        if matches!(self.phase, Phase::Moving { .. } | Phase::Query) {
            self.query(obs, physics)?;
        }
        match self.phase {
            Phase::Moving { .. } => {
                Ok(self.keep_moving(physics).unwrap_or_else(|| self.goal(physics.ee_pose(), physics)))
            }
            Phase::Dense => {
                let action = self.dense.act(obs, physics)?;
                let (Action::EeGoal(mut goal), Some(mode)) = (action, self.dense.mode_scalar()) else {
                    return Err(AgentError::Observation(format!(
                        "{}: the dense policy gave no ee_goal action with a mode scalar",
                        self.name
                    )));
                };
                match self.switch.observe(mode) {
                    DenseDecision::Continue => {}
                    DenseDecision::Keypose => self.phase = Phase::Query,
                    DenseDecision::Terminate => self.phase = Phase::Done,
                }
                goal.cam_pan = self.cam_pan.unwrap_or(goal.cam_pan);
                self.gripper = goal.gripper;
                Ok(Action::EeGoal(goal))
            }
            Phase::Query | Phase::Done => Ok(self.goal(physics.ee_pose(), physics)),
        }
    }
}
