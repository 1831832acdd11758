//! Fully connected layers: one matrix product, the bias added to its rows by one op
//! (`row_bias`).

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, VarBuilder};

use super::product::product;
use super::row_bias::add_to_rows;

/// `y = x W^T + b` over the last axis of `x`; weights named and initialised as candle-nn's
/// `linear`.
#[derive(Debug, Clone)]
pub struct Linear {
    weight: Tensor,
    bias: Tensor,
}

/// A linear layer from `input` to `output` features, its weights in `vb`.
pub fn linear(input: usize, output: usize, vb: VarBuilder) -> Result<Linear> {
    let weight = vb.get_with_hints((output, input), "weight", candle_nn::init::DEFAULT_KAIMING_NORMAL)?;
    let bound = 1.0 / (input as f64).sqrt();
    let bias = vb.get_with_hints(output, "bias", Init::Uniform { lo: -bound, up: bound })?;
    Ok(Linear { weight, bias })
}

impl Module for Linear {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims();
        let (output, input) = self.weight.dims2()?;
        let Some((&last, leading)) = dims.split_last() else {
            candle_core::bail!("a linear layer needs at least one axis, got a scalar");
        };
        if last != input {
            candle_core::bail!("linear layer of {input} inputs got shape {dims:?}");
        }
        let product = product(&x.reshape(((), input))?, &self.weight.t()?)?;
        let mut shape = leading.to_vec();
        shape.push(output);
        add_to_rows(&product, &self.bias)?.reshape(shape)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::test_support::assert_same_values_and_gradients;
    use candle_core::{DType, Device};
    use candle_nn::VarMap;

    #[test]
    fn matches_candles_linear_on_every_rank() {
        for shape in [vec![5, 6], vec![3, 4, 6], vec![2, 3, 4, 6]] {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
            let ours = linear(6, 7, vb.clone()).unwrap();
            let reference = candle_nn::linear(6, 7, vb).unwrap();
            assert_same_values_and_gradients(&varmap, &shape, &ours, &reference, &format!("{shape:?}"));
        }
    }

    #[test]
    fn refuses_inputs_of_another_width() {
        let varmap = VarMap::new();
        let layer = linear(6, 7, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
        assert!(layer.forward(&Tensor::zeros((2, 5), DType::F32, &Device::Cpu).unwrap()).is_err());
    }
}
