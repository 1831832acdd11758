//! FiLM (feature-wise linear modulation) of channel-major activations as one candle op:
//! `h * (1 + scale) + shift`, with the scale and shift of each channel and sample taken from
//! the FiLM layer's output rows as they are.
//!
//! By tensor ops the same map took the output's transposed view, a narrow and a copy for each
//! of the scale and the shift, two broadcast ops forward, and backward two more, two
//! reductions over the sequence axis (candle's CPU backend runs those with index arithmetic,
//! per run of 4 to 16 values in the U-Net) and the copies back. Here the forward pass is one
//! pass over `h`, and the backward pass one pass over `h` and the incoming gradient that
//! gives both gradients.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};

use super::storage::{contiguous_f32, three_contiguous_f32, unpack_gradients};

/// `h[c, b, l] * (1 + film[b, c]) + film[b, C + c]` for channel-major `h` `(C, B, L)` and
/// the FiLM layer's output `film` `(B, 2 C)` (the scales, then the shifts, of each sample).
pub fn film(h: &Tensor, film: &Tensor) -> Result<Tensor> {
    let (c, b, _) = h.dims3()?;
    if film.dims() != [b, 2 * c] {
        candle_core::bail!(
            "film: modulation {:?} for activations {:?}: expected ({b}, {})",
            film.dims(),
            h.dims(),
            2 * c
        );
    }
    h.contiguous()?.apply_op2(&film.contiguous()?, Film)
}

struct Film;

impl CustomOp2 for Film {
    fn name(&self) -> &'static str {
        "film"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (h, film) = (contiguous_f32(s1, l1, self.name())?, contiguous_f32(s2, l2, self.name())?);
        let (c, b, l) = l1.shape().dims3()?;
        let mut out = Vec::with_capacity(h.len());
        for (k, run) in h.chunks_exact(l.max(1)).take(c * b).enumerate() {
            let (channel, sample) = (k / b, k % b);
            let (scale, shift) = (film[sample * 2 * c + channel] + 1.0, film[sample * 2 * c + c + channel]);
            out.extend(run.iter().map(|&v| v * scale + shift));
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        h: &Tensor,
        film: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let packed = h.apply_op3_no_bwd(&grad_res.contiguous()?, film, &FilmBackward)?;
        let [dh, dfilm] = unpack_gradients(&packed, [h.dims(), film.dims()])?;
        Ok((dh, dfilm))
    }
}

/// The gradients of `h` and of the FiLM output, packed into one vector in that order, from
/// `h`, the output's gradient and the FiLM output.
struct FilmBackward;

impl CustomOp3 for FilmBackward {
    fn name(&self) -> &'static str {
        "film-backward"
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
        let (h, grad, film) = three_contiguous_f32(self.name(), (s1, l1), (s2, l2), (s3, l3))?;
        if l1.shape() != l2.shape() {
            candle_core::bail!("film backward: {:?} activations, {:?} gradient", l1.shape(), l2.shape());
        }
        let (c, b, l) = l1.shape().dims3()?;
        if film.len() != b * 2 * c {
            candle_core::bail!("film backward: {:?} modulation for activations {:?}", l3.shape(), l1.shape());
        }
        let mut out = vec![0f32; h.len() + film.len()];
        let (dh, dfilm) = out.split_at_mut(h.len());
        for k in 0..c * b {
            let (channel, sample) = (k / b, k % b);
            let scale = film[sample * 2 * c + channel] + 1.0;
            let run = k * l..(k + 1) * l;
            let (mut dscale, mut dshift) = (0f32, 0f32);
            for ((d, &g), &v) in dh[run.clone()].iter_mut().zip(&grad[run.clone()]).zip(&h[run]) {
                *d = g * scale;
                dscale += g * v;
                dshift += g;
            }
            dfilm[sample * 2 * c + channel] = dscale;
            dfilm[sample * 2 * c + c + channel] = dshift;
        }
        Ok((CpuStorage::F32(out), Shape::from(h.len() + film.len())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    /// The same map by tensor ops, as the U-Net wrote it before this op.
    fn by_tensor_ops(h: &Tensor, film: &Tensor) -> Tensor {
        let c = h.dim(0).unwrap();
        let modulation = film.t().unwrap().unsqueeze(2).unwrap();
        let scale = modulation.narrow(0, 0, c).unwrap();
        let shift = modulation.narrow(0, c, c).unwrap();
        h.broadcast_mul(&(scale + 1.0).unwrap()).unwrap().broadcast_add(&shift).unwrap()
    }

    #[test]
    fn values_and_gradients_match_the_tensor_ops() {
        let device = Device::Cpu;
        for (c, b, l) in [(4, 3, 5), (1, 2, 1), (6, 1, 8)] {
            let h = Var::randn(0f32, 1.0, (c, b, l), &device).unwrap();
            let modulation = Var::randn(0f32, 1.0, (b, 2 * c), &device).unwrap();
            let ours = film(&h, &modulation).unwrap();
            let reference = by_tensor_ops(&h, &modulation);
            let values = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(values(&ours), values(&reference), "({c}, {b}, {l})");
            let projection = Tensor::randn(0f32, 1.0, (c, b, l), &device).unwrap();
            let grads = |y: Tensor| (y * &projection).unwrap().sum_all().unwrap().backward().unwrap();
            let (a, r) = (grads(ours), grads(reference));
            for var in [&h, &modulation] {
                let gap = (a.get(var).unwrap() - r.get(var).unwrap())
                    .unwrap()
                    .abs()
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .max(0)
                    .unwrap()
                    .to_scalar::<f32>()
                    .unwrap();
                assert!(gap < 1e-5, "({c}, {b}, {l}): a {:?} gradient differs by {gap}", var.dims());
            }
        }
    }

    #[test]
    fn a_modulation_of_another_shape_is_refused() {
        let device = Device::Cpu;
        let h = Tensor::zeros((4, 3, 5), candle_core::DType::F32, &device).unwrap();
        assert!(film(&h, &Tensor::zeros((3, 4), candle_core::DType::F32, &device).unwrap()).is_err());
        assert!(film(&h, &Tensor::zeros((4, 8), candle_core::DType::F32, &device).unwrap()).is_err());
        assert!(film(&h, &Tensor::zeros((3, 8), candle_core::DType::F32, &device).unwrap()).is_ok());
    }
}
