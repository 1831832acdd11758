//! Diffusion Policy's 1-D conditional U-Net (Chi et al. 2023): residual convolution blocks over
//! the action sequence with FiLM conditioning on the observation features and the diffusion
//! step, downsampled and upsampled with skip connections.
//!
//! Inside, the sequences are channel-major, `(C, B, L)`, the layout the convolutions and
//! GroupNorm-SiLU produce and take (`conv`): each convolution then reads its input's
//! channels as contiguous planes, and no block transposes between them.

use candle_core::{Module, Result, Tensor};
use candle_nn::VarBuilder;

use super::linear::{Linear, linear};

use super::conv::{ConvSeq, conv_seq};
use super::norm::{GroupNorm, group_norm};

use super::activation::silu;
use super::denoiser::Denoiser;
use super::embedding::StepEmbedding;
use super::film::film;
use crate::config::DiffusionConfig;

/// Convolution, GroupNorm, SiLU.
#[derive(Debug, Clone)]
struct ConvBlock {
    conv: ConvSeq,
    norm: GroupNorm,
}

impl ConvBlock {
    fn new(input: usize, output: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            conv: conv_seq(input, output, 5, 1, vb.pp("conv"))?,
            norm: group_norm(groups, output, 1e-5, vb.pp("norm"))?,
        })
    }

    /// Channel-major `(C, B, L)` in and out.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.norm.silu_channel_major(&self.conv.forward_channel_major(x)?)
    }
}

/// Two conv blocks with FiLM (per-channel scale and bias from the condition) between them.
#[derive(Debug, Clone)]
struct ResidualBlock {
    first: ConvBlock,
    second: ConvBlock,
    film: Linear,
    skip: Option<ConvSeq>,
}

impl ResidualBlock {
    fn new(input: usize, output: usize, cond: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        let skip = if input != output { Some(conv_seq(input, output, 1, 1, vb.pp("skip"))?) } else { None };
        Ok(Self {
            first: ConvBlock::new(input, output, groups, vb.pp("first"))?,
            second: ConvBlock::new(output, output, groups, vb.pp("second"))?,
            film: linear(cond, 2 * output, vb.pp("film"))?,
            skip,
        })
    }

    /// Channel-major `(C, B, L)` in and out, conditioned on `(B, cond)`.
    fn forward(&self, x: &Tensor, cond: &Tensor) -> Result<Tensor> {
        let h = self.first.forward(x)?;
        // (B, 2 C): a scale and a shift per channel and sample
        let modulation = self.film.forward(&silu(cond)?)?;
        let h = self.second.forward(&film(&h, &modulation)?)?;
        let residual = match &self.skip {
            Some(skip) => skip.forward_channel_major(x)?,
            None => x.clone(),
        };
        h + residual
    }
}

/// The U-Net denoiser: predicts the noise of `(B, H, A)` noisy actions from a global condition.
#[derive(Debug, Clone)]
pub struct ConditionalUnet1d {
    step: StepEmbedding,
    down: Vec<(ResidualBlock, ResidualBlock, Option<ConvSeq>)>,
    middle: (ResidualBlock, ResidualBlock),
    up: Vec<(ResidualBlock, ResidualBlock, ConvSeq)>,
    out: ConvBlock,
    final_conv: ConvSeq,
}

impl ConditionalUnet1d {
    /// The U-Net of `config` conditioned on `global_cond` observation features.
    pub fn new(config: &DiffusionConfig, global_cond: usize, vb: VarBuilder) -> Result<Self> {
        let w = config.width;
        let groups = config.groups;
        let cond = global_cond + w;
        let levels: Vec<usize> = (0..config.denoiser_layers).map(|l| w << l).collect();
        let mut down = Vec::new();
        let mut input = config.action_dim();
        for (l, &channels) in levels.iter().enumerate() {
            let last = l + 1 == levels.len();
            let vb = vb.pp(format!("down{l}"));
            let sample = if last { None } else { Some(conv_seq(channels, channels, 3, 2, vb.pp("sample"))?) };
            down.push((
                ResidualBlock::new(input, channels, cond, groups, vb.pp("a"))?,
                ResidualBlock::new(channels, channels, cond, groups, vb.pp("b"))?,
                sample,
            ));
            input = channels;
        }
        let top = *levels.last().expect("at least one level");
        let middle = (
            ResidualBlock::new(top, top, cond, groups, vb.pp("mid_a"))?,
            ResidualBlock::new(top, top, cond, groups, vb.pp("mid_b"))?,
        );
        let mut up = Vec::new();
        for (l, pair) in levels.windows(2).enumerate().rev() {
            let (lower, upper) = (pair[0], pair[1]);
            let vb = vb.pp(format!("up{l}"));
            // nearest-neighbour doubling then a convolution: candle has no backward for
            // transposed 1-D convolutions
            let sample = conv_seq(lower, lower, 3, 1, vb.pp("sample"))?;
            up.push((
                ResidualBlock::new(2 * upper, lower, cond, groups, vb.pp("a"))?,
                ResidualBlock::new(lower, lower, cond, groups, vb.pp("b"))?,
                sample,
            ));
        }
        Ok(Self {
            step: StepEmbedding::new(w, vb.pp("step"))?,
            down,
            middle,
            up,
            out: ConvBlock::new(levels[0], levels[0], groups, vb.pp("out"))?,
            final_conv: conv_seq(levels[0], config.action_dim(), 1, 1, vb.pp("final"))?,
        })
    }

    /// The predicted noise `(B, H, A)` for noisy actions at steps `(B,)` given `(B, C)` features.
    pub fn forward(&self, noisy: &Tensor, steps: &Tensor, global_cond: &Tensor) -> Result<Tensor> {
        let cond = Tensor::cat(&[self.step.forward(steps)?, global_cond.clone()], 1)?;
        // (A, B, H): channel-major
        let mut x = noisy.permute((2, 0, 1))?.contiguous()?;
        let mut skips = Vec::new();
        for (a, b, sample) in &self.down {
            x = b.forward(&a.forward(&x, &cond)?, &cond)?;
            skips.push(x.clone());
            if let Some(sample) = sample {
                x = sample.forward_channel_major(&x)?;
            }
        }
        x = self.middle.1.forward(&self.middle.0.forward(&x, &cond)?, &cond)?;
        for (a, b, sample) in &self.up {
            // the deepest unused skip has x's resolution and channels (the first level's is
            // never used, as in Diffusion Policy)
            let skip = skips.pop().expect("one skip per level");
            x = b.forward(&a.forward(&Tensor::cat(&[x, skip], 0)?, &cond)?, &cond)?;
            let (channels, batch, length) = x.dims3()?;
            let doubled =
                x.unsqueeze(3)?.broadcast_as((channels, batch, length, 2))?.reshape((channels, batch, 2 * length))?;
            x = sample.forward_channel_major(&doubled)?;
        }
        let x = self.final_conv.forward_channel_major(&self.out.forward(&x)?)?;
        x.permute((1, 2, 0))?.contiguous()
    }
}

impl Denoiser for ConditionalUnet1d {
    fn condition(&self, tokens: Tensor) -> Result<Tensor> {
        // one global condition vector per sample: the tokens flattened
        tokens.flatten_from(1)
    }

    fn predict_noise(&self, noisy: &Tensor, steps: &Tensor, condition: &Tensor) -> Result<Tensor> {
        self.forward(noisy, steps, condition)
    }
}
