//! GroupNorm, its per-channel scale and shift, and SiLU as one candle op over channel-major
//! activations `(C, B, L)`, the layout the convolutions produce and take, with a two-pass
//! backward that gives the gradients of the input, the scale and the shift at once.
//!
//! Written with tensor ops, each normalised convolution of the image encoders and the U-Net
//! cost two transposes, the seven passes of the standardisation, a product, a sum and the
//! activation forward, and about three times as many passes backward: at batch 256 each pass
//! streams megabytes through memory. Here the forward pass reads the input twice (group
//! statistics, then the output) and the backward pass three times, on the calling thread
//! (the trainer spreads micro-batches over the threads).

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use multiversion::multiversion;

use super::activation::{silu_derivative, silu_value};
use super::lanes;
use super::storage::three_contiguous_f32;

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
    let op = GroupNormSilu { groups, eps: eps as f32 };
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)
}

#[derive(Clone, Copy)]
struct GroupNormSilu {
    groups: usize,
    eps: f32,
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

impl GroupNormSilu {
    /// Mean and 1 / sigma of every (sample, group), sample-major.
    fn statistics(&self, x: &[f32], n: Sizes) -> Vec<(f32, f32)> {
        let per_group = n.c / self.groups;
        let count = (per_group * n.l) as f32;
        (0..n.b * self.groups)
            .map(|k| {
                let (b, g) = (k / self.groups, k % self.groups);
                let channels = g * per_group..(g + 1) * per_group;
                let sum: f32 = channels.clone().map(|c| lanes::sum(&x[n.run(c, b)])).sum();
                let mean = sum / count;
                let squares: f32 = channels.map(|c| lanes::squared_deviations(&x[n.run(c, b)], mean)).sum();
                (mean, 1.0 / (squares / count + self.eps).sqrt())
            })
            .collect()
    }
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
        let stats = self.statistics(x, n);
        let per_group = n.c / self.groups;
        let mut out = Vec::with_capacity(x.len());
        for c in 0..n.c {
            for b in 0..n.b {
                let stats = stats[b * self.groups + c / per_group];
                silu_of_affine(&x[n.run(c, b)], stats, (weight[c], bias[c]), &mut out);
            }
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
        let packed = x.apply_op3_no_bwd(&grad, &Tensor::stack(&[weight, bias], 0)?, &GroupNormSiluBackward(*self))?;
        let (size, c) = (x.elem_count(), weight.dim(0)?);
        Ok((
            Some(packed.narrow(0, 0, size)?.reshape(x.dims())?),
            Some(packed.narrow(0, size, c)?),
            Some(packed.narrow(0, size + c, c)?),
        ))
    }
}

/// `silu(weight (x - mean) / sigma + bias)` appended to `out` (centred first: folding the mean
/// into the shift would cancel catastrophically where sigma is small).
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn silu_of_affine(x: &[f32], (mean, inv_sigma): (f32, f32), (weight, bias): (f32, f32), out: &mut Vec<f32>) {
    out.extend(x.iter().map(|&v| silu_value(weight * ((v - mean) * inv_sigma) + bias)));
}

/// For one channel of one sample: `xhat = (x - mean) / sigma` and the gradient `dz` of
/// `z = weight xhat + bias` from the gradient `dy` of `silu(z)`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn silu_affine_gradient(
    x: &[f32],
    dy: &[f32],
    (mean, inv_sigma): (f32, f32),
    (weight, bias): (f32, f32),
    dz: &mut [f32],
    xhat: &mut [f32],
) {
    for (((dz, xhat), &v), &g) in dz.iter_mut().zip(xhat.iter_mut()).zip(x).zip(dy) {
        *xhat = (v - mean) * inv_sigma;
        let z = weight * *xhat + bias;
        *dz = g * silu_derivative(z);
    }
}

