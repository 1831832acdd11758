//! Demonstration windows: for every recorded step, the `obs_steps` observations up to it and
//! the `horizon` actions from it (padded by repeating the first or last step at the episode's
//! ends, as Diffusion Policy pads), batched as tensors with random-crop augmentation. With
//! `relative_to_tcp`, a window's `ee_goal` poses are taken relative to the TCP pose of its
//! latest observation. HoMeR's dense policy adds the mode scalar to each action.

use candle_core::{Device, Tensor};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{ActionSpace, DiffusionConfig};
use crate::dataset::keyposes::keypose_labels;
use crate::dataset::{DatasetSpec, EpisodeData};
use crate::error::{PolicyError, Result};
use crate::model::ObsBatch;
use crate::normalizer::MinMaxNormalizer;
use crate::rotation::{TcpPose, ee_goal_relative, ee_goal_to_policy};
use crate::train::Normalizers;

/// The 6-D rotation entries of a policy `ee_goal` vector.
const ROTATION_DIMS: std::ops::Range<usize> = 3..9;

/// One episode in training form.
#[derive(Debug, Clone)]
struct Episode {
    /// Per view (in the config's order), `steps * H * W * 3` bytes.
    images: Vec<Vec<u8>>,
    /// Normalised proprioception, `steps` rows.
    proprio: Vec<Vec<f32>>,
    /// Actions in the config's action space, `steps` rows.
    actions: Vec<Vec<f64>>,
    /// TCP pose of every step: the origin of relative `ee_goal` poses.
    tcp: Vec<TcpPose>,
}

impl Episode {
    fn steps(&self) -> usize {
        self.actions.len()
    }

    /// The `horizon` actions of the window at `t` (the last one repeated past the end), made
    /// relative to the TCP pose at `t` when `relative` is set.
    fn window_actions(&self, t: usize, horizon: usize, relative: bool) -> impl Iterator<Item = Vec<f64>> + '_ {
        (0..horizon).map(move |h| {
            let mut action = self.actions[(t + h).min(self.steps() - 1)].clone();
            if relative {
                ee_goal_relative(&mut action, &self.tcp[t]);
            }
            action
        })
    }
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

/// The actions of an episode as `config` predicts them: [`episode_actions`], each followed by
/// HoMeR's mode scalar when the config predicts it (an error names the episode when its phases
/// have no HoMeR mode).
pub fn policy_actions(episode: &EpisodeData, config: &DiffusionConfig) -> Result<Vec<Vec<f64>>> {
    let mut actions = episode_actions(episode, config.action_space);
    if config.mode_scalar {
        let labels = keypose_labels(episode).ok_or_else(|| PolicyError::Config {
            field: "mode_scalar",
            reason: format!(
                "episode seed {} of {} has phases {:?}, which have no HoMeR mode",
                episode.meta.seed, episode.meta.task, episode.meta.phases
            ),
        })?;
        for (action, label) in actions.iter_mut().zip(labels) {
            action.push(f64::from(label.mode.dense_target()));
        }
    }
    Ok(actions)
}

impl TrainingData {
    /// Checks that the dataset suits `config` (cameras, image size) before any training, fits
    /// the normalisers and indexes the windows.
    pub fn new(config: &DiffusionConfig, spec: &DatasetSpec, episodes: &[EpisodeData]) -> Result<Self> {
        Self::build(config, &[(spec, episodes)], None)
    }

    /// As [`TrainingData::new`] over several datasets (of several tasks, say) at once: one
    /// policy learns them all, with normalisers fitted on their union, or `normalizers` (those
    /// of the weights training starts from).
    pub fn from_datasets(
        config: &DiffusionConfig,
        datasets: &[(DatasetSpec, Vec<EpisodeData>)],
        normalizers: Option<&Normalizers>,
    ) -> Result<Self> {
        let borrowed: Vec<(&DatasetSpec, &[EpisodeData])> = datasets.iter().map(|(s, e)| (s, e.as_slice())).collect();
        Self::build(config, &borrowed, normalizers)
    }

    /// As [`TrainingData::new`], but normalised with a checkpoint's normalisers (to replay a
    /// checkpoint on any dataset).
    pub fn with_normalizers(
        config: &DiffusionConfig,
        spec: &DatasetSpec,
        episodes: &[EpisodeData],
        normalizers: &Normalizers,
    ) -> Result<Self> {
        Self::build(config, &[(spec, episodes)], Some(normalizers))
    }

