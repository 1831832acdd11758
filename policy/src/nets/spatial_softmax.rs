//! Diffusion Policy's spatial softmax as one candle op: each keypoint map becomes the expected
//! pixel-centre position under the softmax of its values.
//!
//! By tensor ops (candle-nn's `softmax`, then sums over the rows and the columns weighted by
//! the coordinates) it took a transpose, a max, a subtraction, an exponential, a sum and a
//! division, two sums over non-trailing axes (index arithmetic on candle's CPU backend), two
//! products, two sums and a concatenation, and about as many ops again backward, over maps of
//! 16 pixels. Here the forward pass is one pass over the maps, which keeps the probabilities,
//! and the backward pass one pass over them, both compiled for AVX2 with a vectorised `exp`
//! (`exponential`).

use std::sync::{Arc, OnceLock};

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use multiversion::multiversion;

use super::exponential::exp_nonpositive;
use super::lanes;
use super::storage::contiguous_f32;

/// The expected pixel-centre coordinates (in [-1, 1], x along the width) under the softmax of
/// each map of channel-major `maps` `(K, B, H, W)`: `(B, 2 K)`, each sample's K expected x,
/// then its K expected y.
pub fn spatial_softmax(maps: &Tensor) -> Result<Tensor> {
    let (k, b, h, w) = maps.dims4()?;
    if h * w == 0 {
        candle_core::bail!("spatial_softmax: maps of {h} x {w} pixels");
    }
    let op = SpatialSoftmax { sizes: Sizes { k, b, h, w }, forward: OnceLock::new() };
    maps.contiguous()?.apply_op1(op)
}

/// Keypoints, samples, map rows and columns.
#[derive(Clone, Copy)]
struct Sizes {
    k: usize,
    b: usize,
    h: usize,
    w: usize,
}

impl Sizes {
    /// The pixel-centre coordinate of index `i` of an axis of `size`.
    fn coordinate(i: usize, size: usize) -> f32 {
        (2.0 * i as f32 + 1.0) / size as f32 - 1.0
    }
}

/// The pixel-centre coordinates of every pixel of a map, row by row.
struct Coordinates {
    x: Vec<f32>,
    y: Vec<f32>,
}

impl Coordinates {
    fn of(h: usize, w: usize) -> Self {
        let pixels = 0..h * w;
        Self {
            x: pixels.clone().map(|i| Sizes::coordinate(i % w, w)).collect(),
            y: pixels.map(|i| Sizes::coordinate(i / w, h)).collect(),
        }
    }
}

/// The softmax of every map of `maps` `(K, B, H W)` into `probabilities` and the expected
/// coordinates under them into `expected` `(B, 2 K)`, the whole pass compiled for AVX2 (a
/// dispatched call per map of 16 pixels would cost about as much as the map).
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn expectations(maps: &[f32], probabilities: &mut [f32], expected: &mut [f32], Sizes { k, b, h, w }: Sizes) {
    let coordinates = Coordinates::of(h, w);
    let pixels = h * w;
    for (run, (values, p)) in maps.chunks_exact(pixels).zip(probabilities.chunks_exact_mut(pixels)).enumerate() {
        let (keypoint, sample) = (run / b, run % b);
        let mut max = f32::NEG_INFINITY;
        for &v in values {
            max = max.max(v);
        }
        // plain loops: see `activation::activate`
        for (p, &v) in p.iter_mut().zip(values) {
            *p = exp_nonpositive(v - max);
        }
        let scale = 1.0 / lanes::sum_inline(p);
        for p in p.iter_mut() {
            *p *= scale;
        }
        expected[sample * 2 * k + keypoint] = lanes::centred_dot_inline(p, &coordinates.x, 0.0);
        expected[sample * 2 * k + k + keypoint] = lanes::centred_dot_inline(p, &coordinates.y, 0.0);
    }
}

/// The maps' gradient into `out` `(K, B, H W)` from their `probabilities`, the output's
/// gradient `grad` and the `expected` coordinates (both `(B, 2 K)`): `p_i (dx (x_i - x) + dy
/// (y_i - y))` for pixel `i` of a map with expectations `x`, `y`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn maps_gradient(
    out: &mut [f32],
    probabilities: &[f32],
    (grad, expected): (&[f32], &[f32]),
    Sizes { k, b, h, w }: Sizes,
) {
    let coordinates = Coordinates::of(h, w);
    let pixels = h * w;
    for (run, (d, p)) in out.chunks_exact_mut(pixels).zip(probabilities.chunks_exact(pixels)).enumerate() {
        let (keypoint, sample) = (run / b, run % b);
        let (ix, iy) = (sample * 2 * k + keypoint, sample * 2 * k + k + keypoint);
        let (dx, dy, x, y) = (grad[ix], grad[iy], expected[ix], expected[iy]);
        let values = d.iter_mut().zip(p).zip(&coordinates.x).zip(&coordinates.y);
        for (((d, &p), &cx), &cy) in values {
            *d = p * (dx * (cx - x) + dy * (cy - y));
        }
    }
}

