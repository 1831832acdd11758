//! A trained diffusion policy as an `Agent` of the env: the camera images of its views and the
//! proprioception go in, the flat action of its action space comes out.

use std::path::Path;

use anyhow::{Context, Result};
use m4d_env::{Action, ActionMode, Agent, EnvError, Observation, Physics};
use m4d_policy::{ActionSpace, DiffusionPolicy, PolicyInput};

/// A trained policy acting from camera images and proprioception only.
pub struct PolicyAgent {
    name: String,
    policy: DiffusionPolicy,
}

impl PolicyAgent {
    /// The policy of the checkpoint in `dir`, reported as `name`.
    pub fn load(name: &str, dir: &Path) -> Result<Self> {
        let policy = DiffusionPolicy::load(dir).with_context(|| format!("agent '{name}'"))?;
        Ok(Self { name: name.to_owned(), policy })
    }
}

impl Agent for PolicyAgent {
    fn name(&self) -> &str {
        &self.name
    }

    fn action_mode(&self) -> ActionMode {
        match self.policy.config().action_space {
            ActionSpace::EeGoal => ActionMode::EeGoal,
            ActionSpace::JointVelocity => ActionMode::JointVelocity,
        }
    }

    fn image_size(&self) -> Option<usize> {
        Some(self.policy.config().image_size)
    }

    fn reset(&mut self, seed: u64) {
        self.policy.reset(seed);
    }

    fn act(&mut self, obs: &Observation, _physics: &Physics) -> m4d_env::Result<Action> {
        let size = self.policy.config().image_size;
        let mut images = Vec::with_capacity(self.policy.config().views.len());
        for view in &self.policy.config().views {
            let image = obs.image(view).ok_or_else(|| {
                EnvError::InvalidState(format!("policy '{}' needs the '{view}' camera image", self.name))
            })?;
            if image.width != size || image.height != size {
                return Err(EnvError::InvalidState(format!(
                    "policy '{}' needs {size}x{size} images, got {}x{}",
                    self.name, image.width, image.height
                )));
            }
            images.push(image.rgb.as_slice());
        }
        let proprio = obs.proprio();
        let values = self
            .policy
            .act(PolicyInput { images: &images, proprio: &proprio })
            .map_err(|e| EnvError::InvalidState(format!("policy '{}': {e}", self.name)))?;
        Action::from_flat(self.action_mode(), &values)
    }
}
