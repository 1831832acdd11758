//! Demonstration windows: for every recorded step, the `obs_steps` observations up to it and
//! the `horizon` actions from it (padded by repeating the first or last step at the episode's
//! ends, as Diffusion Policy pads), batched as tensors with random-crop augmentation.

use candle_core::{Device, Tensor};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{ActionSpace, DiffusionConfig};
use crate::dataset::{DatasetSpec, EpisodeData};
use crate::error::{PolicyError, Result};
use crate::model::ObsBatch;
use crate::normalizer::MinMaxNormalizer;
use crate::rotation::ee_goal_to_policy;

/// One episode in training form.
#[derive(Debug, Clone)]
struct Episode {
    /// Per view (in the config's order), `steps * H * W * 3` bytes.
    images: Vec<Vec<u8>>,
    /// Normalised proprioception, `steps` rows.
    proprio: Vec<Vec<f32>>,
    /// Normalised actions in the config's action space, `steps` rows.
    actions: Vec<Vec<f32>>,
}

/// The demonstrations of a dataset, ready to batch.
#[derive(Debug, Clone)]
pub struct TrainingData {
    config: DiffusionConfig,
    episodes: Vec<Episode>,
    /// (episode, step) of every window.
    windows: Vec<(usize, usize)>,
    /// The proprioception normaliser fitted on the data.
    pub proprio_normalizer: MinMaxNormalizer,
    /// The action normaliser fitted on the data.
    pub action_normalizer: MinMaxNormalizer,
}

fn float_rows(values: &[f32], width: usize) -> Vec<Vec<f64>> {
    values.chunks_exact(width).map(|r| r.iter().map(|&v| v as f64).collect()).collect()
}

/// The actions of an episode in `space` (11-value ee_goal with 6-D rotation, or 12 joint values).
pub fn episode_actions(episode: &EpisodeData, space: ActionSpace) -> Vec<Vec<f64>> {
    match space {
        ActionSpace::EeGoal => float_rows(&episode.ee_goal, 9).iter().map(|a| ee_goal_to_policy(a).to_vec()).collect(),
        ActionSpace::JointVelocity => float_rows(&episode.joint_velocity, 12),
    }
}

impl TrainingData {
    /// Checks that the dataset suits `config` (cameras, image size) before any training, fits
    /// the normalisers and indexes the windows.
    pub fn new(config: &DiffusionConfig, spec: &DatasetSpec, episodes: &[EpisodeData]) -> Result<Self> {
        let mismatch = |field: &'static str, reason: String| PolicyError::Config { field, reason };
        if spec.image_size != [config.image_size, config.image_size] {
            return Err(mismatch(
                "image_size",
                format!(
                    "the config expects {0}x{0} images, the dataset has {1}x{2}",
                    config.image_size, spec.image_size[0], spec.image_size[1]
                ),
            ));
        }
        let view_index: Vec<usize> = config
            .views
            .iter()
            .map(|v| {
                spec.cameras.iter().position(|c| c == v).ok_or_else(|| {
                    mismatch("views", format!("view '{v}' is not among the dataset's cameras {:?}", spec.cameras))
                })
            })
            .collect::<Result<_>>()?;
        if episodes.is_empty() {
            return Err(PolicyError::Dataset("the dataset has no episodes".into()));
        }
        let proprio_rows: Vec<Vec<f64>> =
            episodes.iter().flat_map(|e| float_rows(&e.proprio, config.proprio_dim)).collect();
        let action_rows: Vec<Vec<f64>> =
            episodes.iter().flat_map(|e| episode_actions(e, config.action_space)).collect();
        let proprio_normalizer = MinMaxNormalizer::fit(proprio_rows.iter().map(Vec::as_slice))?;
        let action_normalizer = MinMaxNormalizer::fit(action_rows.iter().map(Vec::as_slice))?;
        let normalize = |n: &MinMaxNormalizer, rows: Vec<Vec<f64>>| -> Result<Vec<Vec<f32>>> {
            rows.iter().map(|r| Ok(n.normalize(r)?.iter().map(|&v| v as f32).collect())).collect()
        };
        let mut prepared = Vec::with_capacity(episodes.len());
        let mut windows = Vec::new();
        for (k, e) in episodes.iter().enumerate() {
            windows.extend((0..e.meta.steps).map(|t| (k, t)));
            prepared.push(Episode {
                images: view_index.iter().map(|&v| e.rgb[v].clone()).collect(),
                proprio: normalize(&proprio_normalizer, float_rows(&e.proprio, config.proprio_dim))?,
                actions: normalize(&action_normalizer, episode_actions(e, config.action_space))?,
            });
        }
        Ok(Self { config: config.clone(), episodes: prepared, windows, proprio_normalizer, action_normalizer })
    }

    /// Number of windows (recorded steps).
    pub fn len(&self) -> usize {
        self.windows.len()
    }

    /// Whether there are no windows.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// A batch of `indices` windows: observations (images cropped at random offsets drawn from
    /// `rng`, or centred when `rng` is None) and normalised actions `(B, H, A)`.
    pub fn batch(
        &self,
        indices: &[usize],
        rng: Option<&mut ChaCha8Rng>,
        device: &Device,
    ) -> Result<(ObsBatch, Tensor)> {
        let c = &self.config;
        let (size, crop, views) = (c.image_size, c.crop_size, c.views.len());
        let b = indices.len();
        let mut images = Vec::with_capacity(b * c.obs_steps * views * 3 * crop * crop);
        let mut proprio = Vec::with_capacity(b * c.obs_steps * c.proprio_dim);
        let mut actions = Vec::with_capacity(b * c.horizon * c.action_dim());
        let mut rng = rng;
        for &i in indices {
            let (e, t) = self.windows[i];
            let episode = &self.episodes[e];
            let steps = episode.proprio.len();
            let (oy, ox) = match rng.as_deref_mut() {
                Some(r) => (r.random_range(0..=size - crop), r.random_range(0..=size - crop)),
                None => ((size - crop) / 2, (size - crop) / 2),
            };
            for o in 0..c.obs_steps {
                let step = (t + o + 1).saturating_sub(c.obs_steps);
                for view in &episode.images {
                    crop_chw(
                        &view[step * size * size * 3..(step + 1) * size * size * 3],
                        size,
                        crop,
                        oy,
                        ox,
                        &mut images,
                    );
                }
                proprio.extend_from_slice(&episode.proprio[step]);
            }
            for h in 0..c.horizon {
                actions.extend_from_slice(&episode.actions[(t + h).min(steps - 1)]);
            }
        }
        let obs = ObsBatch {
            images: Tensor::from_vec(images, (b, c.obs_steps, views, 3, crop, crop), device)?,
            proprio: Tensor::from_vec(proprio, (b, c.obs_steps, c.proprio_dim), device)?,
        };
        Ok((obs, Tensor::from_vec(actions, (b, c.horizon, c.action_dim()), device)?))
    }
}

/// Appends the `crop x crop` window at (oy, ox) of an `size x size` HWC u8 image as CHW floats
/// in [0, 1].
pub fn crop_chw(image: &[u8], size: usize, crop: usize, oy: usize, ox: usize, out: &mut Vec<f32>) {
    for channel in 0..3 {
        for y in oy..oy + crop {
            let row = &image[(y * size + ox) * 3..(y * size + ox + crop) * 3];
            out.extend(row.chunks_exact(3).map(|p| p[channel] as f32 / 255.0));
        }
    }
}

impl From<candle_core::Error> for PolicyError {
    fn from(error: candle_core::Error) -> Self {
        PolicyError::Tensor(error.to_string())
    }
}
