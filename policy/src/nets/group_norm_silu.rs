//! GroupNorm, its per-channel scale and shift, and SiLU as one candle op over channel-major
//! activations `(C, B, L)`, the layout the convolutions produce and take, with a two-pass
//! backward that gives the gradients of the input, the scale and the shift at once. Where a
//! gradient can be asked for, the forward pass keeps SiLU's derivative at every value, so the
//! backward pass does not evaluate the sigmoid again (its rational tanh is most of the pass).
//!
//! Written with tensor ops, each normalised convolution of the image encoders and the U-Net
//! cost two transposes, the seven passes of the standardisation, a product, a sum and the
//! activation forward, and about three times as many passes backward: at batch 256 each pass
//! streams megabytes through memory. Here the forward pass reads the input twice (group
//! statistics, then the output) and the backward pass three times, on the calling thread
//! (the trainer spreads micro-batches over the threads).

use std::sync::{Arc, OnceLock};

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use multiversion::multiversion;

use super::activation::{silu_derivative, silu_value, silu_value_and_derivative};
use super::lanes;
use super::storage::{three_contiguous_f32, unpack_gradients};

/// `silu(weight_c * groupnorm(x)_c + bias_c)` of channel-major `x` `(C, B, ...)` in `groups`
/// groups of consecutive channels, `eps` added to each group's variance; same shape out.
pub fn group_norm_silu(x: &Tensor, weight: &Tensor, bias: &Tensor, groups: usize, eps: f64) -> Result<Tensor> {
    let dims = x.dims();
    if dims.len() < 2
        || groups == 0
        || !dims[0].is_multiple_of(groups)
        || weight.dims() != [dims[0]]
        || bias.dims() != [dims[0]]
    {
        candle_core::bail!(
            "group_norm_silu: {groups} groups over input {dims:?} with weight {:?} and bias {:?}",
            weight.dims(),
            bias.dims()
        );
    }
    let op = GroupNormSilu {
        groups,
        eps: eps as f32,
        keep_derivatives: [x, weight, bias].iter().any(|t| t.track_op()),
        forward_statistics: OnceLock::new(),
        forward_derivatives: OnceLock::new(),
    };
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)
}

struct GroupNormSilu {
    groups: usize,
    eps: f32,
    /// Whether the forward pass keeps SiLU's derivatives (where a gradient can be asked for).
    keep_derivatives: bool,
    /// The group statistics the forward pass computed, for the backward pass to reuse (the
    /// same input gives the same values).
    forward_statistics: OnceLock<Vec<(f32, f32)>>,
    /// SiLU's derivative at every value of the forward pass, where kept.
    forward_derivatives: OnceLock<Arc<Vec<f32>>>,
}

/// Sizes of a channel-major activation: channels, samples, values per sample and channel.
#[derive(Clone, Copy)]
struct Sizes {
    c: usize,
    b: usize,
    l: usize,
}

impl Sizes {
    fn of(shape: &Shape) -> Self {
        let dims = shape.dims();
        let (c, b) = (dims[0], dims[1]);
        Self { c, b, l: dims[2..].iter().product() }
    }

    /// The values of channel `c` for sample `b`.
    fn run(&self, c: usize, b: usize) -> std::ops::Range<usize> {
        let start = (c * self.b + b) * self.l;
        start..start + self.l
    }
}

/// The mean and 1 / sigma of every (sample, group) of a channel-major activation.
struct GroupStatistics {
    n: Sizes,
    groups: usize,
    /// Sample-major: `(sample, group)` at `sample * groups + group`.
    values: Vec<(f32, f32)>,
}

impl GroupStatistics {
    /// Channels per group.
    #[inline(always)]
    fn per_group(&self) -> usize {
        self.n.c / self.groups
    }

    /// Where the (sample, group) of channel `c` of sample `b` is in `values`.
    #[inline(always)]
    fn index(&self, c: usize, b: usize) -> usize {
        b * self.groups + c / self.per_group()
    }

    /// Mean and 1 / sigma of channel `c` of sample `b`.
    #[inline(always)]
    fn of(&self, c: usize, b: usize) -> (f32, f32) {
        self.values[self.index(c, b)]
    }
}

impl GroupStatistics {
    /// The statistics of `x` of sizes `n` in `groups` groups, `eps` added to each variance.
    fn of_input(x: &[f32], n: Sizes, groups: usize, eps: f32) -> Self {
        Self { n, groups, values: group_statistics(x, n, groups, eps) }
    }
}

