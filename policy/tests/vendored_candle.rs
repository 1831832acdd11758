//! The changes the workspace makes to candle-core (see `vendor/README.md`), against the
//! results candle's own general paths give.

use candle_core::{DType, Device, Tensor};

#[test]
fn transposed_views_copy_to_the_same_values_as_element_by_element() {
    let device = Device::Cpu;
    for (shape, swap) in [
        (vec![5, 7], (0, 1)),
        (vec![40, 33], (0, 1)),
        (vec![3, 17, 18], (1, 2)),
        (vec![1, 2, 16, 31], (2, 3)),
        (vec![2, 1, 9, 2], (2, 3)),
        (vec![4, 6, 5], (0, 2)),
        (vec![1, 7], (0, 1)),
    ] {
        let count: usize = shape.iter().product();
        let x = Tensor::arange(0f32, count as f32, &device).unwrap().reshape(shape.as_slice()).unwrap();
        let view = x.transpose(swap.0, swap.1).unwrap();
        let copied = view.contiguous().unwrap();
        assert!(copied.is_contiguous());
        // the reference: the same view copied through f64, which takes candle's general path
        let reference = view.to_dtype(DType::F64).unwrap().to_dtype(DType::F32).unwrap();
        assert_eq!(copied.dims(), reference.dims(), "{shape:?} {swap:?}");
        let (a, b) = (
            copied.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            reference.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        );
        assert_eq!(a, b, "{shape:?} transposed {swap:?}");
    }
}

#[test]
fn products_of_transposed_views_have_the_gradients_of_products_of_copies() {
    let device = Device::Cpu;
    // a^T b^T for a (.., k, m) and b (.., n, k)
    for (a_shape, b_shape) in [(vec![5, 6], vec![7, 5]), (vec![3, 5, 6], vec![3, 7, 5]), (vec![1, 4], vec![9, 1])] {
        let a = candle_core::Var::randn(0f32, 1.0, a_shape.as_slice(), &device).unwrap();
        let b = candle_core::Var::randn(0f32, 1.0, b_shape.as_slice(), &device).unwrap();
        let (a_t, b_t) = (a.t().unwrap(), b.t().unwrap());
        let projection = Tensor::randn(0f32, 1.0, a_t.matmul(&b_t).unwrap().dims(), &device).unwrap();
        let gradients = |product: Tensor| (product * &projection).unwrap().sum_all().unwrap().backward().unwrap();
        // the views themselves (the changed path), and their copies (candle's own)
        let ours = gradients(a_t.matmul(&b_t).unwrap());
        let theirs = gradients(a_t.contiguous().unwrap().matmul(&b_t.contiguous().unwrap()).unwrap());
        for (name, var) in [("a", &a), ("b", &b)] {
            let (g, reference) = (ours.get(var).unwrap(), theirs.get(var).unwrap());
            assert!(g.is_contiguous(), "{a_shape:?} {b_shape:?}: {name}'s gradient is a strided view");
            let gap = (g - reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-5, "{a_shape:?} {b_shape:?}: {name}'s gradients differ by {gap}");
        }
    }
}

#[test]
fn small_wide_factors_get_the_gradient_of_the_plain_product() {
    let device = Device::Cpu;
    // (rows, columns, rhs columns): convolution kernels (O, 9 C) against patch matrices, and a
    // tall factor and one over 2^17 values, which keep candle's own order
    for (rows, columns, n) in [(8, 72, 300), (3, 40, 7), (1, 5, 9), (40, 3, 11), (128, 1100, 4)] {
        let lhs = candle_core::Var::randn(0f32, 1.0, (rows, columns), &device).unwrap();
        let rhs = Tensor::randn(0f32, 1.0, (columns, n), &device).unwrap();
        let rhs = candle_core::Var::from_tensor(&rhs).unwrap();
        let projection = Tensor::randn(0f32, 1.0, (rows, n), &device).unwrap();
        let product = lhs.matmul(&rhs).unwrap();
        let grads = (product * &projection).unwrap().sum_all().unwrap().backward().unwrap();
        // the gradients written out: projection x rhs^T and lhs^T x projection
        let expected_lhs = projection.matmul(&rhs.t().unwrap()).unwrap();
        let expected_rhs = lhs.t().unwrap().matmul(&projection).unwrap();
        for (name, var, expected) in [("lhs", &lhs, &expected_lhs), ("rhs", &rhs, &expected_rhs)] {
            let g = grads.get(var).unwrap();
            assert_eq!(g.dims(), expected.dims(), "{rows}x{columns}: {name}");
            // the same sums in the same order: the same values, bit for bit
            let (g, expected) = (
                g.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
                expected.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            );
            assert!(
                g.iter().zip(&expected).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{rows}x{columns} by {n}: {name}'s gradients differ"
            );
        }
    }
}

#[test]
fn large_elementwise_ops_on_rayon_workers_give_the_calling_threads_values() {
    use rayon::prelude::*;
    let device = Device::Cpu;
    // past candle's threshold for its own thread pool (64 Ki values), which rayon's workers
    // now leave alone
    let (x, y) =
        (Tensor::randn(0f32, 1.0, 1 << 17, &device).unwrap(), Tensor::randn(0f32, 1.0, 1 << 17, &device).unwrap());
    let op = || (&x * &y).unwrap().exp().unwrap().to_vec1::<f32>().unwrap();
    let reference = op();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let on_workers: Vec<Vec<f32>> = pool.install(|| (0..4).into_par_iter().map(|_| op()).collect());
    for values in on_workers {
        assert_eq!(values, reference);
    }
}
