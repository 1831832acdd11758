//! `DiffusionConfig`: everything that defines a diffusion policy and its training, with
//! documented defaults, validated before use and saved as `config.json` with each checkpoint.

use crate::ema::EmaSchedule;
use crate::error::{PolicyError, Result};
use crate::rotation::EE_GOAL_DIM;

/// The denoising network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Network {
    /// M4Diffuser: a transformer encoder fuses view and proprio tokens into h; the denoiser
    /// attends to h by cross-attention.
    Transformer,
    /// Diffusion Policy's 1-D conditional U-Net over the action sequence (FiLM conditioning).
    Unet,
}

/// What the policy predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSpace {
    /// TCP position, 6-D rotation, gripper and camera pan in the world frame (11 values),
    /// executed by a whole-body controller.
    EeGoal,
    /// Base twist, arm joint velocities, gripper and camera pan rate (12 values).
    JointVelocity,
}

impl ActionSpace {
    /// Values per action.
    pub fn dim(self) -> usize {
        match self {
            ActionSpace::EeGoal => EE_GOAL_DIM,
            ActionSpace::JointVelocity => 12,
        }
    }
}

/// A diffusion policy and its training.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiffusionConfig {
    /// Denoiser. Default transformer.
    pub network: Network,
    /// Action space. Default ee_goal.
    pub action_space: ActionSpace,
    /// Camera views, in order. Default wrist, front, rear.
    pub views: Vec<String>,
    /// Side of the square images the policy sees after cropping (px). Default 84.
    pub crop_size: usize,
    /// Side of the recorded images (px). Default 96.
    pub image_size: usize,
    /// Proprioception values per observation. Default 19.
    pub proprio_dim: usize,
    /// Predicted action sequence length. Default 16.
    pub horizon: usize,
    /// Observations the policy conditions on. Default 2.
    pub obs_steps: usize,
    /// Actions executed from each predicted chunk. Default 8.
    pub action_steps: usize,
    /// Width of the token and feature space. Default 128.
    pub width: usize,
    /// Transformer encoder layers (transformer network). Default 2.
    pub encoder_layers: usize,
    /// Denoiser layers (transformer network) or U-Net levels. Default 2.
    pub denoiser_layers: usize,
    /// Attention heads. Default 4.
    pub heads: usize,
    /// Channels of the per-view conv encoder's stages. Default [16, 32, 64].
    pub encoder_channels: Vec<usize>,
    /// GroupNorm groups of the conv encoder. Default 8.
    pub groups: usize,
    /// Spatial-softmax keypoints per view. Default 32.
    pub keypoints: usize,
    /// Predict `ee_goal` poses relative to the TCP pose of the latest observation (position
    /// offsets in world axes, rotations in the TCP frame), turned back into world-frame goals
    /// before execution: the offsets span centimetres to decimetres where world positions span
    /// the room and headings the full circle, so the normalised targets are far finer. Ignored
    /// for `joint_velocity`. Default true.
    pub relative_to_tcp: bool,
    /// Predict one more action value, HoMeR's mode scalar: 0 in the demonstration's keypose
    /// segments, 1 in its dense ones, 2 at its end (`dataset::keyposes`), read by HoMeR's
    /// switching rule. `ee_goal` only. Default false.
    pub mode_scalar: bool,
    /// Training diffusion steps. Default 100.
    pub diffusion_steps: usize,
    /// DDIM steps at inference. Default 10.
    pub inference_steps: usize,
    /// Clip predicted clean actions to [-1, 1]. Default true.
    pub clip_sample: bool,
    /// Peak learning rate. Default 1e-4.
    pub learning_rate: f64,
    /// AdamW weight decay. Default 1e-3.
    pub weight_decay: f64,
    /// Linear warm-up steps before the cosine decay. Default 100.
    pub warmup_steps: usize,
    /// Optimiser steps. Default 2000.
    pub train_steps: usize,
    /// Batch size. Default 32.
    pub batch_size: usize,
    /// EMA of the weights. Default Diffusion Policy's.
    pub ema: EmaSchedule,
    /// Seed of initialisation, batching, augmentation and noise. Default 0.
    pub seed: u64,
}

impl Default for DiffusionConfig {
    fn default() -> Self {
        Self {
            network: Network::Transformer,
            action_space: ActionSpace::EeGoal,
            views: ["wrist", "front", "rear"].map(String::from).to_vec(),
            crop_size: 84,
            image_size: 96,
            proprio_dim: 19,
            horizon: 16,
            obs_steps: 2,
            action_steps: 8,
            width: 128,
            encoder_layers: 2,
            denoiser_layers: 2,
            heads: 4,
            encoder_channels: vec![16, 32, 64],
            groups: 8,
            keypoints: 32,
            relative_to_tcp: true,
            mode_scalar: false,
            diffusion_steps: 100,
            inference_steps: 10,
            clip_sample: true,
            learning_rate: 1e-4,
            weight_decay: 1e-3,
            warmup_steps: 100,
            train_steps: 2000,
            batch_size: 32,
            ema: EmaSchedule::default(),
            seed: 0,
        }
    }
}

fn bad(field: &'static str, reason: impl Into<String>) -> PolicyError {
    PolicyError::Config { field, reason: reason.into() }
}

