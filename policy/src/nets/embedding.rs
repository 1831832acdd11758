//! The diffusion-step embedding: sinusoidal features of the step followed by an MLP.

use candle_core::{Device, Module, Result, Tensor};
use candle_nn::VarBuilder;

use super::activation::silu;
use super::linear::{Linear, linear};

/// Sinusoidal features `(B, width)` of diffusion steps `(B,)` (Vaswani et al.'s positional code).
pub fn sinusoidal(steps: &Tensor, width: usize, device: &Device) -> Result<Tensor> {
    let half = width / 2;
    let scale = (10_000f64).ln() / (half.max(2) - 1) as f64;
    let frequencies: Vec<f32> = (0..half).map(|i| (-(i as f64) * scale).exp() as f32).collect();
    let frequencies = Tensor::from_vec(frequencies, (1, half), device)?;
    let angles = steps.unsqueeze(1)?.broadcast_mul(&frequencies)?;
    Tensor::cat(&[angles.sin()?, angles.cos()?], 1)
}

/// Step embedding: sinusoidal features, linear, SiLU, linear.
#[derive(Debug, Clone)]
pub struct StepEmbedding {
    first: Linear,
    second: Linear,
    width: usize,
}

impl StepEmbedding {
    /// An embedding into `width` features.
    pub fn new(width: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            first: linear(width, 4 * width, vb.pp("first"))?,
            second: linear(4 * width, width, vb.pp("second"))?,
            width,
        })
    }

    /// `(B, width)` embeddings of `(B,)` f32 diffusion steps.
    pub fn forward(&self, steps: &Tensor) -> Result<Tensor> {
        let features = sinusoidal(steps, self.width, steps.device())?;
        self.second.forward(&silu(&self.first.forward(&features)?)?)
    }
}
