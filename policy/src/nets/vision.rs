//! Per-view image encoder: strided 3x3 convolutions with GroupNorm (not BatchNorm, which EMA
//! breaks) and SiLU, then a spatial softmax (Diffusion Policy's pooling: each keypoint channel
//! becomes the expected image position under its softmax) and a linear map to the token width.
//! Strided convolutions stand in for max-pooling, whose backward candle supports only when the
//! kernel equals the stride. A global average pool would throw away where things are in the
//! image, which is what a policy needs most.

use candle_core::{Module, Result, Tensor};
use candle_nn::VarBuilder;

use super::conv::{Conv1x1, Conv3x3, conv1x1, conv3x3};
use super::linear::{Linear, linear};
use super::norm::{GroupNorm, group_norm};
use super::spatial_softmax::spatial_softmax;

/// One stage: a stride-2 convolution and a stride-1 convolution, each with GroupNorm and SiLU.
#[derive(Debug, Clone)]
struct Stage {
    down: Conv3x3,
    down_norm: GroupNorm,
    conv: Conv3x3,
    norm: GroupNorm,
}

impl Stage {
    fn new(input: usize, output: usize, groups: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            down: conv3x3(input, output, 2, vb.pp("down"))?,
            down_norm: group_norm(groups, output, 1e-5, vb.pp("down_norm"))?,
            conv: conv3x3(output, output, 1, vb.pp("conv"))?,
            norm: group_norm(groups, output, 1e-5, vb.pp("norm"))?,
        })
    }

    /// Channel-major `(C, B, H, W)` in and out.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let x = self.down_norm.silu_channel_major(&self.down.forward_channel_major(x)?)?;
        self.norm.silu_channel_major(&self.conv.forward_channel_major(&x)?)
    }
}

/// Images one pass of the encoder takes: a batch of more is encoded this many at a time (the
/// images are independent), so that each pass's activations and patch matrices stay in the
/// core's cache whatever the batch (32 images of the shipped configs' crops make a 1.8 MB
/// patch matrix for the first stage's second convolution; 64 and more ran slower per image).
const IMAGES_PER_PASS: usize = 32;

/// Encodes `(B, 3, H, W)` images with values in [0, 1] into `(B, width)` features.
#[derive(Debug, Clone)]
pub struct ViewEncoder {
    stages: Vec<Stage>,
    keypoints: Conv1x1,
    out: Linear,
}

impl ViewEncoder {
    /// An encoder with one stage per entry of `channels` and `keypoints` spatial-softmax
    /// keypoints.
    pub fn new(channels: &[usize], groups: usize, keypoints: usize, width: usize, vb: VarBuilder) -> Result<Self> {
        let mut stages = Vec::with_capacity(channels.len());
        let mut input = 3;
        for (k, &c) in channels.iter().enumerate() {
            stages.push(Stage::new(input, c, groups, vb.pp(format!("stage{k}")))?);
            input = c;
        }
        Ok(Self {
            stages,
            keypoints: conv1x1(input, keypoints, vb.pp("keypoints"))?,
            out: linear(2 * keypoints, width, vb.pp("out"))?,
        })
    }

    /// The features of a batch of images, `IMAGES_PER_PASS` or fewer at a time in passes of
    /// even size.
    pub fn forward(&self, images: &Tensor) -> Result<Tensor> {
        let n = images.dim(0)?;
        let passes = n.div_ceil(IMAGES_PER_PASS);
        if passes <= 1 {
            return self.forward_pass(images);
        }
        let size = n.div_ceil(passes);
        let features = (0..n)
            .step_by(size)
            .map(|start| self.forward_pass(&images.narrow(0, start, size.min(n - start))?))
            .collect::<Result<Vec<_>>>()?;
        Tensor::cat(&features, 0)
    }

    /// The features of images encoded in one pass.
    fn forward_pass(&self, images: &Tensor) -> Result<Tensor> {
        // channel-major inside (see `conv`): one matrix product per convolution
        let mut x = images.affine(2.0, -1.0)?.transpose(0, 1)?;
        for stage in &self.stages {
            x = stage.forward(&x)?;
        }
        // (B, 2 K): each keypoint's expected x, then each one's expected y
        let expected = spatial_softmax(&self.keypoints.forward_channel_major(&x)?)?;
        self.out.forward(&expected)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::test_support::assert_same_values_and_gradients;
    use candle_core::{DType, Device};
    use candle_nn::VarMap;

    /// The encoder over a whole batch in one pass, however large.
    struct OnePass<'a>(&'a ViewEncoder);

    impl Module for OnePass<'_> {
        fn forward(&self, images: &Tensor) -> Result<Tensor> {
            self.0.forward_pass(images)
        }
    }

    impl Module for ViewEncoder {
        fn forward(&self, images: &Tensor) -> Result<Tensor> {
            ViewEncoder::forward(self, images)
        }
    }

    #[test]
    fn a_batch_encoded_in_passes_matches_one_pass_in_values_and_gradients() {
        // 71 images: three passes of 24, 24 and 23; 32 and fewer: one pass
        for images in [71, 33, 32, 5] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
            let encoder = ViewEncoder::new(&[4, 8], 4, 6, 10, vb).unwrap();
            let what = format!("{images} images");
            assert_same_values_and_gradients(&varmap, &[images, 3, 12, 12], &encoder, &OnePass(&encoder), &what);
        }
    }
}
