//! The trait every policy network's denoiser implements, and the one place that builds the
//! networks a config names. A new network is a module of `nets` with a type implementing
//! [`Denoiser`], a variant of [`Network`] and its arm in [`networks`].

use std::sync::Arc;

use candle_core::{Result, Tensor};
use candle_nn::VarBuilder;

use super::obs_encoder::ObsEncoder;
use super::transformer::CrossAttentionDenoiser;
use super::unet::ConditionalUnet1d;
use crate::config::{DiffusionConfig, Network};

/// A diffusion policy's denoiser: the noise of noisy action sequences, conditioned on the
/// observation encoder's tokens.
pub trait Denoiser: std::fmt::Debug + Send + Sync {
    /// The condition this denoiser takes, made from the encoder's `(B, N, W)` tokens (computed
    /// once per observation and reused over the sampling steps).
    fn condition(&self, tokens: Tensor) -> Result<Tensor>;

    /// The predicted noise `(B, H, A)` of `(B, H, A)` noisy actions at diffusion steps `(B,)`
    /// (f32) given `condition`.
    fn predict_noise(&self, noisy: &Tensor, steps: &Tensor, condition: &Tensor) -> Result<Tensor>;
}

/// The observation encoder and the denoiser of `config.network`, their weights under
/// `encoder` and `denoiser` in `vb`.
pub fn networks(config: &DiffusionConfig, vb: VarBuilder) -> Result<(ObsEncoder, Arc<dyn Denoiser>)> {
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
