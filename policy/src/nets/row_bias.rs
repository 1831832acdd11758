//! A per-feature bias added to every row of a batch, as one candle op whose backward sums the
//! gradient's rows.
//!
//! Broadcast, a `(n)` bias over `(..., n)` has its gradient summed over the leading axes, which
//! candle's CPU backend does element by element with index arithmetic; spread over the rows by
//! a `(N, 1) x (1, n)` product it costs a ones tensor, a product and an addition forward and two
//! more products backward. Here the forward pass is one pass over `x`, and the bias's gradient
//! one pass over the incoming gradient, its rows added in order.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Result, Shape, Tensor};

use super::storage::contiguous_f32;

/// `x + bias` with `bias` (shape `(n)`) added to every row of `x` (shape `(..., n)`).
pub fn add_to_rows(x: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let n = bias.dim(0)?;
    if bias.rank() != 1 || x.dims().last() != Some(&n) {
        candle_core::bail!("add_to_rows: bias {:?} does not match the rows of {:?}", bias.dims(), x.dims());
    }
    x.contiguous()?.apply_op2(&bias.contiguous()?, AddToRows)
}

struct AddToRows;

impl CustomOp2 for AddToRows {
    fn name(&self) -> &'static str {
        "add-to-rows"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, bias) = (contiguous_f32(s1, l1, self.name())?, contiguous_f32(s2, l2, self.name())?);
        let mut out = Vec::with_capacity(x.len());
        for row in x.chunks(bias.len()) {
            out.extend(row.iter().zip(bias).map(|(&v, &b)| v + b));
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        _x: &Tensor,
        bias: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let sums = grad_res.contiguous()?.apply_op1_no_bwd(&ColumnSums { n: bias.dim(0)? })?;
        Ok((Some(grad_res.clone()), Some(sums)))
    }
}

/// The sums over the rows of `(..., n)`: `(n)`, the rows added in order.
pub(crate) struct ColumnSums {
    /// Values per row.
    pub(crate) n: usize,
}

impl ColumnSums {
    /// The column sums of `values`, rows of `self.n`.
    pub(crate) fn of(&self, values: &[f32]) -> Vec<f32> {
        let mut sums = vec![0f32; self.n];
        for row in values.chunks(self.n) {
            for (sum, &v) in sums.iter_mut().zip(row) {
                *sum += v;
            }
        }
        sums
    }
}

impl CustomOp1 for ColumnSums {
    fn name(&self) -> &'static str {
        "column-sums"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let values = contiguous_f32(storage, layout, self.name())?;
        if self.n == 0 || layout.shape().dims().last() != Some(&self.n) {
            candle_core::bail!("column sums of {} values per row over {:?}", self.n, layout.shape());
        }
        Ok((CpuStorage::F32(self.of(values)), Shape::from(self.n)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn values_and_gradients_match_a_broadcast_addition() {
        let device = Device::Cpu;
        for shape in [vec![5, 6], vec![3, 4, 6], vec![1, 6]] {
            let x = Var::randn(0f32, 1.0, shape.as_slice(), &device).unwrap();
            let bias = Var::randn(0f32, 1.0, 6, &device).unwrap();
            // a transposed view too: the op takes any layout
            let inputs = [x.as_tensor().clone(), x.as_tensor().t().unwrap().contiguous().unwrap().t().unwrap()];
            for input in inputs {
                let ours = add_to_rows(&input, &bias).unwrap();
                let reference = input.broadcast_add(&bias).unwrap();
                let gap = |a: &Tensor, b: &Tensor| {
                    (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
                };
                assert_eq!(gap(&ours, &reference), 0.0, "{shape:?}");
                let projection = Tensor::randn(0f32, 1.0, ours.dims(), &device).unwrap();
                let grads = |y: Tensor| (y * &projection).unwrap().sum_all().unwrap().backward().unwrap();
                let (a, b) = (grads(ours), grads(reference));
                for var in [&x, &bias] {
                    let g = gap(a.get(var).unwrap(), b.get(var).unwrap());
                    assert!(g < 1e-5, "{shape:?}: a {:?} gradient differs by {g}", var.dims());
                }
            }
        }
    }

    #[test]
    fn refuses_a_bias_of_another_width() {
        let device = Device::Cpu;
        let x = Tensor::zeros((2, 5), candle_core::DType::F32, &device).unwrap();
        let bias = Tensor::zeros(4, candle_core::DType::F32, &device).unwrap();
        assert!(add_to_rows(&x, &bias).is_err());
        assert!(add_to_rows(&x, &bias.reshape((1, 4)).unwrap()).is_err());
    }
}
