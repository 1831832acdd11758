//! Convolutions as patch extraction and one matrix product: 3x3 over images and odd-width
//! kernels over action sequences. The patches are narrows and a stack, whose gradients are
//! plain copies, and the products run on the GEMM kernels in both directions, so the backward
//! pass is built from candle's best-tested ops rather than its convolution kernels (whose
//! 1-D backward left the U-Net unable to fit). Weights keep `conv1d`/`conv2d`'s names, shapes
//! and init.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

/// A 3x3 convolution with padding 1 and stride 1 or 2.
#[derive(Debug, Clone)]
pub struct Conv3x3 {
    weight: Tensor,
    bias: Tensor,
    stride: usize,
}

/// A 3x3 convolution from `input` to `output` channels, its weights in `vb`.
pub fn conv3x3(input: usize, output: usize, stride: usize, vb: VarBuilder) -> Result<Conv3x3> {
    let weight = vb.get_with_hints((output, input, 3, 3), "weight", candle_nn::init::DEFAULT_KAIMING_NORMAL)?;
    let bound = 1.0 / (input as f64).sqrt();
    let bias = vb.get_with_hints(output, "bias", Init::Uniform { lo: -bound, up: bound })?;
    Ok(Conv3x3 { weight, bias, stride })
}

impl Module for Conv3x3 {
    /// `(B, C, H, W)` to `(B, O, ceil(H / s), ceil(W / s))`.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (b, c, h, w) = x.dims4()?;
        let s = self.stride;
        let (ho, wo) = ((h - 1) / s + 1, (w - 1) / s + 1);
        // one zero row and column before, `s` after, so every strided window stays inside
        let padded = x.pad_with_zeros(2, 1, s)?.pad_with_zeros(3, 1, s)?;
        let mut patches = Vec::with_capacity(9);
        for dy in 0..3 {
            for dx in 0..3 {
                let window = padded.narrow(2, dy, s * ho)?.narrow(3, dx, s * wo)?;
                let picked = if s == 1 {
                    window
                } else {
                    window.reshape((b, c, ho, s, wo, s))?.narrow(3, 0, 1)?.narrow(5, 0, 1)?
                };
                patches.push(picked.reshape((b, c, ho * wo))?);
            }
        }
        // (B, C, 9, L) -> (B, 9C) rows in the weight's (C, ky, kx) order
        let columns = Tensor::stack(&patches, 2)?.reshape((b, c * 9, ho * wo))?;
        let (o, ..) = self.weight.dims4()?;
        let kernel = self.weight.reshape((1, o, c * 9))?.broadcast_as((b, o, c * 9))?;
        kernel.matmul(&columns)?.broadcast_add(&self.bias.reshape((1, o, 1))?)?.reshape((b, o, ho, wo))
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
    let weight = vb.get_with_hints((output, input, kernel), "weight", candle_nn::init::DEFAULT_KAIMING_NORMAL)?;
    let bound = 1.0 / ((input * kernel) as f64).sqrt();
    let bias = vb.get_with_hints(output, "bias", Init::Uniform { lo: -bound, up: bound })?;
    Ok(ConvSeq { weight, bias, stride })
}

impl Module for ConvSeq {
    /// `(B, C, L)` to `(B, O, ceil(L / s))`.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let (b, c, l) = x.dims3()?;
        let (o, _, k) = self.weight.dims3()?;
        let s = self.stride;
        let lo = (l - 1) / s + 1;
        let padded = x.pad_with_zeros(2, k / 2, k / 2 + s)?;
        let mut patches = Vec::with_capacity(k);
        for d in 0..k {
            let window = padded.narrow(2, d, s * lo)?;
            let picked = if s == 1 { window } else { window.reshape((b, c, lo, s))?.narrow(3, 0, 1)? };
            patches.push(picked.reshape((b, c, lo))?);
        }
        let columns = Tensor::stack(&patches, 2)?.reshape((b, c * k, lo))?;
        let kernel = self.weight.reshape((1, o, c * k))?.broadcast_as((b, o, c * k))?;
        kernel.matmul(&columns)?.broadcast_add(&self.bias.reshape((1, o, 1))?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use candle_nn::{Conv1dConfig, Conv2dConfig, VarMap};

    #[test]
    fn the_sequence_convolution_matches_candles_conv1d() {
        let device = Device::Cpu;
        for (kernel, stride, length) in [(5, 1, 16), (3, 2, 16), (1, 1, 8), (3, 1, 7), (3, 2, 7)] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device);
            let ours = conv_seq(4, 6, kernel, stride, vb.clone()).unwrap();
            let config = Conv1dConfig { stride, padding: kernel / 2, ..Default::default() };
            let reference = candle_nn::conv1d(4, 6, kernel, config, vb).unwrap();
            let x = Tensor::randn(0f32, 1.0, (2, 4, length), &device).unwrap();
            let (a, b) = (ours.forward(&x).unwrap(), reference.forward(&x).unwrap());
            assert_eq!(a.dims(), b.dims());
            let gap = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-4, "kernel {kernel} stride {stride} length {length}: {gap}");
        }
    }

    #[test]
    fn matches_candles_conv2d_for_both_strides_and_odd_sizes() {
        let device = Device::Cpu;
        for (stride, size) in [(1, 7), (2, 7), (2, 8), (1, 6)] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device);
            let ours = conv3x3(3, 5, stride, vb.clone()).unwrap();
            let reference =
                candle_nn::conv2d(3, 5, 3, Conv2dConfig { stride, padding: 1, ..Default::default() }, vb).unwrap();
            let x = Tensor::randn(0f32, 1.0, (2, 3, size, size), &device).unwrap();
            let a = ours.forward(&x).unwrap();
            let b = reference.forward(&x).unwrap();
            assert_eq!(a.dims(), b.dims());
            let gap = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-4, "stride {stride} size {size}: {gap}");
        }
    }
}
