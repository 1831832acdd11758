//! GELU (tanh form) and SiLU as single candle ops with a one-pass backward.
//!
//! candle differentiates its `gelu` through a dozen whole-tensor ops (a cube, a tanh, two
//! `powf`s, sums and products, each a fresh buffer) and `silu` through six, and evaluates
//! `tanh` and `exp` by scalar libm calls. Here the forward pass is one loop over the values
//! and the backward pass one loop over the input and the incoming gradient, with `tanh` by a
//! rational approximation that the compiler vectorises. Values agree with candle's to a few
//! units in the last place (tested). Where a gradient can be asked for, the forward pass keeps
//! the derivative at every value (the same tanh serves both), and the backward pass is one
//! product. The loops run on the calling thread: the trainer spreads its micro-batches over
//! the threads instead (`train::micro_batch`).

use std::sync::{Arc, OnceLock};

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Result, Shape, Tensor};
use multiversion::multiversion;

use super::storage::contiguous_f32;

/// tanh by the rational approximation Eigen and XLA use for f32 (odd degree-13 numerator over
/// even degree-6 denominator on [-7.905, 7.905], where tanh rounds to +-1): within a few ulp.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    // the published coefficients, digit for digit
    #[allow(clippy::excessive_precision)]
    const ALPHA: [f32; 7] = [
        4.89352455891786e-03,
        6.37261928875436e-04,
        1.48572235717979e-05,
        5.12229709037114e-08,
        -8.60467152213735e-11,
        2.00018790482477e-13,
        -2.76076847742355e-16,
    ];
    #[allow(clippy::excessive_precision)]
    const BETA: [f32; 4] = [4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = ALPHA[6];
    for &a in ALPHA[..6].iter().rev() {
        p = p * x2 + a;
    }
    let q = ((BETA[3] * x2 + BETA[2]) * x2 + BETA[1]) * x2 + BETA[0];
    x * p / q
}

/// The logistic function 1 / (1 + e^-x), as 0.5 + 0.5 tanh(x / 2).
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    0.5 + 0.5 * tanh(0.5 * x)
}

/// SiLU at `x`: x sigmoid(x).
#[inline(always)]
pub(crate) fn silu_value(x: f32) -> f32 {
    x * sigmoid(x)
}

/// SiLU's derivative at `x`: sigmoid(x) (1 + x (1 - sigmoid(x))).
#[inline(always)]
pub(crate) fn silu_derivative(x: f32) -> f32 {
    silu_value_and_derivative(x).1
}

/// SiLU and its derivative at `x`, the sigmoid computed once: the same values as `silu_value`
/// and `silu_derivative`.
#[inline(always)]
pub(crate) fn silu_value_and_derivative(x: f32) -> (f32, f32) {
    let s = sigmoid(x);
    (x * s, s * (1.0 + x * (1.0 - s)))
}

/// sqrt(2 / pi), GELU's tanh-form scale.
const GELU_SCALE: f32 = 0.797_884_6;
/// GELU's cubic coefficient.
const GELU_CUBIC: f32 = 0.044_715;

/// The activations written here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Activation {
    /// 0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3))), candle's `gelu`.
    GeluTanh,
    /// x sigmoid(x).
    Silu,
}

impl Activation {
    #[inline(always)]
    fn value(self, x: f32) -> f32 {
        match self {
            Self::GeluTanh => 0.5 * x * (1.0 + tanh(GELU_SCALE * (x + GELU_CUBIC * x * x * x))),
            Self::Silu => silu_value(x),
        }
    }

    /// `value` and `derivative` at `x` at once, the same values as each.
    #[inline(always)]
    fn value_and_derivative(self, x: f32) -> (f32, f32) {
        match self {
            Self::GeluTanh => {
                let t = tanh(GELU_SCALE * (x + GELU_CUBIC * x * x * x));
                let value = 0.5 * x * (1.0 + t);
                (value, 0.5 * (1.0 + t) + 0.5 * x * (1.0 - t * t) * GELU_SCALE * (1.0 + 3.0 * GELU_CUBIC * x * x))
            }
            Self::Silu => silu_value_and_derivative(x),
        }
    }

    #[inline(always)]
    fn derivative(self, x: f32) -> f32 {
        self.value_and_derivative(x).1
    }
}

