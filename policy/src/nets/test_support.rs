//! Checks shared by the layer tests: a layer of ours against a reference, values and
//! gradients.

use candle_core::{Device, Module, Tensor, Var};
use candle_nn::VarMap;

/// The largest absolute difference between two tensors of one shape.
pub(crate) fn gap(a: &Tensor, b: &Tensor) -> f32 {
    (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

/// Asserts that `ours` and `reference` agree on `x`: their outputs, and the gradients of a
/// fixed random projection of the output with respect to the input and every variable of
/// `varmap` (which the two share).
pub(crate) fn assert_same_values_and_gradients(
    varmap: &VarMap,
    shape: &[usize],
    ours: &dyn Module,
    reference: &dyn Module,
    what: &str,
) {
    let device = Device::Cpu;
    let x = Var::randn(0f32, 1.0, shape, &device).unwrap();
    let (a, b) = (ours.forward(x.as_tensor()).unwrap(), reference.forward(x.as_tensor()).unwrap());
    assert_eq!(a.dims(), b.dims(), "{what}");
    assert!(gap(&a, &b) < 1e-4, "{what}: outputs differ by {}", gap(&a, &b));
    let projection = Tensor::randn(0f32, 1.0, a.dims(), &device).unwrap();
    let grads_a = (a * &projection).unwrap().sum_all().unwrap().backward().unwrap();
    let grads_b = (b * &projection).unwrap().sum_all().unwrap().backward().unwrap();
    let mut watched = varmap.all_vars();
    watched.push(x);
    for var in &watched {
        let (ga, gb) = (grads_a.get(var).expect("our gradient"), grads_b.get(var).expect("reference gradient"));
        assert!(gap(ga, gb) < 1e-3, "{what}: gradients of a {:?} variable differ by {}", var.dims(), gap(ga, gb));
    }
}
