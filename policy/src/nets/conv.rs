//! Convolutions as patch extraction and one matrix product: 3x3 over images, odd-width
//! kernels over action sequences and 1x1 projections. The patches are one im2col op with its
//! adjoint as gradient (`patches`), and the products run on the GEMM kernels in both
//! directions, so the backward pass does not go through candle's convolution kernels (whose
//! 1-D backward left the U-Net unable to fit). Weights keep
//! `conv1d`/`conv2d`'s names, shapes and init.
//!
//! The patches are laid out channel-major, `(C * k, B * L)`, so that the whole batch is one
//! `(O, C * k) x (C * k, B * L)` product and the bias broadcasts over the trailing axis. A
//! batched product against a broadcast kernel (and a bias broadcast over the batch) would
//! have the backward pass sum gradients over a leading axis, which candle's CPU backend does
//! element by element with index arithmetic: that took about 40 % of a training step.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

use super::patches::{PatchGeometry, patches};
use super::product::product;

/// `(O, K) x (K, N) + bias` for channel-major `columns`: `(O, N)`.
fn project(weight: &Tensor, bias: &Tensor, columns: &Tensor) -> Result<Tensor> {
    let o = bias.dim(0)?;
    product(&weight.reshape((o, ()))?, columns)?.broadcast_add(&bias.reshape((o, 1))?)
}

/// Kaiming-normal weights of `shape` and a uniform bias of `fan_in`, as candle-nn's
/// convolutions initialise them.
fn conv_parameters(shape: &[usize], fan_in: usize, vb: VarBuilder) -> Result<(Tensor, Tensor)> {
    let weight = vb.get_with_hints(shape, "weight", candle_nn::init::DEFAULT_KAIMING_NORMAL)?;
    let bound = 1.0 / (fan_in as f64).sqrt();
    let bias = vb.get_with_hints(shape[0], "bias", Init::Uniform { lo: -bound, up: bound })?;
    Ok((weight, bias))
}

/// A 3x3 convolution with padding 1 and stride 1 or 2.
#[derive(Debug, Clone)]
pub struct Conv3x3 {
    weight: Tensor,
    bias: Tensor,
    stride: usize,
}

/// A 3x3 convolution from `input` to `output` channels, its weights in `vb`.
pub fn conv3x3(input: usize, output: usize, stride: usize, vb: VarBuilder) -> Result<Conv3x3> {
    let (weight, bias) = conv_parameters(&[output, input, 3, 3], input, vb)?;
    Ok(Conv3x3 { weight, bias, stride })
}

impl Conv3x3 {
    /// Channel-major images `(C, B, H, W)` to `(O, B, ceil(H / s), ceil(W / s))`.
    pub fn forward_channel_major(&self, x: &Tensor) -> Result<Tensor> {
        let (_, b, h, w) = x.dims4()?;
        let s = self.stride;
        let (ho, wo) = ((h - 1) / s + 1, (w - 1) / s + 1);
        let columns = patches(x, PatchGeometry { kh: 3, kw: 3, stride: s })?;
        project(&self.weight, &self.bias, &columns)?.reshape(((), b, ho, wo))
    }
}

impl Module for Conv3x3 {
    /// `(B, C, H, W)` to `(B, O, ceil(H / s), ceil(W / s))`.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_channel_major(&x.transpose(0, 1)?)?.transpose(0, 1)
    }
}

/// A 1x1 convolution over channel-major images: a per-pixel linear map of the channels.
#[derive(Debug, Clone)]
pub struct Conv1x1 {
    weight: Tensor,
    bias: Tensor,
}

/// A 1x1 convolution from `input` to `output` channels, its weights in `vb` (shaped as
/// `conv2d`'s).
pub fn conv1x1(input: usize, output: usize, vb: VarBuilder) -> Result<Conv1x1> {
    let (weight, bias) = conv_parameters(&[output, input, 1, 1], input, vb)?;
    Ok(Conv1x1 { weight, bias })
}

impl Conv1x1 {
    /// `(C, B, H, W)` to `(O, B, H, W)`.
    pub fn forward_channel_major(&self, x: &Tensor) -> Result<Tensor> {
        let (c, b, h, w) = x.dims4()?;
        project(&self.weight, &self.bias, &x.reshape((c, b * h * w))?)?.reshape(((), b, h, w))
    }
}

/// A 1-D convolution over `(B, C, L)` with an odd `kernel`, padding `kernel / 2` and stride 1
/// or 2.
#[derive(Debug, Clone)]
pub struct ConvSeq {
    weight: Tensor,
    bias: Tensor,
    stride: usize,
}

