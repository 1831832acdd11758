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
        let proprio = obs.proprio();
        let values = self
            .policy
            .act(PolicyInput { images: &images, proprio: &proprio })
            .map_err(|source| AgentError::Policy { name: self.name.clone(), source })?;
        Ok(Action::from_flat(self.action_mode(), &values)?)
    }
}
