//! Standardisation over the last axis (zero mean, unit biased variance), the core of layer
//! and group normalisation, as one candle op with a one-pass backward.
//!
//! Written with tensor ops it is seven whole-tensor passes forward (mean, centre, square,
//! mean, add, sqrt, divide) and about twice as many backward, each a fresh buffer and the
//! reductions and broadcasts among candle's slower CPU paths. Here each row is read once
//! forward, and backward the gradient `(g - mean(g) - y mean(g y)) / sigma` is one pass per
//! row over the input and the incoming gradient, the sums in a fixed order (`lanes`).
//!
//! Layer normalisation, the standardisation with a per-feature scale and shift, is one op as
//! well (`layer_norm_last_axis`): its backward pass gives the input's, the scale's and the
//! shift's gradients from one pass over the rows.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};

use super::lanes;
use super::row_bias::ColumnSums;
use super::storage::{contiguous_f32, unpack_gradients};

/// `x` with its last axis shifted to zero mean and scaled to unit (biased) variance, `eps`
/// added to the variance.
pub fn standardise_last_axis(x: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Standardise { eps: eps as f32 })
}

struct Standardise {
    eps: f32,
}

/// The contiguous f32 values of `storage` under `layout` and its last axis's length.
fn rows_of<'a>(storage: &'a CpuStorage, layout: &Layout) -> Result<(&'a [f32], usize)> {
    let values = contiguous_f32(storage, layout, "standardise")?;
    let n = layout.shape().dims().last().copied().unwrap_or(1);
    if n == 0 {
        candle_core::bail!("standardise needs a non-empty last axis, got {:?}", layout.shape());
    }
    Ok((values, n))
}

/// The mean and 1 / sqrt(variance + eps) of one row.
#[inline]
fn moments(row: &[f32], eps: f32) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = lanes::sum(row) / n;
    let variance = lanes::squared_deviations(row, mean) / n;
    (mean, 1.0 / (variance + eps).sqrt())
}

impl CustomOp1 for Standardise {
    fn name(&self) -> &'static str {
        "standardise"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows_of(storage, layout)?;
        let mut out = Vec::with_capacity(x.len());
        for row in x.chunks(n) {
            let (mean, inv_sigma) = moments(row, self.eps);
            out.extend(row.iter().map(|&v| (v - mean) * inv_sigma));
        }
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(arg.apply_op2_no_bwd(&grad_res.contiguous()?, &StandardiseBackward { eps: self.eps })?))
    }
}

/// The input's gradient from the input `x` and the output's gradient `g`, row by row:
/// `(g - mean(g) - y mean(g y)) / sigma` with `y` the standardised row.
struct StandardiseBackward {
    eps: f32,
}

