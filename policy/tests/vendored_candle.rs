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