/// Mean and 1 / sigma of every (sample, group), sample-major, the whole pass compiled for AVX2
/// (a dispatched call per run of a channel's values cost more than the run in the U-Net,
/// whose runs are 4 to 16 long).
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn group_statistics(x: &[f32], n: Sizes, groups: usize, eps: f32) -> Vec<(f32, f32)> {
    let per_group = n.c / groups;
    let count = (per_group * n.l) as f32;
    // plain loops: see `activation::activate`
    let mut statistics = vec![(0f32, 0f32); n.b * groups];
    for (k, statistic) in statistics.iter_mut().enumerate() {
        let (b, g) = (k / groups, k % groups);
        let channels = g * per_group..(g + 1) * per_group;
        let mut sum = 0f32;
        for c in channels.clone() {
            sum += lanes::sum_inline(&x[n.run(c, b)]);
        }
        let mean = sum / count;
        let mut squares = 0f32;
        for c in channels {
            squares += lanes::squared_deviations_inline(&x[n.run(c, b)], mean);
        }
        *statistic = (mean, 1.0 / (squares / count + eps).sqrt());
    }
    statistics
}

impl CustomOp3 for GroupNormSilu {
    fn name(&self) -> &'static str {
        "group-norm-silu"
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
        let (x, weight, bias) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        let n = Sizes::of(l1.shape());
        let stats = GroupStatistics::of_input(x, n, self.groups, self.eps);
        let (out, derivatives) = silu_of_affine(x, &stats, (weight, bias), self.keep_derivatives);
        // kept for the backward pass (set once: each call of `group_norm_silu` is a new op)
        let _ = self.forward_statistics.set(stats.values);
        if self.keep_derivatives {
            let _ = self.forward_derivatives.set(Arc::new(derivatives));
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
        let grad = grad_res.contiguous()?;
        let backward = GroupNormSiluBackward {
            groups: self.groups,
            eps: self.eps,
            statistics: self.forward_statistics.get().cloned(),
            derivatives: self.forward_derivatives.get().cloned(),
        };
        let packed = x.apply_op3_no_bwd(&grad, &Tensor::stack(&[weight, bias], 0)?, &backward)?;
        let [dx, dweight, dbias] = unpack_gradients(&packed, [x.dims(), weight.dims(), bias.dims()])?;
        Ok((dx, dweight, dbias))
    }
}

/// `silu(weight_c (x - mean) / sigma + bias_c)` of every value, the mean and sigma those of
/// its (sample, group) in `stats` (centred first: folding the mean into the shift would
/// cancel catastrophically where sigma is small), and SiLU's derivative at every value where
/// `keep_derivatives` (else no derivatives).
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn silu_of_affine(
    x: &[f32],
    stats: &GroupStatistics,
    (weight, bias): (&[f32], &[f32]),
    keep_derivatives: bool,
) -> (Vec<f32>, Vec<f32>) {
    let n = stats.n;
    // loops over a zeroed buffer, not `extend(map)`: see `activation::activate`
    let mut out = vec![0f32; x.len()];
    let mut derivatives = vec![0f32; if keep_derivatives { x.len() } else { 0 }];
    for c in 0..n.c {
        let (weight, bias) = (weight[c], bias[c]);
        for b in 0..n.b {
            let (mean, inv_sigma) = stats.of(c, b);
            let run = n.run(c, b);
            if keep_derivatives {
                let values = out[run.clone()].iter_mut().zip(&mut derivatives[run.clone()]);
                for ((y, d), &v) in values.zip(&x[run]) {
                    (*y, *d) = silu_value_and_derivative(weight * ((v - mean) * inv_sigma) + bias);
                }
            } else {
                for (y, &v) in out[run.clone()].iter_mut().zip(&x[run]) {
                    *y = silu_value(weight * ((v - mean) * inv_sigma) + bias);
                }
            }
        }
    }
    (out, derivatives)
}