/// One sample's share of the backward pass.
struct SampleGradients {
    /// dz of every value, channel-major `(C, L)`.
    dz: Vec<f32>,
    /// xhat of every value, as `dz`.
    xhat: Vec<f32>,
    /// Per group: sums of weight dz and of weight dz xhat.
    groups: Vec<(f32, f32)>,
    /// Per channel: sums of dz and of dz xhat.
    channels: Vec<(f32, f32)>,
}

/// The gradients of the input, the scale and the shift, packed into one vector in that order,
/// from the input, the output's gradient and the stacked scale and shift.
struct GroupNormSiluBackward(GroupNormSilu);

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
        let op = self.0;
        let (x, dy, parameters) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        if l1.shape() != l2.shape() {
            candle_core::bail!("group_norm_silu backward: {:?} input, {:?} gradient", l1.shape(), l2.shape());
        }
        let n = Sizes::of(l1.shape());
        let (weight, bias) = parameters.split_at(n.c);
        let stats = op.statistics(x, n);
        let per_group = n.c / op.groups;
        // per sample: dz (the gradient before SiLU) and xhat of every value, sums of
        // dxhat = weight dz and dxhat xhat per group, and of dz and dz xhat per channel
        let per_sample: Vec<SampleGradients> = (0..n.b)
            .map(|b| {
                let mut sample = SampleGradients {
                    dz: vec![0f32; n.c * n.l],
                    xhat: vec![0f32; n.c * n.l],
                    groups: vec![(0f32, 0f32); op.groups],
                    channels: Vec::with_capacity(n.c),
                };
                for c in 0..n.c {
                    let (mean, inv_sigma) = stats[b * op.groups + c / per_group];
                    let (dz, xhat) = (&mut sample.dz[c * n.l..][..n.l], &mut sample.xhat[c * n.l..][..n.l]);
                    let run = n.run(c, b);
                    silu_affine_gradient(&x[run.clone()], &dy[run], (mean, inv_sigma), (weight[c], bias[c]), dz, xhat);
                    let (sum_dz, sum_dz_xhat) = (lanes::sum(dz), lanes::dot(dz, xhat));
                    let group = &mut sample.groups[c / per_group];
                    group.0 += weight[c] * sum_dz;
                    group.1 += weight[c] * sum_dz_xhat;
                    sample.channels.push((sum_dz, sum_dz_xhat));
                }
                sample
            })
            .collect();
        let count = (per_group * n.l) as f32;
        let mut out = Vec::with_capacity(x.len() + 2 * n.c);
        for c in 0..n.c {
            for (b, sample) in per_sample.iter().enumerate() {
                let (_, inv_sigma) = stats[b * op.groups + c / per_group];
                let (sum, sum_xhat) = sample.groups[c / per_group];
                let (dz, xhat) = (&sample.dz[c * n.l..][..n.l], &sample.xhat[c * n.l..][..n.l]);
                let w = weight[c];
                out.extend(
                    dz.iter().zip(xhat).map(|(&dz, &xhat)| inv_sigma * (w * dz - (sum + xhat * sum_xhat) / count)),
                );
            }
        }
        // the scale's and shift's gradients: sums over the samples, in order
        let (mut dweight, mut dbias) = (vec![0f32; n.c], vec![0f32; n.c]);
        for sample in &per_sample {
            for (c, &(dz, dz_xhat)) in sample.channels.iter().enumerate() {
                dbias[c] += dz;
                dweight[c] += dz_xhat;
            }
        }
        out.extend(dweight);
        out.extend(dbias);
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
    fn mismatched_groups_and_parameters_are_refused() {
        let x = Tensor::zeros((6, 2, 3), candle_core::DType::F32, &Device::Cpu).unwrap();
        let p = Tensor::ones(6, candle_core::DType::F32, &Device::Cpu).unwrap();
        assert!(group_norm_silu(&x, &p, &p, 4, 1e-5).is_err());
        assert!(group_norm_silu(&x, &p.narrow(0, 0, 5).unwrap(), &p, 3, 1e-5).is_err());
    }
}
