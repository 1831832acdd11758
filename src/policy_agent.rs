//! A trained diffusion policy as an `Agent`: it keeps the last `obs_steps` observations,
//! samples an action chunk by DDIM when its queue of actions runs out and executes the first
//! `action_steps` of it (Diffusion Policy's receding horizon).

use std::collections::VecDeque;
use std::path::Path;

use anyhow::{Context, Result};
use candle_core::{Device, Tensor};
use m4d_env::{Action, ActionMode, Agent, EnvError, Observation, Physics};
use m4d_policy::model::ObsBatch;
use m4d_policy::rotation::ee_goal_from_policy;
use m4d_policy::train::Checkpoint;
use m4d_policy::train::samples::crop_chw;
use m4d_policy::{ActionSpace, DiffusionConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A trained policy acting from camera images and proprioception only.
pub struct PolicyAgent {
    name: String,
    checkpoint: Checkpoint,
    observations: VecDeque<Observation>,
    actions: VecDeque<Action>,
    rng: ChaCha8Rng,
    device: Device,
}

impl PolicyAgent {
    /// The policy of the checkpoint in `dir`, reported as `name`.
    pub fn load(name: &str, dir: &Path) -> Result<Self> {
        let device = Device::Cpu;
        let checkpoint = Checkpoint::load(dir, &device).with_context(|| format!("agent '{name}'"))?;
        Ok(Self {
            name: name.to_owned(),
            checkpoint,
            observations: VecDeque::new(),
            actions: VecDeque::new(),
            rng: ChaCha8Rng::seed_from_u64(0),
            device,
        })
    }

    fn config(&self) -> &DiffusionConfig {
        &self.checkpoint.config
    }

    /// The observation history as a batch of one.
    fn batch(&self) -> Result<ObsBatch, EnvError> {
        let c = self.config();
        let (size, crop) = (c.image_size, c.crop_size);
        let offset = (size - crop) / 2;
        let mut images = Vec::new();
        let mut proprio = Vec::new();
        for obs in &self.observations {
            for view in &c.views {
                let image = obs.image(view).ok_or_else(|| {
                    EnvError::InvalidState(format!("policy '{}' needs the '{view}' camera image", self.name))
                })?;
                if image.width != size || image.height != size {
                    return Err(EnvError::InvalidState(format!(
                        "policy '{}' needs {size}x{size} images, got {}x{}",
                        self.name, image.width, image.height
                    )));
                }
                crop_chw(&image.rgb, size, crop, offset, offset, &mut images);
            }
            let normalized = self.checkpoint.normalizers.proprio.normalize(&obs.proprio()).map_err(bad)?;
            proprio.extend(normalized.iter().map(|&v| v as f32));
        }
        let t = self.observations.len();
        Ok(ObsBatch {
            images: Tensor::from_vec(images, (1, t, c.views.len(), 3, crop, crop), &self.device).map_err(bad)?,
            proprio: Tensor::from_vec(proprio, (1, t, c.proprio_dim), &self.device).map_err(bad)?,
        })
    }

    /// Samples a chunk and queues its first `action_steps` actions.
    fn plan(&mut self) -> Result<(), EnvError> {
        let c = self.config().clone();
        let obs = self.batch()?;
        let n = c.horizon * c.action_dim();
        let noise: Vec<f32> = (0..n).map(|_| StandardNormal.sample(&mut self.rng)).collect();
        let noise = Tensor::from_vec(noise, (1, c.horizon, c.action_dim()), &self.device).map_err(bad)?;
        let sampled: Vec<f32> =
            self.checkpoint.model.sample_ddim(&obs, &noise).and_then(|t| t.flatten_all()?.to_vec1()).map_err(bad)?;
        for row in sampled.chunks_exact(c.action_dim()).take(c.action_steps) {
            let row: Vec<f64> = row.iter().map(|&v| v as f64).collect();
            let values = self.checkpoint.normalizers.action.denormalize(&row).map_err(bad)?;
            let action = match c.action_space {
                ActionSpace::EeGoal => Action::from_flat(ActionMode::EeGoal, &ee_goal_from_policy(&values))?,
                ActionSpace::JointVelocity => Action::from_flat(ActionMode::JointVelocity, &values)?,
            };
            self.actions.push_back(action);
        }
        Ok(())
    }
}

fn bad(error: impl std::fmt::Display) -> EnvError {
    EnvError::InvalidState(format!("policy inference: {error}"))
}

impl Agent for PolicyAgent {
    fn name(&self) -> &str {
        &self.name
    }

    fn action_mode(&self) -> ActionMode {
        match self.config().action_space {
            ActionSpace::EeGoal => ActionMode::EeGoal,
            ActionSpace::JointVelocity => ActionMode::JointVelocity,
        }
    }

    fn image_size(&self) -> Option<usize> {
        Some(self.config().image_size)
    }

    fn reset(&mut self, seed: u64) {
        self.observations.clear();
        self.actions.clear();
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0xd1ff_5eed);
    }

    fn act(&mut self, obs: &Observation, _physics: &Physics) -> m4d_env::Result<Action> {
        let steps = self.config().obs_steps;
        // before the history fills, the first observation stands in for the missing ones
        while self.observations.len() < steps {
            self.observations.push_back(obs.clone());
        }
        self.observations.push_back(obs.clone());
        while self.observations.len() > steps {
            self.observations.pop_front();
        }
        if self.actions.is_empty() {
            self.plan()?;
        }
        self.actions.pop_front().ok_or_else(|| EnvError::InvalidState("the policy produced no actions".into()))
    }
}
