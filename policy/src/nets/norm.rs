//! Layer and group normalisation: layer norm is one op with its own backward pass, and so is
//! the standardisation inside GroupNorm (`standardise`), whose scale and shift are tensor ops. candle-nn's `LayerNorm` takes a fused
//! kernel without a backward pass whenever its input is contiguous, which silently stops
//! every gradient at the norm: nothing before it would ever learn.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

use super::group_norm_silu::group_norm_silu;
use super::standardise::{layer_norm_last_axis, standardise_last_axis};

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
        layer_norm_last_axis(x, &self.weight, &self.bias, self.eps)
    }
}

/// GroupNorm over `(B, C, ...)`: each sample's channels in `groups` groups normalised to zero
/// mean and unit variance, then scaled and shifted per channel. The statistics broadcast over
/// the trailing axis of a batch-major view and the scale and shift over the trailing axis of a
/// channel-major one, so every gradient reduction in the backward pass runs over trailing axes
/// (candle-nn's `GroupNorm` broadcasts its affine parameters over the batch, whose gradient
/// candle's CPU backend sums element by element). Weights keep `group_norm`'s names and init.
#[derive(Debug, Clone)]
pub struct GroupNorm {
    weight: Tensor,
    bias: Tensor,
    groups: usize,
    eps: f64,
}

/// A GroupNorm of `channels` channels in `groups` groups, its weights in `vb`.
pub fn group_norm(groups: usize, channels: usize, eps: f64, vb: VarBuilder) -> Result<GroupNorm> {
    if groups == 0 || !channels.is_multiple_of(groups) {
        candle_core::bail!("GroupNorm: {channels} channels do not split into {groups} groups");
    }
    Ok(GroupNorm {
        weight: vb.get_with_hints(channels, "weight", Init::Const(1.0))?,
        bias: vb.get_with_hints(channels, "bias", Init::Const(0.0))?,
        groups,
        eps,
    })
}

impl GroupNorm {
    /// Normalises `(B, C, ...)` and returns it channel-major, `(C, B, ...)`.
    pub fn forward_to_channel_major(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        if dims.len() < 3 || dims[1] != self.weight.dim(0)? {
            candle_core::bail!("GroupNorm of {} channels got shape {dims:?}", self.weight.dim(0)?);
        }
        let (b, c) = (dims[0], dims[1]);
        let normed = standardise_last_axis(&x.reshape((b, self.groups, ()))?, self.eps)?;
        let mut channel_major = dims;
        channel_major.swap(0, 1);
        normed
            .reshape((b, c, ()))?
            .transpose(0, 1)?
            .broadcast_mul(&self.weight.reshape((c, 1, 1))?)?
            .broadcast_add(&self.bias.reshape((c, 1, 1))?)?
            .reshape(channel_major)
    }

    /// Normalises channel-major `(C, B, ...)`, scales, shifts and applies SiLU, in one op
    /// (`group_norm_silu`); same shape out.
    pub fn silu_channel_major(&self, x: &Tensor) -> Result<Tensor> {
        group_norm_silu(x, &self.weight, &self.bias, self.groups, self.eps)
    }
}

impl Module for GroupNorm {
    /// `(B, C, ...)` to the same shape.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_to_channel_major(x)?.transpose(0, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::test_support::assert_same_values_and_gradients;
    use candle_core::{D, DType, Device, Tensor};
    use candle_nn::VarMap;

    /// LayerNorm with its parameters broadcast: plainly right (and slow to differentiate).
    struct Broadcast<'a>(&'a LayerNorm);

    impl Module for Broadcast<'_> {
        fn forward(&self, x: &Tensor) -> Result<Tensor> {
            let centred = x.broadcast_sub(&x.mean_keepdim(D::Minus1)?)?;
            let normed = centred.broadcast_div(&(centred.sqr()?.mean_keepdim(D::Minus1)? + self.0.eps)?.sqrt()?)?;
            normed.broadcast_mul(&self.0.weight)?.broadcast_add(&self.0.bias)
        }
    }

    #[test]
    fn layer_norm_matches_the_broadcast_formula_with_trained_parameters() {
        for shape in [vec![5, 6], vec![3, 4, 6]] {
            let varmap = VarMap::new();
            let norm = layer_norm(6, 1e-5, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
            for var in varmap.all_vars() {
                var.set(&Tensor::randn(0f32, 1.0, var.dims(), &Device::Cpu).unwrap()).unwrap();
            }
            assert_same_values_and_gradients(&varmap, &shape, &norm, &Broadcast(&norm), &format!("{shape:?}"));
        }
    }

    #[test]
    fn group_norm_matches_candles_with_trained_affine_parameters() {
        for shape in [vec![3, 8, 5, 4], vec![2, 8, 16]] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
            let ours = group_norm(4, 8, 1e-5, vb.clone()).unwrap();
            let reference = candle_nn::group_norm(4, 8, 1e-5, vb).unwrap();
            // away from the ones and zeros they start at, so that a mixed-up axis would show
            for var in varmap.all_vars() {
                var.set(&Tensor::randn(0f32, 1.0, var.dims(), &Device::Cpu).unwrap()).unwrap();
            }
            assert_same_values_and_gradients(&varmap, &shape, &ours, &reference, &format!("{shape:?}"));
        }
    }

    #[test]
    fn group_norm_refuses_channels_that_do_not_split_into_its_groups() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        assert!(group_norm(3, 8, 1e-5, vb.clone()).is_err());
        let norm = group_norm(4, 8, 1e-5, vb).unwrap();
        assert!(norm.forward(&Tensor::zeros((2, 6, 3), DType::F32, &Device::Cpu).unwrap()).is_err());
    }
}
