//! `DiffusionPolicy`: a trained checkpoint acting in closed loop. It keeps the last `obs_steps`
//! observations, samples an action chunk by DDIM when its queue of actions runs out and
//! executes the first `action_steps` of it (Diffusion Policy's receding horizon). It sees plain
//! images and vectors, so any environment front end can drive it.

use std::collections::VecDeque;
use std::path::Path;

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{ActionSpace, DiffusionConfig};
use crate::error::{PolicyError, Result};
use crate::model::ObsBatch;
use crate::rotation::{TcpPose, ee_goal_absolute, ee_goal_from_policy};
use crate::train::Checkpoint;
use crate::train::samples::crop_chw;

/// One observation as the policy reads it.
#[derive(Debug, Clone, Copy)]
pub struct PolicyInput<'a> {
    /// One `image_size x image_size` RGB image (row-major, 3 bytes a pixel) per view of the
    /// config, in the config's order.
    pub images: &'a [&'a [u8]],
    /// Proprioception (`proprio_dim` values, the TCP pose first: position, quaternion w x y z).
    pub proprio: &'a [f64],
}

/// An observation after preprocessing: centre-cropped CHW images and normalised proprio.
#[derive(Debug, Clone)]
struct Frame {
    images: Vec<f32>,
    proprio: Vec<f32>,
    tcp: TcpPose,
}

/// A trained policy acting from camera images and proprioception only.
pub struct DiffusionPolicy {
    checkpoint: Checkpoint,
    history: VecDeque<Frame>,
    /// Queued env actions, each with its mode scalar when the config predicts one.
    actions: VecDeque<(Vec<f64>, Option<f64>)>,
    mode_scalar: Option<f64>,
    rng: ChaCha8Rng,
    device: Device,
}

impl DiffusionPolicy {
    /// The policy of the checkpoint in `dir`.
    pub fn load(dir: &Path) -> Result<Self> {
        let device = Device::Cpu;
        let checkpoint = Checkpoint::load(dir, &device)?;
        Ok(Self {
            checkpoint,
            history: VecDeque::new(),
            actions: VecDeque::new(),
            mode_scalar: None,
            rng: ChaCha8Rng::seed_from_u64(0),
            device,
        })
    }

    /// The config the checkpoint was trained with.
    pub fn config(&self) -> &DiffusionConfig {
        &self.checkpoint.config
    }

    /// Forgets the history and queued actions; the sampling noise restarts from `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.history.clear();
        self.actions.clear();
        self.mode_scalar = None;
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0xd1ff_5eed);
    }

    fn frame(&self, input: PolicyInput) -> Result<Frame> {
        let c = self.config();
        let (size, crop) = (c.image_size, c.crop_size);
        if input.images.len() != c.views.len() {
            return Err(PolicyError::Shape {
                what: format!("images (one per view of {:?})", c.views),
                expected: c.views.len(),
                got: input.images.len(),
            });
        }
        if input.proprio.len() != c.proprio_dim {
            return Err(PolicyError::Shape {
                what: "proprio".into(),
                expected: c.proprio_dim,
                got: input.proprio.len(),
            });
        }
        if let Some(index) = input.proprio.iter().position(|v| !v.is_finite()) {
            let field = crate::dataset::PROPRIO_FIELDS.get(index).copied().unwrap_or("proprio");
            return Err(PolicyError::NonFinite {
                what: format!("proprioception value '{field}'"),
                index,
                value: input.proprio[index],
            });
        }
        let offset = (size - crop) / 2;
        let mut images = Vec::with_capacity(c.views.len() * 3 * crop * crop);
        for (view, image) in c.views.iter().zip(input.images) {
            if image.len() != size * size * 3 {
                return Err(PolicyError::Shape {
                    what: format!("'{view}' image bytes ({size}x{size} RGB)"),
                    expected: size * size * 3,
                    got: image.len(),
                });
            }
            crop_chw(image, size, crop, offset, offset, &mut images);
        }
        let proprio = self.checkpoint.normalizers.proprio.normalize(input.proprio)?;
        Ok(Frame {
            images,
            proprio: proprio.iter().map(|&v| v as f32).collect(),
            tcp: std::array::from_fn(|d| input.proprio[d]),
        })
    }

    /// The next action in the env's flat layout: `ee_goal` as position, quaternion (w x y z),
    /// gripper, camera pan (9 values) or the 12 joint-velocity values. An input of the wrong
    /// shape is an error that leaves the history as it was.
    pub fn act(&mut self, input: PolicyInput) -> Result<Vec<f64>> {
        let frame = self.frame(input)?;
        let steps = self.config().obs_steps;
        // before the history fills, the first observation stands in for the missing ones
        while self.history.len() + 1 < steps {
            self.history.push_back(frame.clone());
        }
        self.history.push_back(frame);
        while self.history.len() > steps {
            self.history.pop_front();
        }
        if self.actions.is_empty() {
            self.plan()?;
        }
        let (action, mode) = self.actions.pop_front().ok_or(PolicyError::NoActions)?;
        self.mode_scalar = mode;
        Ok(action)
    }

    /// HoMeR's mode scalar that came with the last action [`DiffusionPolicy::act`] returned
    /// (None before the first, or when the config predicts none).
    pub fn mode_scalar(&self) -> Option<f64> {
        self.mode_scalar
    }

    /// Samples a chunk from the history and queues its first `action_steps` actions.
    fn plan(&mut self) -> Result<()> {
        let c = self.config().clone();
        let t = self.history.len();
        let crop = c.crop_size;
        let images: Vec<f32> = self.history.iter().flat_map(|f| f.images.iter().copied()).collect();
        let proprio: Vec<f32> = self.history.iter().flat_map(|f| f.proprio.iter().copied()).collect();
        let obs = ObsBatch {
            images: Tensor::from_vec(images, (1, t, c.views.len(), 3, crop, crop), &self.device)?,
            proprio: Tensor::from_vec(proprio, (1, t, c.proprio_dim), &self.device)?,
        };
        let noise: Vec<f32> = (0..c.horizon * c.action_dim()).map(|_| StandardNormal.sample(&mut self.rng)).collect();
        let noise = Tensor::from_vec(noise, (1, c.horizon, c.action_dim()), &self.device)?;
        let sampled: Vec<f32> = self.checkpoint.model.sample_ddim(&obs, &noise)?.flatten_all()?.to_vec1()?;
        let tcp = self.history.back().map(|f| f.tcp).expect("act pushes a frame before planning");
        for row in sampled.chunks_exact(c.action_dim()).take(c.action_steps) {
            let row: Vec<f64> = row.iter().map(|&v| v as f64).collect();
            let mut values = self.checkpoint.normalizers.action.denormalize(&row)?;
            if c.predicts_relative_poses() {
                ee_goal_absolute(&mut values, &tcp);
            }
            let mode = c.mode_scalar.then(|| values[c.action_space.dim()]);
            let action = match c.action_space {
                ActionSpace::EeGoal => ee_goal_from_policy(&values).to_vec(),
                ActionSpace::JointVelocity => values,
            };
            self.actions.push_back((action, mode));
        }
        Ok(())
    }
}