/// `activation(x)`, one straight loop per activation, compiled for AVX2 as well and picked at
/// run time (the same operations in the same order on every path, so the values do not
/// depend on the path). Written as loops over a zeroed buffer, not `map` and `collect`:
/// those go through an out-of-line `fold` that is compiled for the baseline target only,
/// which left the AVX2 path running four-wide SSE code.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn activate(activation: Activation, x: &[f32]) -> Vec<f32> {
    let mut out = vec![0f32; x.len()];
    match activation {
        Activation::GeluTanh => {
            for (y, &x) in out.iter_mut().zip(x) {
                *y = Activation::GeluTanh.value(x);
            }
        }
        Activation::Silu => {
            for (y, &x) in out.iter_mut().zip(x) {
                *y = Activation::Silu.value(x);
            }
        }
    }
    out
}

/// `activation(x)` and `activation'(x)`, as `activate`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn activate_and_differentiate(activation: Activation, x: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let (mut out, mut derivatives) = (vec![0f32; x.len()], vec![0f32; x.len()]);
    let values = out.iter_mut().zip(derivatives.iter_mut()).zip(x);
    match activation {
        Activation::GeluTanh => {
            for ((y, d), &x) in values {
                (*y, *d) = Activation::GeluTanh.value_and_derivative(x);
            }
        }
        Activation::Silu => {
            for ((y, d), &x) in values {
                (*y, *d) = Activation::Silu.value_and_derivative(x);
            }
        }
    }
    (out, derivatives)
}

/// `g * d`, value by value, as `activate`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn scale(g: &[f32], d: &[f32]) -> Vec<f32> {
    let mut out = vec![0f32; g.len().min(d.len())];
    for ((y, &g), &d) in out.iter_mut().zip(g).zip(d) {
        *y = g * d;
    }
    out
}

/// `g * activation'(x)`, as `activate`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn differentiate(activation: Activation, x: &[f32], g: &[f32]) -> Vec<f32> {
    let mut out = vec![0f32; x.len().min(g.len())];
    match activation {
        Activation::GeluTanh => {
            for ((d, &x), &g) in out.iter_mut().zip(x).zip(g) {
                *d = g * Activation::GeluTanh.derivative(x);
            }
        }
        Activation::Silu => {
            for ((d, &x), &g) in out.iter_mut().zip(x).zip(g) {
                *d = g * Activation::Silu.derivative(x);
            }
        }
    }
    out
}

/// GELU in its tanh form (candle's `gelu`), differentiable in one pass.
pub fn gelu(x: &Tensor) -> Result<Tensor> {
    Forward::apply(Activation::GeluTanh, x)
}

/// SiLU (x sigmoid(x)), differentiable in one pass.
pub fn silu(x: &Tensor) -> Result<Tensor> {
    Forward::apply(Activation::Silu, x)
}

struct Forward {
    activation: Activation,
    /// Whether to keep the derivatives (where a gradient can be asked for).
    keep_derivatives: bool,
    /// The derivative at every input value, where kept.
    derivatives: OnceLock<Arc<Vec<f32>>>,
}

impl Forward {
    fn apply(activation: Activation, x: &Tensor) -> Result<Tensor> {
        let op = Self { activation, keep_derivatives: x.track_op(), derivatives: OnceLock::new() };
        x.contiguous()?.apply_op1(op)
    }
}

impl CustomOp1 for Forward {
    fn name(&self) -> &'static str {
        match self.activation {
            Activation::GeluTanh => "gelu-tanh",
            Activation::Silu => "silu",
        }
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(storage, layout, self.name())?;
        let out = if self.keep_derivatives {
            let (out, derivatives) = activate_and_differentiate(self.activation, x);
            // set once: each call of `gelu` or `silu` is a new op
            let _ = self.derivatives.set(Arc::new(derivatives));
            out
        } else {
            activate(self.activation, x)
        };
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let grad = grad_res.contiguous()?;
        Ok(Some(match self.derivatives.get() {
            Some(derivatives) => grad.apply_op1_no_bwd(&ScaleByKept(derivatives.clone()))?,
            None => arg.apply_op2_no_bwd(&grad, &Backward(self.activation))?,
        }))
    }
}

