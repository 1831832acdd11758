//! Multi-head scaled dot-product attention as one candle op, with a backward pass that reuses
//! the attention weights of the forward pass (kept in the op: about 150 KB a layer for 32
//! samples of the transformer config).
//!
//! Written with tensor ops, each attention splits the heads of its queries, keys and values
//! into contiguous copies, transposes the keys into another, takes two batched products of
//! 17 by 16 matrices, scales, runs softmax's five passes and merges the heads back, and the
//! backward pass about twice as many ops: at the policies' widths those are dozens of tiny
//! allocations and copies per layer. Here the heads are read in place (head `h` is columns
//! `h d .. (h + 1) d` of each token), each sample and head one pass forward and one backward,
//! on the calling thread (the trainer spreads micro-batches over the threads).

use std::sync::{Arc, OnceLock};

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};

use multiversion::multiversion;

use super::exponential::exp_nonpositive;
use super::lanes;
use super::storage::{three_contiguous_f32, unpack_gradients, with_contiguous_f32};

/// Attention of queries `q` `(B, N, W)` over keys `k` and values `v` `(B, M, W)` in `heads`
/// heads of `W / heads` features, each weighted by `softmax(q k^T / sqrt(W / heads))`:
/// `(B, N, W)`, the heads' outputs side by side as their inputs are.
pub fn scaled_dot_product_attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> Result<Tensor> {
    let (b, n, w) = q.dims3()?;
    let (bk, m, wk) = k.dims3()?;
    if heads == 0 || !w.is_multiple_of(heads) || (bk, wk) != (b, w) || v.dims() != k.dims() || m == 0 || n == 0 {
        candle_core::bail!(
            "attention: {heads} heads over queries {:?}, keys {:?} and values {:?}",
            q.dims(),
            k.dims(),
            v.dims()
        );
    }
    let op = Attention { sizes: Sizes { b, n, m, w, d: w / heads }, forward_weights: OnceLock::new() };
    q.contiguous()?.apply_op3(&k.contiguous()?, &v.contiguous()?, op)
}

/// Samples, queries, keys, width and features per head.
#[derive(Clone, Copy)]
struct Sizes {
    b: usize,
    n: usize,
    m: usize,
    w: usize,
    d: usize,
}

impl Sizes {
    fn heads(&self) -> usize {
        self.w / self.d
    }

    fn scale(&self) -> f32 {
        1.0 / (self.d as f32).sqrt()
    }

    /// Where the `(N, M)` weights of sample `bi` and head `h` are among all of them.
    fn weights_of(&self, bi: usize, h: usize) -> std::ops::Range<usize> {
        let start = (bi * self.heads() + h) * self.n * self.m;
        start..start + self.n * self.m
    }

    /// Head `h` of token `t` of sample `bi` in a `(B, T, W)` tensor of `tokens` per sample.
    fn head(&self, tokens: usize, bi: usize, t: usize, h: usize) -> std::ops::Range<usize> {
        let start = (bi * tokens + t) * self.w + h * self.d;
        start..start + self.d
    }
}

/// The attention weights `(N, M)` of sample `bi` and head `h` into `p`: per query, the
/// softmax of its scaled dot products with the keys.
#[inline(always)]
fn weights(z: Sizes, q: &[f32], k: &[f32], (bi, h): (usize, usize), p: &mut [f32]) {
    let scale = z.scale();
    for (i, row) in p.chunks_exact_mut(z.m).enumerate() {
        let query = &q[z.head(z.n, bi, i, h)];
        let mut max = f32::NEG_INFINITY;
        for (j, score) in row.iter_mut().enumerate() {
            *score = lanes::centred_dot_inline(query, &k[z.head(z.m, bi, j, h)], 0.0) * scale;
            max = max.max(*score);
        }
        for score in row.iter_mut() {
            *score = exp_nonpositive(*score - max);
        }
        let inverse_sum = 1.0 / lanes::sum_inline(row);
        for score in row.iter_mut() {
            *score *= inverse_sum;
        }
    }
}

/// One sample's and head's output, added into `out` `(B, N, W)`, and its weights, into `p`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn forward_head(
    z: Sizes,
    (q, k, v): (&[f32], &[f32], &[f32]),
    (bi, h): (usize, usize),
    p: &mut [f32],
    out: &mut [f32],
) {
    weights(z, q, k, (bi, h), p);
    for (i, row) in p.chunks_exact(z.m).enumerate() {
        let target = &mut out[z.head(z.n, bi, i, h)];
        for (j, &weight) in row.iter().enumerate() {
            add_scaled(target, weight, &v[z.head(z.m, bi, j, h)]);
        }
    }
}

