//! AdamW and the exponential moving average of the weights as one pass per variable.
//!
//! candle-nn's `AdamW` takes thirteen tensor ops per variable and step, and the EMA three more:
//! for the policies' hundred-odd small variables, some two thousand allocations and passes a
//! step, all on one thread after the batch's threads have finished (at batch 256 on two
//! threads, the part of the step that a second thread cannot share). Here each variable's
//! moments, weights and average are updated in one loop over its values, the variables side
//! by side on rayon's threads. The update is candle-nn's (decoupled weight decay, bias-corrected
//! moments), element by element; each variable's arithmetic is its own, so the step is the
//! same on any number of threads.

use std::collections::HashMap;

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use candle_nn::{ParamsAdamW, VarMap};
use multiversion::multiversion;
use rayon::prelude::*;

/// One variable with its name and AdamW moments.
struct Slot {
    name: String,
    var: Var,
    first: Vec<f32>,
    second: Vec<f32>,
}

/// AdamW over the variables of a `VarMap`, updating their averages as it steps.
pub struct AdamWithAverage {
    params: ParamsAdamW,
    slots: Vec<Slot>,
    steps: i32,
}

impl AdamWithAverage {
    /// An optimiser over every variable of `varmap` (in name order), its moments zero.
    pub fn new(varmap: &VarMap, params: ParamsAdamW) -> Self {
        let mut slots: Vec<Slot> = varmap
            .data()
            .lock()
            .expect("var map lock")
            .iter()
            .map(|(name, var)| Slot {
                name: name.clone(),
                var: var.clone(),
                first: vec![0.0; var.elem_count()],
                second: vec![0.0; var.elem_count()],
            })
            .collect();
        slots.sort_by(|a, b| a.name.cmp(&b.name));
        Self { params, slots, steps: 0 }
    }

    /// Sets the learning rate of the next steps.
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.params.lr = lr;
    }

    /// One AdamW step on `grads` (variables without a gradient keep their weights), then
    /// `average = decay average + (1 - decay) weights` for every variable named in `averages`.
    pub fn step(&mut self, grads: &GradStore, averages: &mut HashMap<String, Tensor>, decay: f64) -> Result<()> {
        self.steps += 1;
        let p = &self.params;
        let update = Update {
            lr: p.lr as f32,
            shrink: (1.0 - p.lr * p.weight_decay) as f32,
            beta1: p.beta1 as f32,
            beta2: p.beta2 as f32,
            scale_first: (1.0 / (1.0 - p.beta1.powi(self.steps))) as f32,
            scale_second: (1.0 / (1.0 - p.beta2.powi(self.steps))) as f32,
            eps: p.eps as f32,
            decay: decay as f32,
        };
        let averaged: Vec<Option<Tensor>> = self
            .slots
            .par_iter_mut()
            .map(|slot| update.apply(slot, grads.get(&slot.var), averages.get(&slot.name)))
            .collect::<Result<_>>()?;
        for (slot, average) in self.slots.iter().zip(averaged) {
            if let Some(average) = average {
                averages.insert(slot.name.clone(), average);
            }
        }
        Ok(())
    }
}

/// The constants of one step.
#[derive(Clone, Copy)]
struct Update {
    lr: f32,
    shrink: f32,
    beta1: f32,
    beta2: f32,
    scale_first: f32,
    scale_second: f32,
    eps: f32,
    decay: f32,
}

impl Update {
    /// Steps one variable; returns its new average if it has one.
    fn apply(&self, slot: &mut Slot, grad: Option<&Tensor>, average: Option<&Tensor>) -> Result<Option<Tensor>> {
        let shape = slot.var.shape().clone();
        let mut weights = slot.var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        if let Some(grad) = grad {
            let grad = grad.flatten_all()?.to_vec1::<f32>()?;
            if grad.len() != weights.len() {
                candle_core::bail!("{}: a gradient of {} values for {} weights", slot.name, grad.len(), weights.len());
            }
            adam(self, &mut weights, &grad, &mut slot.first, &mut slot.second);
            slot.var.set(&Tensor::from_vec(weights.clone(), &shape, slot.var.device())?)?;
        }
        let Some(average) = average else { return Ok(None) };
        let mut average = average.flatten_all()?.to_vec1::<f32>()?;
        blend(&mut average, &weights, self.decay);
        Ok(Some(Tensor::from_vec(average, &shape, slot.var.device())?))
    }
}

