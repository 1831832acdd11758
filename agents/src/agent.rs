//! The `Agent` trait (observation in, action out) and the two trivial agents.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{AgentError, Result};
use m4d_controllers::Preset;
use m4d_env::action::{Action, ActionMode, EeGoalAction, EeTwistAction, JointVelocityAction};
use m4d_env::observation::Observation;
use m4d_env::physics::Physics;

/// Maps observations to actions. `physics` is the privileged simulator state: scripted
/// experts read it, learned policies must not.
pub trait Agent {
    /// The agent's name, as `--agent` spells it.
    fn name(&self) -> &str;
    /// The action mode the agent sends: the env it runs in must be configured for it.
    fn action_mode(&self) -> ActionMode;
    /// The side of the square camera images the agent needs in its observations, if it needs
    /// images at all (learned policies do; privileged agents do not).
    fn image_size(&self) -> Option<usize> {
        None
    }
    /// Whether the agent's camera images must carry depth (HoMeR's point clouds do).
    fn needs_depth(&self) -> bool {
        false
    }
    /// The controller preset the agent's actions are meant for, when it brings its own (HoMeR
    /// its differential IK); None runs it under the controller of the run.
    fn controller(&self) -> Option<Preset> {
        None
    }
    /// Called at the start of each episode with the episode's seed.
    fn reset(&mut self, _seed: u64) {}
    /// The action for the current observation.
    fn act(&mut self, obs: &Observation, physics: &Physics) -> Result<Action>;
    /// The trained diffusion policy this agent is, if it is one: sweeps that step several envs
    /// in lockstep sample such agents' chunks in one batch
    /// ([`PolicyAgent::act_together`](crate::policy_agent::PolicyAgent::act_together)).
    fn as_policy(&mut self) -> Option<&mut crate::policy_agent::PolicyAgent> {
        None
    }
}

/// Sends the zero action: the base stands, the arm holds (in `ee_goal` mode: the goal is the
/// current TCP pose), the gripper stays open.
#[derive(Debug, Clone)]
pub struct ZeroAgent {
    mode: ActionMode,
}

impl ZeroAgent {
    /// A zero agent for `mode`.
    pub fn new(mode: ActionMode) -> Self {
        Self { mode }
    }
}

impl Agent for ZeroAgent {
    fn name(&self) -> &str {
        "zero"
    }

    fn action_mode(&self) -> ActionMode {
        self.mode
    }

    fn act(&mut self, _obs: &Observation, physics: &Physics) -> Result<Action> {
        Ok(match self.mode {
            ActionMode::JointVelocity => {
                Action::JointVelocity(JointVelocityAction { gripper: 1.0, ..Default::default() })
            }
            ActionMode::EeTwist => Action::EeTwist(EeTwistAction { gripper: 1.0, ..Default::default() }),
            // holding the current TCP pose is the zero of the goal space
            ActionMode::EeGoal => {
                Action::EeGoal(EeGoalAction { pose: physics.ee_pose(), gripper: 1.0, cam_pan: physics.cam_angle() })
            }
        })
    }
}

/// Draws each action uniformly within `scale` times the action bounds, seeded per episode.
#[derive(Debug, Clone)]
pub struct RandomAgent {
    mode: ActionMode,
    scale: f64,
    rng: ChaCha8Rng,
}

impl RandomAgent {
    /// A random agent for `mode`; `scale` in (0, 1] shrinks the bounds.
    pub fn new(mode: ActionMode, scale: f64) -> Result<Self> {
        if !(scale > 0.0 && scale <= 1.0) {
            return Err(AgentError::InvalidOption {
                option: "scale",
                value: scale.to_string(),
                expected: "expected (0, 1]".into(),
            });
        }
        Ok(Self { mode, scale, rng: ChaCha8Rng::seed_from_u64(0) })
    }
}

impl Agent for RandomAgent {
    fn name(&self) -> &str {
        "random"
    }

    fn action_mode(&self) -> ActionMode {
        self.mode
    }

    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_a9e7);
    }

    fn act(&mut self, _obs: &Observation, physics: &Physics) -> Result<Action> {
        let (lower, upper) = self.mode.bounds();
        let mut values: Vec<f64> = lower
            .iter()
            .zip(&upper)
            .map(|(lo, hi)| {
                let mid = 0.5 * (lo + hi);
                let half = 0.5 * (hi - lo) * self.scale;
                mid + half * self.rng.random_range(-1.0..=1.0)
            })
            .collect();
        if self.mode == ActionMode::EeGoal {
            // a goal within reach: the current TCP position moved by up to 0.3 m
            let ee = physics.ee_pose();
            for (value, centre) in values.iter_mut().zip(ee.pos) {
                *value = centre + 0.3 * self.scale * self.rng.random_range(-1.0..=1.0);
            }
        }
        Ok(Action::from_flat(self.mode, &values)?)
    }
}