/// One sample's and head's share of the gradients (see `AttentionBackward`) from its weights
/// `p`, added into `dq`, `dk` and `dv`; `ds` is scratch for the scores' gradient.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn backward_head(
    z: Sizes,
    (q, k, v, g): (&[f32], &[f32], &[f32], &[f32]),
    (bi, h): (usize, usize),
    (p, ds): (&[f32], &mut [f32]),
    (dq, dk, dv): (&mut [f32], &mut [f32], &mut [f32]),
) {
    let scale = z.scale();
    for (i, (weights, scores)) in p.chunks_exact(z.m).zip(ds.chunks_exact_mut(z.m)).enumerate() {
        let grad = &g[z.head(z.n, bi, i, h)];
        let mut weighted = 0f32;
        for (j, (&weight, score)) in weights.iter().zip(scores.iter_mut()).enumerate() {
            *score = lanes::centred_dot_inline(grad, &v[z.head(z.m, bi, j, h)], 0.0);
            weighted += weight * *score;
            add_scaled(&mut dv[z.head(z.m, bi, j, h)], weight, grad);
        }
        for (&weight, score) in weights.iter().zip(scores.iter_mut()) {
            *score = weight * (*score - weighted) * scale;
        }
    }
    for (i, scores) in ds.chunks_exact(z.m).enumerate() {
        let query = z.head(z.n, bi, i, h);
        for (j, &score) in scores.iter().enumerate() {
            let key = z.head(z.m, bi, j, h);
            add_scaled(&mut dq[query.clone()], score, &k[key.clone()]);
            add_scaled(&mut dk[key], score, &q[query.clone()]);
        }
    }
}

/// `into += weight * values`.
#[inline(always)]
fn add_scaled(into: &mut [f32], weight: f32, values: &[f32]) {
    for (a, &v) in into.iter_mut().zip(values) {
        *a += weight * v;
    }
}

struct Attention {
    sizes: Sizes,
    /// The weights of every sample and head from the forward pass, for the backward pass.
    forward_weights: OnceLock<Arc<Vec<f32>>>,
}

impl CustomOp3 for Attention {
    fn name(&self) -> &'static str {
        "attention"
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
        let z = self.sizes;
        let (q, k, v) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        let mut out = vec![0f32; z.b * z.n * z.w];
        let mut p = vec![0f32; z.b * z.heads() * z.n * z.m];
        for bi in 0..z.b {
            for h in 0..z.heads() {
                forward_head(z, (q, k, v), (bi, h), &mut p[z.weights_of(bi, h)], &mut out);
            }
        }
        // kept for the backward pass (set once: each call of the attention is a new op)
        let _ = self.forward_weights.set(Arc::new(p));
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        q: &Tensor,
        k: &Tensor,
        v: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let backward = AttentionBackward {
            sizes: self.sizes,
            grad: grad_res.contiguous()?,
            weights: self.forward_weights.get().cloned(),
        };
        let packed = q.apply_op3_no_bwd(k, v, &backward)?;
        let [dq, dk, dv] = unpack_gradients(&packed, [q.dims(), k.dims(), v.dims()])?;
        Ok((dq, dk, dv))
    }
}

/// The gradients of the queries, keys and values, packed into one vector in that order, from
/// the three and the output's gradient `grad` `(B, N, W)`. Per sample and head, with `P` the
/// weights and `G` the output's gradient: `dV = P^T G`, `dP = G V^T`,
/// `dS = P (dP - rowsum(P dP))`, `dQ = dS K / sqrt(d)` and `dK = dS^T Q / sqrt(d)`.
struct AttentionBackward {
    sizes: Sizes,
    grad: Tensor,
    /// The forward pass's weights, where it kept them (else they are computed again).
    weights: Option<Arc<Vec<f32>>>,
}

