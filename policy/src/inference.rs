//! `DiffusionPolicy`: a trained checkpoint acting in closed loop. It keeps the last `obs_steps`
//! observations, samples an action chunk by DDIM when its queue of actions runs out and
//! executes the first `action_steps` of it (Diffusion Policy's receding horizon). It sees plain
//! images and vectors, so any environment front end can drive it.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;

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

/// A trained policy acting from camera images and proprioception only. Policies made by
/// [`DiffusionPolicy::share`] hold the same weights, and [`DiffusionPolicy::act_together`] samples
/// their chunks as one batch.
pub struct DiffusionPolicy {
    checkpoint: Arc<Checkpoint>,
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
        let checkpoint = Arc::new(Checkpoint::load(dir, &device)?);
        Ok(Self::over(checkpoint, device))
    }

    fn over(checkpoint: Arc<Checkpoint>, device: Device) -> Self {
        Self {
            checkpoint,
            history: VecDeque::new(),
            actions: VecDeque::new(),
            mode_scalar: None,
            rng: ChaCha8Rng::seed_from_u64(0),
            device,
        }
    }

    /// A policy over the same weights as this one, with an episode of its own (as [`load`]ed
    /// afresh, without reading the files again).
    ///
    /// [`load`]: DiffusionPolicy::load
    pub fn share(&self) -> Self {
        Self::over(Arc::clone(&self.checkpoint), self.device.clone())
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
        let mut actions = Self::act_together(&mut [self], &[input])?;
        Ok(actions.pop().expect("one action for one policy"))
    }

    /// The next action of each of `policies` for its own input, each exactly what its
    /// [`act`](DiffusionPolicy::act) would return alone (the same bits: its own noise stream,
    /// and the networks compute a batch's members as they do one), with the chunks of all that
    /// need one sampled in one batch. The policies must [`share`](DiffusionPolicy::share) one
    /// checkpoint. An input of the wrong shape is an error that leaves every history as it
    /// was.
    pub fn act_together(policies: &mut [&mut DiffusionPolicy], inputs: &[PolicyInput]) -> Result<Vec<Vec<f64>>> {
        if policies.len() != inputs.len() {
            return Err(PolicyError::Shape {
                what: "inputs (one per policy)".into(),
                expected: policies.len(),
                got: inputs.len(),
            });
        }
        let Some(first) = policies.first() else { return Ok(Vec::new()) };
        if let Some(k) = policies.iter().position(|p| !Arc::ptr_eq(&p.checkpoint, &first.checkpoint)) {
            return Err(PolicyError::Batch(format!(
                "policy {k} holds other weights than policy 0: only policies made by `share` act together"
            )));
        }
        let frames = policies.iter().zip(inputs).map(|(p, &input)| p.frame(input)).collect::<Result<Vec<_>>>()?;
        for (policy, frame) in policies.iter_mut().zip(frames) {
            policy.observe(frame);
        }
        let mut planning: Vec<&mut DiffusionPolicy> =
            policies.iter_mut().filter(|p| p.actions.is_empty()).map(|p| &mut **p).collect();
        if !planning.is_empty() {
            Self::plan(&mut planning)?;
        }
        policies
            .iter_mut()
            .map(|policy| {
                let (action, mode) = policy.actions.pop_front().ok_or(PolicyError::NoActions)?;
                policy.mode_scalar = mode;
                Ok(action)
            })
            .collect()
    }

    /// Adds `frame` to the history, which keeps the last `obs_steps` (before it fills, the
    /// first observation stands in for the missing ones).
    fn observe(&mut self, frame: Frame) {
        let steps = self.config().obs_steps;
        while self.history.len() + 1 < steps {
            self.history.push_back(frame.clone());
        }
        self.history.push_back(frame);
        while self.history.len() > steps {
            self.history.pop_front();
        }
    }

    /// HoMeR's mode scalar that came with the last action [`DiffusionPolicy::act`] returned
    /// (None before the first, or when the config predicts none).
    pub fn mode_scalar(&self) -> Option<f64> {
        self.mode_scalar
    }

    /// Samples a chunk for each of `policies` (of one checkpoint) from its history, in one
    /// batch, and queues the first `action_steps` actions of each.
    fn plan(policies: &mut [&mut DiffusionPolicy]) -> Result<()> {
        let checkpoint = Arc::clone(&policies[0].checkpoint);
        let c = &checkpoint.config;
        let (b, t, crop) = (policies.len(), c.obs_steps, c.crop_size);
        let mut images = Vec::with_capacity(b * t * c.views.len() * 3 * crop * crop);
        let mut proprio = Vec::with_capacity(b * t * c.proprio_dim);
        let mut noise = Vec::with_capacity(b * c.horizon * c.action_dim());
        for policy in policies.iter_mut() {
            images.extend(policy.history.iter().flat_map(|f| f.images.iter().copied()));
            proprio.extend(policy.history.iter().flat_map(|f| f.proprio.iter().copied()));
            let rng = &mut policy.rng;
            noise.extend((0..c.horizon * c.action_dim()).map(|_| -> f32 { StandardNormal.sample(rng) }));
        }
        let device = &policies[0].device;
        let obs = ObsBatch {
            images: Tensor::from_vec(images, (b, t, c.views.len(), 3, crop, crop), device)?,
            proprio: Tensor::from_vec(proprio, (b, t, c.proprio_dim), device)?,
        };
        let noise = Tensor::from_vec(noise, (b, c.horizon, c.action_dim()), device)?;
        let sampled: Vec<f32> = checkpoint.model.sample_ddim(&obs, &noise)?.flatten_all()?.to_vec1()?;
        for (policy, chunk) in policies.iter_mut().zip(sampled.chunks_exact(c.horizon * c.action_dim())) {
            let tcp = policy.history.back().map(|f| f.tcp).expect("act_together observes before planning");
            for row in chunk.chunks_exact(c.action_dim()).take(c.action_steps) {
                let row: Vec<f64> = row.iter().map(|&v| v as f64).collect();
                let mut values = checkpoint.normalizers.action.denormalize(&row)?;
                if c.predicts_relative_poses() {
                    ee_goal_absolute(&mut values, &tcp);
                }
                let mode = c.mode_scalar.then(|| values[c.action_space.dim()]);
                let action = match c.action_space {
                    ActionSpace::EeGoal => ee_goal_from_policy(&values).to_vec(),
                    ActionSpace::JointVelocity => values,
                };
                policy.actions.push_back((action, mode));
            }
        }
        Ok(())
    }
}