impl DiffusionConfig {
    /// Values per action: the action space's, and the mode scalar if predicted.
    pub fn action_dim(&self) -> usize {
        self.action_space.dim() + usize::from(self.mode_scalar)
    }

    /// Whether `ee_goal` poses are predicted relative to the latest TCP pose.
    pub fn predicts_relative_poses(&self) -> bool {
        self.relative_to_tcp && self.action_space == ActionSpace::EeGoal
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        if self.views.is_empty() {
            return Err(bad("views", "at least one camera view is needed"));
        }
        if self.crop_size == 0 || self.crop_size > self.image_size {
            return Err(bad(
                "crop_size",
                format!("{} must be in 1..={} (image_size)", self.crop_size, self.image_size),
            ));
        }
        for (field, value) in [
            ("proprio_dim", self.proprio_dim),
            ("horizon", self.horizon),
            ("obs_steps", self.obs_steps),
            ("action_steps", self.action_steps),
            ("width", self.width),
            ("encoder_layers", self.encoder_layers),
            ("denoiser_layers", self.denoiser_layers),
            ("heads", self.heads),
            ("groups", self.groups),
            ("keypoints", self.keypoints),
            ("diffusion_steps", self.diffusion_steps),
            ("inference_steps", self.inference_steps),
            ("train_steps", self.train_steps),
            ("batch_size", self.batch_size),
        ] {
            if value == 0 {
                return Err(bad(field, "must be at least 1"));
            }
        }
        // sizes past these would only exhaust memory (a batch of 10^9 aborted on an 18 TB
        // allocation): refused before anything is allocated
        for (field, value, max) in [
            ("batch_size", self.batch_size, 65_536),
            ("image_size", self.image_size, 1_024),
            ("horizon", self.horizon, 1_024),
            ("width", self.width, 8_192),
            ("train_steps", self.train_steps, 1 << 32),
        ] {
            if value > max {
                return Err(bad(field, format!("must be at most {max}, got {value}")));
            }
        }
        if self.action_steps > self.horizon || self.obs_steps > self.horizon {
            return Err(bad(
                "action_steps",
                format!("obs_steps and action_steps must not exceed horizon {}", self.horizon),
            ));
        }
        if !self.width.is_multiple_of(self.heads) {
            return Err(bad("heads", format!("width {} must be divisible by heads {}", self.width, self.heads)));
        }
        if self.encoder_channels.is_empty() || self.encoder_channels.iter().any(|&c| c == 0 || c % self.groups != 0) {
            return Err(bad("encoder_channels", format!("each must be a positive multiple of groups {}", self.groups)));
        }
        if self.inference_steps > self.diffusion_steps {
            return Err(bad("inference_steps", format!("must not exceed diffusion_steps {}", self.diffusion_steps)));
        }
        let halvings = self.denoiser_layers - 1;
        if self.network == Network::Unet && !self.horizon.is_multiple_of(1 << halvings) {
            return Err(bad(
                "horizon",
                format!("the U-Net halves it {halvings} times: it must be divisible by {}", 1 << halvings),
            ));
        }
        if self.mode_scalar && self.action_space != ActionSpace::EeGoal {
            return Err(bad("mode_scalar", "HoMeR's mode scalar goes with the ee_goal action space only"));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(bad("learning_rate", "must be positive"));
        }
        Ok(())
    }

    /// Reads and validates a config file (JSON or TOML by extension).
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let config: Self = read_config_file(path)?;
        config.validate()?;
        Ok(config)
    }
}

/// Reads a config file, TOML by its extension and JSON otherwise (not validated).
pub(crate) fn read_config_file<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T> {
    let file = |reason: String| PolicyError::File { path: path.to_owned(), reason };
    let text = std::fs::read_to_string(path).map_err(PolicyError::io(path, "read"))?;
    if path.extension().is_some_and(|e| e == "toml") {
        toml::from_str(&text).map_err(|e| file(e.to_string()))
    } else {
        serde_json::from_str(&text).map_err(|e| file(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_fields_are_named() {
        DiffusionConfig::default().validate().unwrap();
        let cases: [(DiffusionConfig, &str); 6] = [
            (DiffusionConfig { heads: 3, ..Default::default() }, "heads"),
            (DiffusionConfig { batch_size: 1_000_000_000, ..Default::default() }, "batch_size"),
            (DiffusionConfig { crop_size: 120, ..Default::default() }, "crop_size"),
            (DiffusionConfig { action_steps: 32, ..Default::default() }, "action_steps"),
            (DiffusionConfig { views: vec![], ..Default::default() }, "views"),
            (
                DiffusionConfig { mode_scalar: true, action_space: ActionSpace::JointVelocity, ..Default::default() },
                "mode_scalar",
            ),
        ];
        for (config, field) in cases {
            let error = config.validate().unwrap_err().to_string();
            assert!(error.contains(field), "{error}");
        }
        let json = serde_json::to_string(&DiffusionConfig::default()).unwrap();
        assert_eq!(serde_json::from_str::<DiffusionConfig>(&json).unwrap(), DiffusionConfig::default());
        assert!(serde_json::from_str::<DiffusionConfig>(r#"{"widht": 3}"#).is_err());
    }
}