/// What the forward pass keeps for the backward pass: the probabilities of every map
/// (`(K, B, H W)`) and the expected coordinates (the output).
struct Kept {
    probabilities: Vec<f32>,
    expected: Vec<f32>,
}

struct SpatialSoftmax {
    sizes: Sizes,
    forward: OnceLock<Arc<Kept>>,
}

impl CustomOp1 for SpatialSoftmax {
    fn name(&self) -> &'static str {
        "spatial-softmax"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let maps = contiguous_f32(storage, layout, self.name())?;
        let Sizes { k, b, .. } = self.sizes;
        let mut probabilities = vec![0f32; maps.len()];
        let mut expected = vec![0f32; b * 2 * k];
        expectations(maps, &mut probabilities, &mut expected, self.sizes);
        let out = expected.clone();
        // set once: each call of `spatial_softmax` is a new op
        let _ = self.forward.set(Arc::new(Kept { probabilities, expected }));
        Ok((CpuStorage::F32(out), Shape::from((b, 2 * k))))
    }

    fn bwd(&self, _maps: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let Some(kept) = self.forward.get() else {
            candle_core::bail!("spatial_softmax: backward before forward");
        };
        let backward = SpatialSoftmaxBackward { sizes: self.sizes, kept: kept.clone() };
        Ok(Some(grad_res.contiguous()?.apply_op1_no_bwd(&backward)?))
    }
}

/// The maps' gradient `(K, B, H, W)` from the output's `(B, 2 K)`: `p_i (dx (x_i - x) + dy
/// (y_i - y))` for pixel `i` of a map with expectations `x`, `y`.
struct SpatialSoftmaxBackward {
    sizes: Sizes,
    kept: Arc<Kept>,
}

impl CustomOp1 for SpatialSoftmaxBackward {
    fn name(&self) -> &'static str {
        "spatial-softmax-backward"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let grad = contiguous_f32(storage, layout, self.name())?;
        let Sizes { k, b, h, w } = self.sizes;
        if grad.len() != b * 2 * k {
            candle_core::bail!(
                "spatial_softmax backward: {:?} gradient for {b} samples of {k} keypoints",
                layout.shape()
            );
        }
        let Kept { probabilities, expected } = &*self.kept;
        let mut out = vec![0f32; probabilities.len()];
        maps_gradient(&mut out, probabilities, (grad, expected), self.sizes);
        Ok((CpuStorage::F32(out), Shape::from((k, b, h, w))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, Device, Var};
    use candle_nn::ops::softmax;

    /// The same map by tensor ops: candle-nn's softmax, then the coordinate-weighted sums.
    fn by_tensor_ops(maps: &Tensor) -> Tensor {
        let (k, b, h, w) = maps.dims4().unwrap();
        let device = maps.device();
        let axis = |n: usize| {
            let values: Vec<f32> = (0..n).map(|i| Sizes::coordinate(i, n)).collect();
            Tensor::from_vec(values, n, device).unwrap()
        };
        let batch_major = maps.transpose(0, 1).unwrap();
        let attention = softmax(&batch_major.reshape((b, k, h * w)).unwrap(), D::Minus1).unwrap().reshape((b, k, h, w));
        let attention = attention.unwrap();
        let x = attention.sum(2).unwrap().broadcast_mul(&axis(w)).unwrap().sum(D::Minus1).unwrap();
        let y = attention.sum(3).unwrap().broadcast_mul(&axis(h)).unwrap().sum(D::Minus1).unwrap();
        Tensor::cat(&[x, y], 1).unwrap()
    }

    #[test]
    fn values_and_gradients_match_the_tensor_ops() {
        let device = Device::Cpu;
        for shape in [(5, 3, 4, 4), (2, 1, 3, 5), (1, 2, 1, 1)] {
            let maps = Var::randn(0f32, 3.0, shape, &device).unwrap();
            let (ours, reference) = (spatial_softmax(&maps).unwrap(), by_tensor_ops(&maps));
            let gap = |a: &Tensor, b: &Tensor| {
                (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
            };
            assert!(gap(&ours, &reference) < 1e-6, "{shape:?}: values differ by {}", gap(&ours, &reference));
            let projection = Tensor::randn(0f32, 1.0, ours.dims(), &device).unwrap();
            let grads = |y: Tensor| (y * &projection).unwrap().sum_all().unwrap().backward().unwrap();
            let (a, b) = (grads(ours), grads(reference));
            let g = gap(a.get(&maps).unwrap(), b.get(&maps).unwrap());
            assert!(g < 1e-5, "{shape:?}: gradients differ by {g}");
        }
    }

    #[test]
    fn maps_without_pixels_or_axes_are_refused() {
        let device = Device::Cpu;
        assert!(spatial_softmax(&Tensor::zeros((2, 3, 0, 4), candle_core::DType::F32, &device).unwrap()).is_err());
        assert!(spatial_softmax(&Tensor::zeros((2, 3, 4), candle_core::DType::F32, &device).unwrap()).is_err());
    }
}
