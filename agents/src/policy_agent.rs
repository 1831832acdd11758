//! A trained diffusion policy as an [`Agent`]: the camera images of its views and the
//! proprioception go in, the flat action of its action space comes out.

use std::path::Path;

use m4d_env::{Action, ActionMode, Observation, Physics};
use m4d_policy::{ActionSpace, DiffusionConfig, DiffusionPolicy, PolicyInput};

use crate::agent::Agent;
use crate::error::{AgentError, Result};

/// A trained policy acting from camera images and proprioception only.
pub struct PolicyAgent {
    name: String,
    policy: DiffusionPolicy,
}

impl PolicyAgent {
    /// The policy of the checkpoint in `dir`, reported as `name`.
    pub fn load(name: &str, dir: &Path) -> Result<Self> {
        let policy =
            DiffusionPolicy::load(dir).map_err(|source| AgentError::Policy { name: name.to_owned(), source })?;
        Ok(Self { name: name.to_owned(), policy })
    }

    /// The config the policy was trained with.
    pub fn config(&self) -> &DiffusionConfig {
        self.policy.config()
    }

    /// HoMeR's mode scalar that came with the last action (None when the policy predicts none).
    pub fn mode_scalar(&self) -> Option<f64> {
        self.policy.mode_scalar()
    }
}

/// The env action mode of a policy's action space.
fn action_mode_of(space: ActionSpace) -> ActionMode {
    match space {
        ActionSpace::EeGoal => ActionMode::EeGoal,
        ActionSpace::JointVelocity => ActionMode::JointVelocity,
    }
}

impl PolicyAgent {
    /// An agent over the same weights, with an episode of its own (as loaded afresh).
    pub fn share(&self) -> Self {
        Self { name: self.name.clone(), policy: self.policy.share() }
    }

    /// The next action of each of `agents` (made by [`PolicyAgent::share`] from one agent) for
    /// its own observation, each exactly what its [`Agent::act`] would return alone, their
    /// chunks sampled in one batch.
    pub fn act_together(agents: &mut [&mut PolicyAgent], observations: &[&Observation]) -> Result<Vec<Action>> {
        let Some(first) = agents.first() else { return Ok(Vec::new()) };
        let (name, mode) = (first.name.clone(), first.action_mode());
        let inputs = agents.iter().zip(observations).map(|(a, obs)| a.input(obs)).collect::<Result<Vec<_>>>()?;
        let policy_inputs: Vec<PolicyInput> =
            inputs.iter().map(|(images, proprio)| PolicyInput { images, proprio }).collect();
        let mut policies: Vec<&mut DiffusionPolicy> = agents.iter_mut().map(|a| &mut a.policy).collect();
        let values = DiffusionPolicy::act_together(&mut policies, &policy_inputs)
            .map_err(|source| AgentError::Policy { name, source })?;
        values.iter().map(|v| Ok(Action::from_flat(mode, v)?)).collect()
    }

    /// The policy's input in `obs`: its views' images (checked against its image size) and the
    /// proprioception.
    fn input<'o>(&self, obs: &'o Observation) -> Result<(Vec<&'o [u8]>, Vec<f64>)> {
        let size = self.policy.config().image_size;
        let mismatch =
            |needs: String, got: String| AgentError::ObservationMismatch { policy: self.name.clone(), needs, got };
        let mut images = Vec::with_capacity(self.policy.config().views.len());
        for view in &self.policy.config().views {
            let image = obs.image(view).ok_or_else(|| {
                let cameras: Vec<&str> = obs.images.iter().map(|i| i.camera.as_str()).collect();
                mismatch(format!("the '{view}' camera image"), format!("[{}]", cameras.join(", ")))
            })?;
            if image.width != size || image.height != size {
                return Err(mismatch(format!("{size}x{size} images"), format!("{}x{}", image.width, image.height)));
            }
            images.push(image.rgb.as_slice());
        }
        Ok((images, obs.proprio()))
    }
}

impl Agent for PolicyAgent {
    fn name(&self) -> &str {
        &self.name
    }

    fn action_mode(&self) -> ActionMode {
        action_mode_of(self.policy.config().action_space)
    }

    fn image_size(&self) -> Option<usize> {
        Some(self.policy.config().image_size)
    }

    fn reset(&mut self, seed: u64) {
        self.policy.reset(seed);
    }

    fn act(&mut self, obs: &Observation, _physics: &Physics) -> Result<Action> {
        let mut actions = Self::act_together(&mut [self], &[obs])?;
        Ok(actions.pop().expect("one action for one agent"))
    }

    fn as_policy(&mut self) -> Option<&mut PolicyAgent> {
        Some(self)
    }
}