    /// The indices of `config.views` among the cameras of a dataset that suits the config.
    fn view_index(config: &DiffusionConfig, spec: &DatasetSpec) -> Result<Vec<usize>> {
        let mismatch = |field: &'static str, reason: String| PolicyError::Config { field, reason };
        if spec.image_size != [config.image_size, config.image_size] {
            return Err(mismatch(
                "image_size",
                format!(
                    "the config expects {0}x{0} images, the {1} dataset has {2}x{3}",
                    config.image_size, spec.task, spec.image_size[0], spec.image_size[1]
                ),
            ));
        }
        if config.action_space == ActionSpace::JointVelocity && !spec.joint_velocity_relabelled {
            let executed_other = match (&spec.driver, spec.goal_noise > 0.0) {
                (Some(driver), _) => Some(format!("driven by '{driver}'")),
                (None, true) => Some(format!("collected with goal noise {} m", spec.goal_noise)),
                (None, false) => None,
            };
            if let Some(how) = executed_other {
                return Err(mismatch(
                    "action_space",
                    format!(
                        "the {} dataset was {how}: its joint_velocity labels follow the executed actions, not \
                         the demonstrator's (it was collected before they were relabelled); collect it \
                         again, or train joint_velocity policies on clean demonstrations",
                        spec.task
                    ),
                ));
            }
        }
        config
            .views
            .iter()
            .map(|v| {
                spec.cameras.iter().position(|c| c == v).ok_or_else(|| {
                    mismatch("views", format!("view '{v}' is not among the dataset's cameras {:?}", spec.cameras))
                })
            })
            .collect()
    }

    fn build(
        config: &DiffusionConfig,
        datasets: &[(&DatasetSpec, &[EpisodeData])],
        normalizers: Option<&Normalizers>,
    ) -> Result<Self> {
        let mut sources = Vec::new();
        for (spec, episodes) in datasets {
            let view_index = Self::view_index(config, spec)?;
            sources.extend(episodes.iter().map(|e| (e, view_index.clone())));
        }
        if sources.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        let proprio_normalizer = match normalizers {
            Some(n) => n.proprio.clone(),
            None => {
                let rows: Vec<Vec<f64>> =
                    sources.iter().flat_map(|(e, _)| float_rows(&e.proprio, config.proprio_dim)).collect();
                MinMaxNormalizer::fit(rows.iter().map(Vec::as_slice))?
            }
        };
        let mut prepared = Vec::with_capacity(sources.len());
        let mut windows = Vec::new();
        for (k, (e, view_index)) in sources.iter().enumerate() {
            windows.extend((0..e.meta.steps).map(|t| (k, t)));
            let proprio = float_rows(&e.proprio, config.proprio_dim);
            prepared.push(Episode {
                images: view_index.iter().map(|&v| e.rgb[v].clone()).collect(),
                tcp: proprio.iter().map(|p| std::array::from_fn(|d| p[d])).collect(),
                proprio: proprio
                    .iter()
                    .map(|r| Ok(proprio_normalizer.normalize(r)?.iter().map(|&v| v as f32).collect()))
                    .collect::<Result<_>>()?,
                actions: policy_actions(e, config)?,
            });
        }
        let relative = config.predicts_relative_poses();
        let action_normalizer = match normalizers {
            Some(n) => n.action.clone(),
            None => {
                let fitted = MinMaxNormalizer::fit(
                    windows
                        .iter()
                        .flat_map(|&(e, t)| prepared[e].window_actions(t, config.horizon, relative))
                        .collect::<Vec<_>>()
                        .iter()
                        .map(Vec::as_slice),
                )?;
                match config.action_space {
                    // 6-D rotation entries lie in [-1, 1] by construction
                    ActionSpace::EeGoal => fitted.with_fixed_range(ROTATION_DIMS, -1.0, 1.0),
                    ActionSpace::JointVelocity => fitted,
                }
            }
        };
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
        let relative = c.predicts_relative_poses();
        for &i in indices {
            let (e, t) = self.windows[i];
            let episode = &self.episodes[e];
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
            for action in episode.window_actions(t, c.horizon, relative) {
                actions.extend(self.action_normalizer.normalize(&action)?.iter().map(|&v| v as f32));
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
