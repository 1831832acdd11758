//! `DiffusionModel`: the observation encoder and the denoiser of a config, the DDPM training
//! loss (noise prediction) and DDIM / DDPM sampling of action sequences.

use std::sync::Arc;

use candle_core::{DType, Device, Result, Tensor};
use candle_nn::VarBuilder;

use crate::config::{DiffusionConfig, Network};
use crate::nets::denoiser::Denoiser;
use crate::nets::obs_encoder::ObsEncoder;
use crate::nets::transformer::CrossAttentionDenoiser;
use crate::nets::unet::ConditionalUnet1d;
use crate::scheduler::NoiseSchedule;

/// A diffusion policy's networks and noise schedule.
#[derive(Debug, Clone)]
pub struct DiffusionModel {
    config: DiffusionConfig,
    encoder: ObsEncoder,
    denoiser: Arc<dyn Denoiser>,
    schedule: NoiseSchedule,
}

/// A batch of observation histories: images `(B, T, V, 3, H, W)` in [0, 1] and normalised
/// proprioception `(B, T, P)`.
#[derive(Debug, Clone)]
pub struct ObsBatch {
    /// Camera images.
    pub images: Tensor,
    /// Proprioception.
    pub proprio: Tensor,
}

impl DiffusionModel {
    /// The networks of a validated `config`, their weights in `vb`.
    pub fn new(config: &DiffusionConfig, vb: VarBuilder) -> crate::error::Result<Self> {
        let schedule = NoiseSchedule::squaredcos_cap_v2(config.diffusion_steps)?;
        let (encoder, denoiser) = networks(config, vb)?;
        Ok(Self { config: config.clone(), encoder, denoiser, schedule })
    }

    /// The config.
    pub fn config(&self) -> &DiffusionConfig {
        &self.config
    }

    /// The noise schedule.
    pub fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    /// The observation condition: tokens for the transformer, flattened features for the U-Net.
    pub fn condition(&self, obs: &ObsBatch) -> Result<Tensor> {
        self.denoiser.condition(self.encoder.forward(&obs.images, &obs.proprio)?)
    }

    /// The predicted noise of `(B, H, A)` noisy actions at diffusion steps `(B,)` (f32).
    pub fn predict_noise(&self, noisy: &Tensor, steps: &Tensor, condition: &Tensor) -> Result<Tensor> {
        self.denoiser.predict_noise(noisy, steps, condition)
    }

    /// The DDPM training loss: mean squared error of the predicted noise for normalised actions
    /// `(B, H, A)` noised at diffusion steps `steps` with `noise`.
    pub fn loss(&self, obs: &ObsBatch, actions: &Tensor, steps: &[usize], noise: &Tensor) -> Result<Tensor> {
        let device = actions.device();
        let b = steps.len();
        let (a, s): (Vec<f32>, Vec<f32>) = steps
            .iter()
            .map(|&t| {
                let (a, s) = self.schedule.noise_coefficients(t);
                (a as f32, s as f32)
            })
            .unzip();
        let a = Tensor::from_vec(a, (b, 1, 1), device)?;
        let s = Tensor::from_vec(s, (b, 1, 1), device)?;
        let noisy = (actions.broadcast_mul(&a)? + noise.broadcast_mul(&s)?)?;
        let t = Tensor::from_vec(steps.iter().map(|&t| t as f32).collect::<Vec<_>>(), b, device)?;
        let predicted = self.predict_noise(&noisy, &t, &self.condition(obs)?)?;
        (predicted - noise)?.sqr()?.mean_all()
    }

    /// Samples `(B, H, A)` normalised action sequences by DDIM (eta = 0) with the config's
    /// inference steps, starting from `initial` noise.
    pub fn sample_ddim(&self, obs: &ObsBatch, initial: &Tensor) -> crate::error::Result<Tensor> {
        let condition = self.condition(obs)?;
        let timesteps = self.schedule.ddim_timesteps(self.config.inference_steps)?;
        let shape = initial.dims().to_vec();
        let b = shape[0];
        let device = initial.device();
        let mut x: Vec<f32> = initial.flatten_all()?.to_vec1()?;
        for (k, &t) in timesteps.iter().enumerate() {
            let xt = Tensor::from_vec(x.clone(), shape.as_slice(), device)?;
            let steps = Tensor::full(t as f32, b, device)?;
            let eps: Vec<f32> = self.predict_noise(&xt, &steps, &condition)?.flatten_all()?.to_vec1()?;
            x = self.schedule.ddim_step(&x, &eps, t, timesteps.get(k + 1).copied(), self.config.clip_sample);
        }
        Ok(Tensor::from_vec(x, shape.as_slice(), device)?)
    }
}

/// Zeros of an observation batch's shape, for tests and warm-up.
pub fn blank_obs(config: &DiffusionConfig, batch: usize, device: &Device) -> Result<ObsBatch> {
    let s = config.crop_size;
    Ok(ObsBatch {
        images: Tensor::zeros((batch, config.obs_steps, config.views.len(), 3, s, s), DType::F32, device)?,
        proprio: Tensor::zeros((batch, config.obs_steps, config.proprio_dim), DType::F32, device)?,
    })
}

/// The observation encoder and the denoiser of `config.network`, their weights under
/// `encoder` and `denoiser` in `vb`.
fn networks(config: &DiffusionConfig, vb: VarBuilder) -> Result<(ObsEncoder, Arc<dyn Denoiser>)> {
    let tokens = config.obs_steps * (config.views.len() + 1);
    Ok(match config.network {
        Network::Transformer => (
            ObsEncoder::new(config, true, vb.pp("encoder"))?,
            Arc::new(CrossAttentionDenoiser::new(config, vb.pp("denoiser"))?),
        ),
        Network::Unet => (
            ObsEncoder::new(config, false, vb.pp("encoder"))?,
            Arc::new(ConditionalUnet1d::new(config, tokens * config.width, vb.pp("denoiser"))?),
        ),
    })
}
