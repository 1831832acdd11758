//! M4Diffuser's cross-attention transformer denoiser (Sec. III-B): view and proprio tokens are
//! fused by the observation encoder's transformer layers into h; the noisy action tokens, with
//! the diffusion step as an extra token, attend to h.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

use super::attention::Block;
use super::denoiser::Denoiser;
use super::embedding::StepEmbedding;
use super::linear::{Linear, linear};
use super::norm::{LayerNorm, layer_norm};
use crate::config::DiffusionConfig;

/// The cross-attention denoiser: predicts the noise of `(B, H, A)` noisy actions.
#[derive(Debug, Clone)]
pub struct CrossAttentionDenoiser {
    action_in: Linear,
    step: StepEmbedding,
    position: Tensor,
    blocks: Vec<Block>,
    norm: LayerNorm,
    action_out: Linear,
}

impl CrossAttentionDenoiser {
    /// The denoiser of `config`.
    pub fn new(config: &DiffusionConfig, vb: VarBuilder) -> Result<Self> {
        let w = config.width;
        Ok(Self {
            action_in: linear(config.action_dim(), w, vb.pp("action_in"))?,
            step: StepEmbedding::new(w, vb.pp("step"))?,
            position: vb.get_with_hints(
                (1, config.horizon + 1, w),
                "position",
                Init::Randn { mean: 0.0, stdev: 0.02 },
            )?,
            blocks: (0..config.denoiser_layers)
                .map(|l| Block::new(w, config.heads, true, vb.pp(format!("block{l}"))))
                .collect::<Result<_>>()?,
            norm: layer_norm(w, 1e-5, vb.pp("norm"))?,
            action_out: linear(w, config.action_dim(), vb.pp("action_out"))?,
        })
    }

    /// The predicted noise `(B, H, A)` for noisy actions at diffusion steps `(B,)` given the
    /// observation tokens `h`.
    pub fn forward(&self, noisy: &Tensor, steps: &Tensor, h: &Tensor) -> Result<Tensor> {
        let (_, horizon, _) = noisy.dims3()?;
        let actions = self.action_in.forward(noisy)?;
        let step = self.step.forward(steps)?.unsqueeze(1)?;
        let mut x = Tensor::cat(&[step, actions], 1)?.broadcast_add(&self.position)?;
        for block in &self.blocks {
            x = block.forward(&x, Some(h))?;
        }
        self.action_out.forward(&self.norm.forward(&x.narrow(1, 1, horizon)?)?)
    }
}

impl Denoiser for CrossAttentionDenoiser {
    fn condition(&self, tokens: Tensor) -> Result<Tensor> {
        // attended to as they are
        Ok(tokens)
    }

    fn predict_noise(&self, noisy: &Tensor, steps: &Tensor, condition: &Tensor) -> Result<Tensor> {
        self.forward(noisy, steps, condition)
    }
}