/// The backward pass over the whole input: the input's gradient, then the scale's and the
/// shift's, in one vector (see `GroupNormSiluBackward`), with SiLU's derivatives from the
/// forward pass where it kept them.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn silu_affine_backward(
    x: &[f32],
    dy: &[f32],
    stats: &GroupStatistics,
    (weight, bias): (&[f32], &[f32]),
    derivatives: Option<&[f32]>,
) -> Vec<f32> {
    let n = stats.n;
    let mut out = vec![0f32; x.len() + 2 * n.c];
    let (dx, parameters) = out.split_at_mut(x.len());
    let (dweight, dbias) = parameters.split_at_mut(n.c);
    // first pass: dz (the gradient before SiLU) of every value, where dx goes; per (sample,
    // group) the sums of dxhat = weight dz and of dxhat xhat; per channel those of dz and dz
    // xhat, over the samples in order
    let mut xhat = vec![0f32; n.l];
    let mut group_sums = vec![(0f32, 0f32); stats.values.len()];
    for c in 0..n.c {
        let (w, shift) = (weight[c], bias[c]);
        for b in 0..n.b {
            let (mean, inv_sigma) = stats.of(c, b);
            let run = n.run(c, b);
            let dz = &mut dx[run.clone()];
            let values = dz.iter_mut().zip(xhat.iter_mut()).zip(&x[run.clone()]).zip(&dy[run.clone()]);
            match derivatives {
                Some(derivatives) => {
                    for ((((dz, xhat), &v), &g), &d) in values.zip(&derivatives[run]) {
                        *xhat = (v - mean) * inv_sigma;
                        *dz = g * d;
                    }
                }
                None => {
                    for (((dz, xhat), &v), &g) in values {
                        *xhat = (v - mean) * inv_sigma;
                        *dz = g * silu_derivative(w * *xhat + shift);
                    }
                }
            }
            let (sum_dz, sum_dz_xhat) = (lanes::sum_inline(dz), lanes::centred_dot_inline(dz, &xhat, 0.0));
            let group = &mut group_sums[stats.index(c, b)];
            group.0 += w * sum_dz;
            group.1 += w * sum_dz_xhat;
            dbias[c] += sum_dz;
            dweight[c] += sum_dz_xhat;
        }
    }
    // second pass, in place: dz to dx
    let count = (stats.per_group() * n.l) as f32;
    for c in 0..n.c {
        let w = weight[c];
        for b in 0..n.b {
            let (mean, inv_sigma) = stats.of(c, b);
            let (sum, sum_xhat) = group_sums[stats.index(c, b)];
            let run = n.run(c, b);
            for (dx, &v) in dx[run.clone()].iter_mut().zip(&x[run]) {
                let xhat = (v - mean) * inv_sigma;
                *dx = inv_sigma * (w * *dx - (sum + xhat * sum_xhat) / count);
            }
        }
    }
    out
}

/// The gradients of the input, the scale and the shift, packed into one vector in that order,
/// from the input, the output's gradient and the stacked scale and shift.
struct GroupNormSiluBackward {
    groups: usize,
    eps: f32,
    /// The forward pass's group statistics of the input, where it kept them.
    statistics: Option<Vec<(f32, f32)>>,
    /// The forward pass's SiLU derivatives, where it kept them.
    derivatives: Option<Arc<Vec<f32>>>,
}