/// The AdamW update of `weights`, `first` and `second` moments from `grad`, all of one length.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn adam(u: &Update, weights: &mut [f32], grad: &[f32], first: &mut [f32], second: &mut [f32]) {
    let n = weights.len().min(grad.len()).min(first.len()).min(second.len());
    let (weights, grad, first, second) = (&mut weights[..n], &grad[..n], &mut first[..n], &mut second[..n]);
    for i in 0..n {
        let g = grad[i];
        first[i] = first[i] * u.beta1 + g * (1.0 - u.beta1);
        second[i] = second[i] * u.beta2 + g * g * (1.0 - u.beta2);
        let step = (first[i] * u.scale_first) / ((second[i] * u.scale_second).sqrt() + u.eps);
        weights[i] = weights[i] * u.shrink - step * u.lr;
    }
}

/// `average = decay average + (1 - decay) weights`.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn blend(average: &mut [f32], weights: &[f32], decay: f32) {
    for (a, &w) in average.iter_mut().zip(weights) {
        *a = *a * decay + w * (1.0 - decay);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use candle_nn::{AdamW, Optimizer};

    fn params() -> ParamsAdamW {
        ParamsAdamW { lr: 0.01, beta1: 0.9, beta2: 0.95, eps: 1e-8, weight_decay: 0.01 }
    }

    /// Two variables with equal starting values in two maps, and a loss of each map's pair.
    fn pair(device: &Device) -> (VarMap, Var, Var) {
        let varmap = VarMap::new();
        let a = Var::from_tensor(&Tensor::arange(0f32, 6.0, device).unwrap().reshape((2, 3)).unwrap()).unwrap();
        let b = Var::from_tensor(&Tensor::new(&[0.5f32, -1.5], device).unwrap()).unwrap();
        varmap.data().lock().unwrap().insert("a".into(), a.clone());
        varmap.data().lock().unwrap().insert("b".into(), b.clone());
        (varmap, a, b)
    }

    fn loss(a: &Var, b: &Var) -> Tensor {
        let spread = (a.as_tensor().sqr().unwrap().sum_all().unwrap() * 0.3).unwrap();
        (spread + b.as_tensor().sin().unwrap().sum_all().unwrap()).unwrap()
    }

    #[test]
    fn steps_as_candles_adamw_and_averages_the_weights() {
        let device = Device::Cpu;
        let (ours_map, a, b) = pair(&device);
        let (_, ra, rb) = pair(&device);
        let mut ours = AdamWithAverage::new(&ours_map, params());
        let mut reference = AdamW::new(vec![ra.clone(), rb.clone()], params()).unwrap();
        let mut averages: HashMap<String, Tensor> =
            [("a".to_string(), a.as_tensor().copy().unwrap()), ("b".to_string(), b.as_tensor().copy().unwrap())].into();
        let mut expected_a = a.as_tensor().copy().unwrap();
        for step in 0..5 {
            let lr = 0.01 * (step + 1) as f64;
            ours.set_learning_rate(lr);
            reference.set_learning_rate(lr);
            ours.step(&loss(&a, &b).backward().unwrap(), &mut averages, 0.75).unwrap();
            reference.step(&loss(&ra, &rb).backward().unwrap()).unwrap();
            expected_a = ((expected_a * 0.75).unwrap() + (ra.as_tensor() * 0.25).unwrap()).unwrap();
            for (ours, theirs) in [(&a, &ra), (&b, &rb)] {
                let gap = (ours.as_tensor() - theirs.as_tensor()).unwrap().abs().unwrap();
                let gap = gap.flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
                assert!(gap < 1e-6, "step {step}: weights differ by {gap}");
            }
            let gap = (&averages["a"] - &expected_a).unwrap().abs().unwrap();
            let gap = gap.flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-6, "step {step}: averages differ by {gap}");
        }
        assert_eq!(averages["b"].dims(), [2]);
        assert_eq!(a.dtype(), DType::F32);
    }
}
