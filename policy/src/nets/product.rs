//! The matrix product every layer uses: each element of `lhs x rhs` is computed in the same
//! order whatever the other rows and columns, so that a batch of observations samples each
//! member bit for bit as it would alone (batched sweeps give the records of one env at a
//! time).
//!
//! The GEMM kernels underneath (the `gemm` crate, through candle) break that in two ways, both
//! measured (`policy/tests/networks.rs`): a right-hand side held column by column (a
//! transposed weight) takes another kernel when the left-hand side has few rows, and a depth
//! over 512 is split into blocks whose size depends on the row and column counts. So the
//! right-hand side is made row-major, and a deep product is summed from products of at most
//! [`MAX_DEPTH`], each of which the kernels compute in one block whatever its shape.

use candle_core::{Result, Tensor};

/// The deepest product the GEMM kernels compute in one block for every row and column count.
pub const MAX_DEPTH: usize = 512;

/// `lhs (M, K) x rhs (K, N)`, each element summed over `K` in an order that depends on `K`
/// alone.
pub fn product(lhs: &Tensor, rhs: &Tensor) -> Result<Tensor> {
    let rhs = if rhs.is_contiguous() { rhs.clone() } else { rhs.contiguous()? };
    let depth = lhs.dim(1)?;
    if depth <= MAX_DEPTH {
        return lhs.matmul(&rhs);
    }
    let mut sum: Option<Tensor> = None;
    for start in (0..depth).step_by(MAX_DEPTH) {
        let len = MAX_DEPTH.min(depth - start);
        let part = lhs.narrow(1, start, len)?.matmul(&rhs.narrow(0, start, len)?)?;
        sum = Some(match sum {
            Some(sum) => (sum + part)?,
            None => part,
        });
    }
    Ok(sum.expect("a depth over MAX_DEPTH has a first block"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn bits(t: &Tensor) -> Vec<u32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn rows_and_columns_are_computed_alike_in_any_company() {
        let device = Device::Cpu;
        // (rows, depth, columns): few rows against a transposed weight, and depths over 512
        for (m, k, n) in [(1, 64, 64), (4, 64, 64), (16, 64, 192), (64, 1280, 16), (8, 288, 196), (2, 700, 3)] {
            let lhs = Tensor::randn(0f32, 1.0, (5 * m, k), &device).unwrap();
            let weight = Tensor::randn(0f32, 1.0, (5 * n, k), &device).unwrap();
            let rhs = weight.t().unwrap();
            let whole = product(&lhs, &rhs).unwrap();
            let corner = product(&lhs.narrow(0, 0, m).unwrap(), &rhs.narrow(1, 0, n).unwrap()).unwrap();
            let cut = whole.narrow(0, 0, m).unwrap().narrow(1, 0, n).unwrap();
            assert_eq!(bits(&corner), bits(&cut), "{m}x{k}x{n}");
            let plain = lhs.matmul(&rhs.contiguous().unwrap()).unwrap();
            let gap = (plain - &whole).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-3, "{m}x{k}x{n}: {gap}");
        }
    }
}
