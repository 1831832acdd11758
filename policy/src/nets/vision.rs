//! Per-view image encoder: strided 3x3 convolutions with GroupNorm (not BatchNorm, which EMA
//! breaks) and SiLU, then a global average pool and a linear map to the token width. Strided
//! convolutions stand in for max-pooling, whose backward candle supports only when the kernel
//! equals the stride.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, GroupNorm, Linear, VarBuilder, conv2d, group_norm, linear};

/// One stage: a stride-2 convolution and a stride-1 convolution, each with GroupNorm and SiLU.
#[derive(Debug, Clone)]
struct Stage {
    down: Conv2d,
    down_norm: GroupNorm,
    conv: Conv2d,
    norm: GroupNorm,
}

impl Stage {
    fn new(input: usize, output: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        let strided = Conv2dConfig { stride: 2, padding: 1, ..Default::default() };
        let same = Conv2dConfig { padding: 1, ..Default::default() };
        Ok(Self {
            down: conv2d(input, output, 3, strided, vb.pp("down"))?,
            down_norm: group_norm(groups, output, 1e-5, vb.pp("down_norm"))?,
            conv: conv2d(output, output, 3, same, vb.pp("conv"))?,
            norm: group_norm(groups, output, 1e-5, vb.pp("norm"))?,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let x = self.down_norm.forward(&self.down.forward(x)?)?.silu()?;
        self.norm.forward(&self.conv.forward(&x)?)?.silu()
    }
}

/// Encodes `(B, 3, H, W)` images with values in [0, 1] into `(B, width)` features.
#[derive(Debug, Clone)]
pub struct ViewEncoder {
    stages: Vec<Stage>,
    out: Linear,
}

impl ViewEncoder {
    /// An encoder with one stage per entry of `channels`.
    pub fn new(channels: &[usize], groups: usize, width: usize, vb: VarBuilder) -> Result<Self> {
        let mut stages = Vec::with_capacity(channels.len());
        let mut input = 3;
        for (k, &c) in channels.iter().enumerate() {
            stages.push(Stage::new(input, c, groups, vb.pp(format!("stage{k}")))?);
            input = c;
        }
        Ok(Self { stages, out: linear(input, width, vb.pp("out"))? })
    }

    /// The features of a batch of images.
    pub fn forward(&self, images: &Tensor) -> Result<Tensor> {
        let mut x = ((images * 2.0)? - 1.0)?;
        for stage in &self.stages {
            x = stage.forward(&x)?;
        }
        let pooled = x.mean(3)?.mean(2)?;
        self.out.forward(&pooled)
    }
}