/// A 1-D convolution from `input` to `output` channels, its weights in `vb`.
pub fn conv_seq(input: usize, output: usize, kernel: usize, stride: usize, vb: VarBuilder) -> Result<ConvSeq> {
    let (weight, bias) = conv_parameters(&[output, input, kernel], input * kernel, vb)?;
    Ok(ConvSeq { weight, bias, stride })
}

impl ConvSeq {
    /// Channel-major sequences `(C, B, L)` to `(O, B, ceil(L / s))`.
    pub fn forward_channel_major(&self, x: &Tensor) -> Result<Tensor> {
        let (_, b, l) = x.dims3()?;
        let kernel = self.weight.dim(2)?;
        let lo = (l - 1) / self.stride + 1;
        // (C, B, 1, L): a sequence is an image of one row
        let rows = x.unsqueeze(2)?;
        let columns = patches(&rows, PatchGeometry { kh: 1, kw: kernel, stride: self.stride })?;
        project(&self.weight, &self.bias, &columns)?.reshape(((), b, lo))
    }
}

impl Module for ConvSeq {
    /// `(B, C, L)` to `(B, O, ceil(L / s))`.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_channel_major(&x.transpose(0, 1)?)?.transpose(0, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::test_support::{assert_same_values_and_gradients, gap};
    use candle_core::{DType, Device};
    use candle_nn::{Conv1dConfig, Conv2dConfig, VarMap};

    /// A 1-D convolution written one output position at a time: slow and plainly right.
    /// (candle's `conv1d` computes the same values, but its weight gradient is wrong.)
    struct PositionByPosition<'a>(&'a ConvSeq);

    impl Module for PositionByPosition<'_> {
        fn forward(&self, x: &Tensor) -> Result<Tensor> {
            let (b, c, l) = x.dims3()?;
            let (o, _, k) = self.0.weight.dims3()?;
            let s = self.0.stride;
            let padded = x.pad_with_zeros(2, k / 2, k / 2)?;
            let kernel = self.0.weight.reshape((o, c * k))?.t()?;
            let outputs = (0..(l - 1) / s + 1)
                .map(|t| padded.narrow(2, t * s, k)?.reshape((b, c * k))?.matmul(&kernel)?.broadcast_add(&self.0.bias))
                .collect::<Result<Vec<_>>>()?;
            Tensor::stack(&outputs, 2)
        }
    }

    #[test]
    fn the_sequence_convolution_matches_candles_conv1d_and_a_plain_one() {
        for (kernel, stride, length) in [(5, 1, 16), (3, 2, 16), (1, 1, 8), (3, 1, 7), (3, 2, 7)] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
            let ours = conv_seq(4, 6, kernel, stride, vb.clone()).unwrap();
            let config = Conv1dConfig { stride, padding: kernel / 2, ..Default::default() };
            let reference = candle_nn::conv1d(4, 6, kernel, config, vb).unwrap();
            let x = Tensor::randn(0f32, 1.0, (2, 4, length), &Device::Cpu).unwrap();
            let what = format!("kernel {kernel} stride {stride} length {length}");
            assert!(gap(&ours.forward(&x).unwrap(), &reference.forward(&x).unwrap()) < 1e-4, "{what}");
            assert_same_values_and_gradients(&varmap, &[2, 4, length], &ours, &PositionByPosition(&ours), &what);
        }
    }

    #[test]
    fn the_3x3_convolution_matches_candles_conv2d_for_both_strides_and_odd_sizes() {
        for (stride, size) in [(1, 7), (2, 7), (2, 8), (1, 6)] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
            let ours = conv3x3(3, 5, stride, vb.clone()).unwrap();
            let reference =
                candle_nn::conv2d(3, 5, 3, Conv2dConfig { stride, padding: 1, ..Default::default() }, vb).unwrap();
            let what = format!("stride {stride} size {size}");
            assert_same_values_and_gradients(&varmap, &[2, 3, size, size], &ours, &reference, &what);
        }
    }

    /// The 1x1 convolution through candle's image layout.
    struct BatchMajor(Conv1x1);

    impl Module for BatchMajor {
        fn forward(&self, x: &Tensor) -> Result<Tensor> {
            self.0.forward_channel_major(&x.transpose(0, 1)?)?.transpose(0, 1)
        }
    }

    #[test]
    fn the_1x1_convolution_matches_candles_conv2d() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let ours = BatchMajor(conv1x1(6, 4, vb.clone()).unwrap());
        let reference = candle_nn::conv2d(6, 4, 1, Default::default(), vb).unwrap();
        assert_same_values_and_gradients(&varmap, &[3, 6, 5, 4], &ours, &reference, "1x1");
    }
}
