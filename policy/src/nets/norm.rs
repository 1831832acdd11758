//! Layer normalisation written with differentiable tensor ops. candle-nn's `LayerNorm` takes
//! a fused kernel without a backward pass whenever its input is contiguous, which silently
//! stops every gradient at the norm: nothing before it would ever learn.

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

/// Normalises the last dimension to zero mean and unit variance, then scales and shifts.
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
    eps: f64,
}

/// A layer norm over `width` values with weights `weight` (ones) and `bias` (zeros) in `vb`.
pub fn layer_norm(width: usize, eps: f64, vb: VarBuilder) -> Result<LayerNorm> {
    Ok(LayerNorm {
        weight: vb.get_with_hints(width, "weight", Init::Const(1.0))?,
        bias: vb.get_with_hints(width, "bias", Init::Const(0.0))?,
        eps,
    })
}

impl Module for LayerNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let centred = x.broadcast_sub(&x.mean_keepdim(D::Minus1)?)?;
        let variance = centred.sqr()?.mean_keepdim(D::Minus1)?;
        centred.broadcast_div(&(variance + self.eps)?.sqrt()?)?.broadcast_mul(&self.weight)?.broadcast_add(&self.bias)
    }
}