/// The input's gradient from the derivatives the forward pass kept: the incoming gradient
/// times them.
struct ScaleByKept(Arc<Vec<f32>>);

impl CustomOp1 for ScaleByKept {
    fn name(&self) -> &'static str {
        "activation-backward-kept"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let grad = contiguous_f32(storage, layout, self.name())?;
        if grad.len() != self.0.len() {
            candle_core::bail!("activation backward: {:?} gradient for {} values", layout.shape(), self.0.len());
        }
        Ok((CpuStorage::F32(scale(grad, &self.0)), layout.shape().clone()))
    }
}

/// The input's gradient: the incoming gradient times the derivative at the input.
struct Backward(Activation);

impl CustomOp2 for Backward {
    fn name(&self) -> &'static str {
        "activation-backward"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s1, l1, self.name())?;
        let grad = contiguous_f32(s2, l2, self.name())?;
        if x.len() != grad.len() {
            candle_core::bail!("activation backward: {:?} input, {:?} gradient", l1.shape(), l2.shape());
        }
        Ok((CpuStorage::F32(differentiate(self.0, x, grad)), l1.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Normal values of `std` from a fixed seed: the same inputs on every run.
    fn seeded_normal(seed: u64, std: f32, dims: &[usize]) -> Tensor {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0f32, std).expect("a positive std");
        let values: Vec<f32> = (0..dims.iter().product()).map(|_| normal.sample(&mut rng)).collect();
        Tensor::from_vec(values, dims, &Device::Cpu).unwrap()
    }

    #[test]
    fn the_rational_tanh_is_within_a_few_ulp_of_the_exact_one() {
        let mut worst = 0f64;
        for k in -200_000..=200_000 {
            let x = k as f32 * 1e-4;
            worst = worst.max((tanh(x) as f64 - (x as f64).tanh()).abs());
        }
        assert!(worst < 4e-7, "largest error {worst:e}");
        assert_eq!(tanh(40.0), 1.0);
        assert_eq!(tanh(-40.0), -1.0);
    }

    #[test]
    fn kept_and_recomputed_derivatives_give_the_same_values_bit_for_bit() {
        let x = Var::from_tensor(&seeded_normal(5, 3.0, &[4, 97])).unwrap();
        let grad = seeded_normal(6, 1.0, &[4, 97]);
        let values = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        for activation in [Activation::GeluTanh, Activation::Silu] {
            let tracked = Forward::apply(activation, x.as_tensor()).unwrap();
            let untracked = Forward::apply(activation, &x.as_tensor().detach()).unwrap();
            assert_eq!(values(&tracked), values(&untracked), "{activation:?}");
            let kept = (&tracked * &grad).unwrap().sum_all().unwrap().backward().unwrap();
            let recomputed = x.as_tensor().detach().apply_op2_no_bwd(&grad, &Backward(activation)).unwrap();
            assert_eq!(values(kept.get(&x).unwrap()), values(&recomputed), "{activation:?}");
        }
    }

    #[test]
    fn gelu_and_silu_match_candles_values_and_gradients() {
        let x = Var::from_tensor(&seeded_normal(3, 3.0, &[7, 301])).unwrap();
        type Op = fn(&Tensor) -> Result<Tensor>;
        let cases: [(Op, Op); 2] = [(gelu, |x| x.gelu()), (silu, |x| x.silu())];
        for (k, (ours, reference)) in cases.into_iter().enumerate() {
            // through a transposed view as well: the ops take any layout
            for input in [x.as_tensor().clone(), x.as_tensor().t().unwrap()] {
                let (a, b) = (ours(&input).unwrap(), reference(&input).unwrap());
                let gap = |a: &Tensor, b: &Tensor| {
                    (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap()
                };
                assert!(gap(&a, &b) < 2e-6, "activation {k}: values differ by {}", gap(&a, &b));
                let projection = seeded_normal(4, 1.0, a.dims());
                let grad = |y: Tensor| {
                    (y * &projection).unwrap().sum_all().unwrap().backward().unwrap().get(&x).unwrap().clone()
                };
                let (ga, gb) = (grad(a), grad(b));
                assert!(gap(&ga, &gb) < 1e-5, "activation {k}: gradients differ by {}", gap(&ga, &gb));
            }
        }
    }
}