impl CustomOp3 for AttentionBackward {
    fn name(&self) -> &'static str {
        "attention-backward"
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
        let z = self.sizes;
        let (q, k, v) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        with_contiguous_f32(&self.grad, self.name(), |g| {
            if g.len() != q.len() {
                candle_core::bail!("attention backward: gradient {:?} for queries {:?}", self.grad.shape(), l1.shape());
            }
            let (queries, keys) = (q.len(), k.len());
            let mut out = vec![0f32; queries + 2 * keys];
            let (dq, rest) = out.split_at_mut(queries);
            let (dk, dv) = rest.split_at_mut(keys);
            let kept = self.weights.as_deref().filter(|all| all.len() == z.b * z.heads() * z.n * z.m);
            let (mut computed, mut ds) = (vec![0f32; z.n * z.m], vec![0f32; z.n * z.m]);
            for bi in 0..z.b {
                for h in 0..z.heads() {
                    let p = match kept {
                        Some(all) => &all[z.weights_of(bi, h)],
                        None => {
                            weights(z, q, k, (bi, h), &mut computed);
                            &computed[..]
                        }
                    };
                    backward_head(z, (q, k, v, g), (bi, h), (p, &mut ds), (&mut *dq, &mut *dk, &mut *dv));
                }
            }
            Ok((CpuStorage::F32(out), Shape::from(queries + 2 * keys)))
        })?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, Device, Var};
    use candle_nn::ops::softmax;

    /// The same attention by candle's tensor ops: split heads, two batched products, softmax.
    fn by_tensor_ops(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> Tensor {
        let (b, n, w) = q.dims3().unwrap();
        let split = |x: &Tensor| {
            let (b, t, w) = x.dims3().unwrap();
            x.reshape((b, t, heads, w / heads)).unwrap().transpose(1, 2).unwrap().contiguous().unwrap()
        };
        let (q, k, v) = (split(q), split(k), split(v));
        let scores = (q.matmul(&k.transpose(2, 3).unwrap().contiguous().unwrap()).unwrap()
            * (1.0 / ((w / heads) as f64).sqrt()))
        .unwrap();
        let weights = softmax(&scores, D::Minus1).unwrap();
        weights.matmul(&v).unwrap().transpose(1, 2).unwrap().contiguous().unwrap().reshape((b, n, w)).unwrap()
    }

    fn gap(a: &Tensor, b: &Tensor) -> f32 {
        (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
    }

    #[test]
    fn values_and_gradients_match_candles_tensor_ops() {
        let device = Device::Cpu;
        for (b, n, m, w, heads) in [(2, 5, 7, 8, 2), (3, 17, 17, 64, 4), (1, 1, 3, 6, 1), (2, 4, 1, 12, 3)] {
            let q = Var::randn(0f32, 1.0, (b, n, w), &device).unwrap();
            let k = Var::randn(0f32, 1.0, (b, m, w), &device).unwrap();
            // a transposed view for the values: the op takes any layout
            let v = Var::randn(0f32, 1.0, (b, w, m), &device).unwrap();
            let values = v.as_tensor().transpose(1, 2).unwrap();
            let ours = scaled_dot_product_attention(&q, &k, &values, heads).unwrap();
            let reference = by_tensor_ops(&q, &k, &values, heads);
            let what = format!("b {b} n {n} m {m} w {w} heads {heads}");
            assert!(gap(&ours, &reference) < 1e-5, "{what}: values differ by {}", gap(&ours, &reference));
            let projection = Tensor::randn(0f32, 1.0, ours.dims(), &device).unwrap();
            let grads = |y: Tensor| (y * &projection).unwrap().sum_all().unwrap().backward().unwrap();
            let (a, r) = (grads(ours), grads(reference));
            for var in [&q, &k, &v] {
                let g = gap(a.get(var).unwrap(), r.get(var).unwrap());
                assert!(g < 1e-5, "{what}: a {:?} gradient differs by {g}", var.dims());
            }
        }
    }

    #[test]
    fn mismatched_shapes_and_heads_are_refused() {
        let device = Device::Cpu;
        let x = Tensor::zeros((2, 3, 8), candle_core::DType::F32, &device).unwrap();
        let other = Tensor::zeros((2, 3, 6), candle_core::DType::F32, &device).unwrap();
        assert!(scaled_dot_product_attention(&x, &x, &x, 3).is_err());
        assert!(scaled_dot_product_attention(&x, &x, &x, 0).is_err());
        assert!(scaled_dot_product_attention(&x, &other, &other, 2).is_err());
        assert!(scaled_dot_product_attention(&x, &x, &other, 2).is_err());
        assert!(scaled_dot_product_attention(&x, &x, &x, 2).is_ok());
    }
}