impl CustomOp3 for GroupNormSiluBackward {
    fn name(&self) -> &'static str {
        "group-norm-silu-backward"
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
        let (x, dy, parameters) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        if l1.shape() != l2.shape() {
            candle_core::bail!("group_norm_silu backward: {:?} input, {:?} gradient", l1.shape(), l2.shape());
        }
        let n = Sizes::of(l1.shape());
        let stats = match &self.statistics {
            Some(values) if values.len() == n.b * self.groups => {
                GroupStatistics { n, groups: self.groups, values: values.clone() }
            }
            _ => GroupStatistics::of_input(x, n, self.groups, self.eps),
        };
        let derivatives = self.derivatives.as_deref().map(Vec::as_slice).filter(|d| d.len() == x.len());
        let out = silu_affine_backward(x, dy, &stats, parameters.split_at(n.c), derivatives);
        Ok((CpuStorage::F32(out), Shape::from(x.len() + 2 * n.c)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::activation::silu;
    use crate::nets::standardise::standardise_last_axis;
    use candle_core::{Device, Var};

    /// The same map by tensor ops: batch-major GroupNorm, the affine map, SiLU.
    fn by_tensor_ops(x: &Tensor, weight: &Tensor, bias: &Tensor, groups: usize) -> Tensor {
        let dims = x.dims().to_vec();
        let (c, b) = (dims[0], dims[1]);
        let batch_major = x.transpose(0, 1).unwrap();
        let normed = standardise_last_axis(&batch_major.reshape((b, groups, ())).unwrap(), 1e-5).unwrap();
        let channel_major = normed.reshape((b, c, ())).unwrap().transpose(0, 1).unwrap();
        let affine = channel_major
            .broadcast_mul(&weight.reshape((c, 1, 1)).unwrap())
            .unwrap()
            .broadcast_add(&bias.reshape((c, 1, 1)).unwrap())
            .unwrap();
        silu(&affine).unwrap().reshape(dims).unwrap()
    }

    #[test]
    fn values_and_all_three_gradients_match_the_tensor_ops() {
        let device = Device::Cpu;
        for (shape, groups) in [(vec![8, 3, 5, 4], 4), (vec![6, 17, 9], 3), (vec![4, 2, 1], 4), (vec![8, 2, 3, 3], 8)] {
            let c = shape[0];
            let x = Var::from_tensor(&(Tensor::randn(0f32, 2.0, shape.as_slice(), &device).unwrap() + 0.7).unwrap())
                .unwrap();
            let weight = Var::randn(1f32, 0.5, c, &device).unwrap();
            let bias = Var::randn(0f32, 0.5, c, &device).unwrap();
            let ours = group_norm_silu(&x, &weight, &bias, groups, 1e-5).unwrap();
            let reference = by_tensor_ops(&x, &weight, &bias, groups);
            let gap =
                |a: &Tensor, b: &Tensor| (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap(&ours, &reference) < 1e-5, "{shape:?}: values differ by {}", gap(&ours, &reference));
            let projection = Tensor::randn(0f32, 1.0, ours.dims(), &device).unwrap();
            let grads = |y: Tensor| (y * &projection).unwrap().sum_all().unwrap().backward().unwrap();
            let (ga, gb) = (grads(ours), grads(reference));
            for (name, var) in [("input", &x), ("weight", &weight), ("bias", &bias)] {
                let (a, b) = (ga.get(var).unwrap(), gb.get(var).unwrap());
                assert!(gap(a, b) < 1e-4, "{shape:?}: {name} gradients differ by {}", gap(a, b));
            }
        }
    }

    #[test]
    fn kept_and_recomputed_derivatives_give_the_same_values_bit_for_bit() {
        let device = Device::Cpu;
        let (shape, groups) = ([8, 3, 5, 4], 4);
        let x = Var::from_tensor(&Tensor::randn(0.5f32, 2.0, &shape, &device).unwrap()).unwrap();
        let weight = Var::randn(1f32, 0.5, 8, &device).unwrap();
        let bias = Var::randn(0f32, 0.5, 8, &device).unwrap();
        let tracked = group_norm_silu(&x, &weight, &bias, groups, 1e-5).unwrap();
        // plain tensors: nothing asks for a gradient, so no derivatives are kept
        let plain = [x.as_tensor(), weight.as_tensor(), bias.as_tensor()].map(|t| t.detach());
        let untracked = group_norm_silu(&plain[0], &plain[1], &plain[2], groups, 1e-5).unwrap();
        let values = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(values(&tracked), values(&untracked));
        // the backward pass with the kept derivatives (through the graph) and without them
        let grad = Tensor::randn(0f32, 1.0, &shape, &device).unwrap();
        let grads = (&tracked * &grad).unwrap().sum_all().unwrap().backward().unwrap();
        let stacked = Tensor::stack(&[weight.as_tensor(), bias.as_tensor()], 0).unwrap();
        let recompute = GroupNormSiluBackward { groups, eps: 1e-5, statistics: None, derivatives: None };
        let packed = values(&plain[0].apply_op3_no_bwd(&grad, &stacked, &recompute).unwrap());
        let size = x.elem_count();
        assert_eq!(values(grads.get(&x).unwrap()), packed[..size]);
        assert_eq!(values(grads.get(&weight).unwrap()), packed[size..size + 8]);
        assert_eq!(values(grads.get(&bias).unwrap()), packed[size + 8..]);
    }

    #[test]
    fn mismatched_groups_and_parameters_are_refused() {
        let x = Tensor::zeros((6, 2, 3), candle_core::DType::F32, &Device::Cpu).unwrap();
        let p = Tensor::ones(6, candle_core::DType::F32, &Device::Cpu).unwrap();
        assert!(group_norm_silu(&x, &p, &p, 4, 1e-5).is_err());
        assert!(group_norm_silu(&x, &p.narrow(0, 0, 5).unwrap(), &p, 3, 1e-5).is_err());
    }
}
