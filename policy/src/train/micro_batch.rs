//! The loss and gradients of one training batch, computed over micro-batches.
//!
//! Every layer of the policies treats its samples independently (GroupNorm, no BatchNorm),
//! so the batch's mean loss is the size-weighted mean of its micro-batches' losses and its
//! gradient the same mean of theirs. Computed whole, a batch of 256 makes every activation,
//! convolution patch matrix and gradient buffer tens of megabytes, and each op streams them
//! through main memory: per-sample cost rose with the batch. Micro-batches keep each
//! forward and backward pass within the caches, and they run on rayon's threads side by
//! side, which is where a second thread pays (a micro-batch's ops alone are too small to
//! split well). Each micro-batch's gradients depend only on its samples, and they are summed
//! in micro-batch order, so the step is the same on any number of threads.

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use multiversion::multiversion;
use rayon::prelude::*;

use crate::model::{DiffusionModel, ObsBatch};
use crate::nets::storage::with_contiguous_f32;

/// Samples a micro-batch holds. The image encoders take a micro-batch's images a few at a
/// time (`ViewEncoder`), so its size no longer sets their working set, only the denoiser's
/// and how many gradients there are to sum. Measured at batch 256: the U-Net config trains
/// 1.05 to 1.09 times faster on one thread and 1.07 to 1.11 on two with 32 samples than with
/// 16 (the transformer config already ran 32). With 64, both ran 0.67 to 0.77 times as fast
/// on two threads while candle's own thread pool competed with rayon's for the cores; with
/// that fixed (`vendor/README.md`), 64 came out 1.1 to 1.3 times faster on two threads in two
/// rounds on a shared machine, not yet measured enough to change the size.
const SAMPLES_PER_MICRO_BATCH: usize = 32;

/// Samples per micro-batch of a batch of `batch` samples: `SAMPLES_PER_MICRO_BATCH`, halved
/// where that would leave fewer than two micro-batches for two threads. The size depends on
/// the batch alone, never on the thread count, so a step is the same on any.
pub fn micro_batch_size(batch: usize) -> usize {
    if batch >= 2 * SAMPLES_PER_MICRO_BATCH { SAMPLES_PER_MICRO_BATCH } else { SAMPLES_PER_MICRO_BATCH / 2 }
}

/// The mean loss of the batch and its gradients with respect to `vars`.
pub fn loss_and_gradients(
    model: &DiffusionModel,
    vars: &[Var],
    obs: &ObsBatch,
    actions: &Tensor,
    steps: &[usize],
    noise: &Tensor,
) -> Result<(f32, GradStore)> {
    let batch = steps.len();
    let size = micro_batch_size(batch);
    let parts: Vec<(usize, usize)> = (0..batch).step_by(size).map(|start| (start, size.min(batch - start))).collect();
    let results = parts
        .par_iter()
        .map(|&(start, len)| {
            let part =
                ObsBatch { images: obs.images.narrow(0, start, len)?, proprio: obs.proprio.narrow(0, start, len)? };
            let loss = model.loss(
                &part,
                &actions.narrow(0, start, len)?,
                &steps[start..start + len],
                &noise.narrow(0, start, len)?,
            )?;
            let weighted = (loss * (len as f64 / batch as f64))?;
            Ok((weighted.to_scalar::<f32>()?, weighted.backward()?))
        })
        .collect::<Result<Vec<_>>>()?;
    let loss = results.iter().map(|(loss, _)| loss).sum();
    // each variable's gradients summed over the micro-batches in their order, the variables
    // on rayon's threads, in place (a tensor addition per micro-batch and variable allocated
    // a new gradient each time, on one thread, 5 % of a two-thread U-Net step)
    let sums = vars
        .par_iter()
        .map(|var| sum_in_order(results.iter().filter_map(|(_, grads)| grads.get(var))))
        .collect::<Result<Vec<_>>>()?;
    let Some((_, mut grads)) = results.into_iter().next() else {
        candle_core::bail!("a training batch needs at least one sample");
    };
    for (var, sum) in vars.iter().zip(sums) {
        if let Some(sum) = sum {
            grads.insert(var, sum);
        }
    }
    Ok((loss, grads))
}

/// The sum of `grads` (of one shape), added in order: `((g0 + g1) + g2) + ...`.
fn sum_in_order<'a>(mut grads: impl Iterator<Item = &'a Tensor>) -> Result<Option<Tensor>> {
    let Some(first) = grads.next() else { return Ok(None) };
    let Some(second) = grads.next() else { return Ok(Some(first.clone())) };
    let mut total = first.flatten_all()?.to_vec1::<f32>()?;
    for grad in std::iter::once(second).chain(grads) {
        if grad.dims() != first.dims() {
            candle_core::bail!("micro-batch gradients of shapes {:?} and {:?}", first.dims(), grad.dims());
        }
        with_contiguous_f32(&grad.contiguous()?, "gradient sum", |values| add_into(&mut total, values))?;
    }
    Ok(Some(Tensor::from_vec(total, first.shape(), first.device())?))
}

/// `total += values`, value by value.
#[multiversion(targets("x86_64+avx+avx2+fma"))]
fn add_into(total: &mut [f32], values: &[f32]) {
    for (t, &v) in total.iter_mut().zip(values) {
        *t += v;
    }
}

#[cfg(test)]
mod tests {
    use super::micro_batch_size;

    #[test]
    fn micro_batches_hold_32_samples_and_come_at_least_two_to_a_batch() {
        assert_eq!(micro_batch_size(256), 32);
        assert_eq!(micro_batch_size(64), 32);
        assert_eq!(micro_batch_size(63), 16);
        assert_eq!(micro_batch_size(32), 16);
        assert_eq!(micro_batch_size(16), 16);
        assert_eq!(micro_batch_size(4), 16);
    }
}
