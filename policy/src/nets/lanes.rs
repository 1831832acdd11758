//! Sums over f32 slices in eight interleaved lanes.
//!
//! A plain `iter().sum()` adds one value at a time into one accumulator; the compiler may not
//! reorder floating-point additions, so it runs at the adder's latency, one value every few
//! cycles. Eight accumulators (value `i` into lane `i % 8`, the lanes added at the end in a
//! fixed order) are one vector register's worth: the same result on every run, and the loop
//! vectorises. Compiled for AVX2 as well and picked at run time. The loops are plain `for`
//! loops: `map(..).sum()` runs through an out-of-line `fold` compiled for the baseline target,
//! outside the AVX2 path.

use multiversion::multiversion;

const LANES: usize = 8;

/// The lanes of `lanes` added in a fixed order.
#[inline(always)]
fn fold(lanes: [f32; LANES]) -> f32 {
    ((lanes[0] + lanes[4]) + (lanes[1] + lanes[5])) + ((lanes[2] + lanes[6]) + (lanes[3] + lanes[7]))
}

/// Sum of `values`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
pub fn sum(values: &[f32]) -> f32 {
    sum_inline(values)
}

/// `sum`, inlined into its caller (see `centred_dot_inline`).
#[inline(always)]
pub fn sum_inline(values: &[f32]) -> f32 {
    let mut lanes = [0f32; LANES];
    let chunks = values.chunks_exact(LANES);
    let mut tail = 0f32;
    for &v in chunks.remainder() {
        tail += v;
    }
    for chunk in chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane += v;
        }
    }
    fold(lanes) + tail
}

/// Sum of `(v - mean)^2` over `values`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
pub fn squared_deviations(values: &[f32], mean: f32) -> f32 {
    squared_deviations_inline(values, mean)
}

/// `squared_deviations`, inlined into its caller (see `centred_dot_inline`).
#[inline(always)]
pub fn squared_deviations_inline(values: &[f32], mean: f32) -> f32 {
    let mut lanes = [0f32; LANES];
    let chunks = values.chunks_exact(LANES);
    let mut tail = 0f32;
    for &v in chunks.remainder() {
        tail += (v - mean) * (v - mean);
    }
    for chunk in chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane += (v - mean) * (v - mean);
        }
    }
    fold(lanes) + tail
}

/// Sum of `a_i (b_i - centre)`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
pub fn centred_dot(a: &[f32], b: &[f32], centre: f32) -> f32 {
    centred_dot_inline(a, b, centre)
}

/// `centred_dot`, inlined into its caller and compiled for the caller's target: for the short
/// rows of kernels that are themselves compiled for AVX2, where a dispatched call per row
/// would cost more than the row.
#[inline(always)]
pub fn centred_dot_inline(a: &[f32], b: &[f32], centre: f32) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut lanes = [0f32; LANES];
    let (chunks_a, chunks_b) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let mut tail = 0f32;
    for (&x, &y) in chunks_a.remainder().iter().zip(chunks_b.remainder()) {
        tail += x * (y - centre);
    }
    for (ca, cb) in chunks_a.zip(chunks_b) {
        for ((lane, &x), &y) in lanes.iter_mut().zip(ca).zip(cb) {
            *lane += x * (y - centre);
        }
    }
    fold(lanes) + tail
}

/// Sum of `a_i b_i`.
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    centred_dot(a, b, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_sums_agree_with_plain_sums_at_every_length() {
        for n in [0, 1, 7, 8, 9, 16, 100, 1001] {
            let a: Vec<f32> = (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.25).collect();
            let b: Vec<f32> = (0..n).map(|i| ((i * 13 % 7) as f32 - 3.0) * 0.5).collect();
            let plain_sum: f64 = a.iter().map(|&v| v as f64).sum();
            let plain_dot: f64 = a.iter().zip(&b).map(|(&x, &y)| (x * y) as f64).sum();
            let mean = 0.3f32;
            let plain_squares: f64 = a.iter().map(|&v| ((v - mean) * (v - mean)) as f64).sum();
            assert!((sum(&a) as f64 - plain_sum).abs() < 1e-3, "sum of {n}");
            assert!((dot(&a, &b) as f64 - plain_dot).abs() < 1e-3, "dot of {n}");
            let plain_centred: f64 = a.iter().zip(&b).map(|(&x, &y)| (x * (y - mean)) as f64).sum();
            assert!((centred_dot(&a, &b, mean) as f64 - plain_centred).abs() < 1e-3, "centred dot of {n}");
            assert!((squared_deviations(&a, mean) as f64 - plain_squares).abs() < 1e-3, "squares of {n}");
        }
    }
}
