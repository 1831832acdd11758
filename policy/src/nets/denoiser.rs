//! The trait every policy network's denoiser implements. A new network is a module of `nets`
//! with a type implementing [`Denoiser`], a variant of [`crate::config::Network`] and its arm in
//! `model.rs`'s `networks`, the one place that builds what a config names.

use candle_core::{Result, Tensor};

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