impl CustomOp2 for StandardiseBackward {
    fn name(&self) -> &'static str {
        "standardise-backward"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows_of(s1, l1)?;
        let (g, _) = rows_of(s2, l2)?;
        if l1.shape() != l2.shape() {
            candle_core::bail!("standardise backward: {:?} input, {:?} gradient", l1.shape(), l2.shape());
        }
        let mut out = Vec::with_capacity(x.len());
        let count = n as f32;
        for (x, g) in x.chunks(n).zip(g.chunks(n)) {
            let (mean, inv_sigma) = moments(x, self.eps);
            let mean_g = lanes::sum(g) / count;
            let mean_gy = lanes::centred_dot(g, x, mean) * inv_sigma / count;
            out.extend(x.iter().zip(g).map(|(&v, &g)| (g - mean_g - (v - mean) * inv_sigma * mean_gy) * inv_sigma));
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// `standardise_last_axis(x, eps) * weight + bias`, `weight` and `bias` of shape `(n)` over
/// the last axis `n` of `x`.
pub fn layer_norm_last_axis(x: &Tensor, weight: &Tensor, bias: &Tensor, eps: f64) -> Result<Tensor> {
    let n = x.dims().last().copied().unwrap_or(0);
    if weight.dims() != [n] || bias.dims() != [n] {
        candle_core::bail!(
            "layer_norm: weight {:?} and bias {:?} do not match the rows of {:?}",
            weight.dims(),
            bias.dims(),
            x.dims()
        );
    }
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, LayerNormOp { eps: eps as f32 })
}

struct LayerNormOp {
    eps: f32,
}

impl CustomOp3 for LayerNormOp {
    fn name(&self) -> &'static str {
        "layer-norm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows_of(s1, l1)?;
        let (weight, bias) = (contiguous_f32(s2, l2, self.name())?, contiguous_f32(s3, l3, self.name())?);
        let mut out = Vec::with_capacity(x.len());
        for row in x.chunks(n) {
            let (mean, inv_sigma) = moments(row, self.eps);
            out.extend(row.iter().zip(weight).zip(bias).map(|((&v, &w), &b)| (v - mean) * inv_sigma * w + b));
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        bias: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let backward = LayerNormBackward { eps: self.eps };
        let packed = x.apply_op3_no_bwd(weight, &grad_res.contiguous()?, &backward)?;
        let [dx, dweight, dbias] = unpack_gradients(&packed, [x.dims(), weight.dims(), bias.dims()])?;
        Ok((dx, dweight, dbias))
    }
}

/// The gradients of the input, the scale and the shift of a layer norm, packed into one
/// vector in that order, from the input, the scale and the output's gradient `g`: per row,
/// with `y` the standardised row and `d = g weight`, `(d - mean(d) - y mean(d y)) / sigma`;
/// the scale's gradient is the rows' sum of `g y`, the shift's that of `g`.
struct LayerNormBackward {
    eps: f32,
}

impl CustomOp3 for LayerNormBackward {
    fn name(&self) -> &'static str {
        "layer-norm-backward"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows_of(s1, l1)?;
        let weight = contiguous_f32(s2, l2, self.name())?;
        let (g, _) = rows_of(s3, l3)?;
        if l1.shape() != l3.shape() {
            candle_core::bail!("layer_norm backward: {:?} input, {:?} gradient", l1.shape(), l3.shape());
        }
        let count = n as f32;
        let mut out = Vec::with_capacity(x.len() + 2 * n);
        let (mut y, mut d) = (vec![0f32; n], vec![0f32; n]);
        let mut dweight = vec![0f32; n];
        for (x, g) in x.chunks(n).zip(g.chunks(n)) {
            let (mean, inv_sigma) = moments(x, self.eps);
            for ((((y, d), dw), &v), (&g, &w)) in
                y.iter_mut().zip(d.iter_mut()).zip(dweight.iter_mut()).zip(x).zip(g.iter().zip(weight))
            {
                *y = (v - mean) * inv_sigma;
                *d = g * w;
                *dw += g * *y;
            }
            let (mean_d, mean_dy) = (lanes::sum(&d) / count, lanes::dot(&d, &y) / count);
            out.extend(y.iter().zip(&d).map(|(&y, &d)| (d - mean_d - y * mean_dy) * inv_sigma));
        }
        out.extend(dweight);
        out.extend(ColumnSums { n }.of(g));
        Ok((CpuStorage::F32(out), Shape::from(x.len() + 2 * n)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, Device, Var};

    /// The same standardisation by candle's tensor ops.
    fn by_tensor_ops(x: &Tensor, eps: f64) -> Tensor {
        let centred = x.broadcast_sub(&x.mean_keepdim(D::Minus1).unwrap()).unwrap();
        let variance = centred.sqr().unwrap().mean_keepdim(D::Minus1).unwrap();
        centred.broadcast_div(&(variance + eps).unwrap().sqrt().unwrap()).unwrap()
    }

    #[test]
    fn values_and_gradients_match_candles_tensor_ops() {
        let device = Device::Cpu;
        for shape in [vec![5, 7], vec![3, 4, 196], vec![2, 1]] {
            let x = Var::from_tensor(&(Tensor::randn(0f32, 2.0, shape.as_slice(), &device).unwrap() + 1.5).unwrap())
                .unwrap();
            let inputs = [x.as_tensor().clone(), x.as_tensor().transpose(0, 1).unwrap()];
            for input in inputs {
                let (a, b) = (standardise_last_axis(&input, 1e-5).unwrap(), by_tensor_ops(&input, 1e-5));
                let gap = |a: &Tensor, b: &Tensor| {
                    (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap()
                };
                assert!(gap(&a, &b) < 1e-5, "{shape:?}: values differ by {}", gap(&a, &b));
                let projection = Tensor::randn(0f32, 1.0, a.dims(), &device).unwrap();
                let grad = |y: Tensor| {
                    (y * &projection).unwrap().sum_all().unwrap().backward().unwrap().get(&x).unwrap().clone()
                };
                let (ga, gb) = (grad(a), grad(b));
                assert!(gap(&ga, &gb) < 1e-4, "{shape:?}: gradients differ by {}", gap(&ga, &gb));
            }
        }
    }
}
