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

/// Images a micro-batch holds, about: 32 samples of the transformer config's three views,
/// 16 of the U-Net config's two steps of three. Measured at batch 256 on two threads, this
/// size trains fastest on both shipped configs: with more, the two threads' activations
/// crowd each other out of the shared cache (the U-Net ran 1.13 times faster at 16 samples
/// than at 32, and 0.85 times as fast at 8); with fewer, the matrix products get too small
/// and there are more gradients to sum. (On one thread the U-Net is 5 % faster at 32.)
const IMAGES_PER_MICRO_BATCH: usize = 96;

/// Samples per micro-batch of a batch of `batch` samples of `images_per_sample` camera
/// images each: `IMAGES_PER_MICRO_BATCH` images' worth (between 8 and 32 samples), halved
/// where that would leave fewer than two micro-batches for two threads. The size depends on
/// the batch and the config alone, never on the thread count, so a step is the same on any.
pub fn micro_batch_size(batch: usize, images_per_sample: usize) -> usize {
    let size = (IMAGES_PER_MICRO_BATCH / images_per_sample.max(1)).clamp(8, 32);
    if batch >= 2 * size { size } else { (size / 2).max(8) }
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
    let &[_, obs_steps, views, ..] = obs.images.dims() else {
        candle_core::bail!("observation images of shape {:?}: expected (B, T, V, 3, H, W)", obs.images.dims());
    };
    let size = micro_batch_size(batch, obs_steps * views);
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
    fn micro_batches_hold_about_96_images_and_come_at_least_two_to_a_batch() {
        // the shipped transformer config (3 images a sample) and U-Net config (6)
        assert_eq!(micro_batch_size(256, 3), 32);
        assert_eq!(micro_batch_size(256, 6), 16);
        assert_eq!(micro_batch_size(32, 3), 16);
        assert_eq!(micro_batch_size(32, 6), 16);
        assert_eq!(micro_batch_size(16, 6), 8);
        // one image a sample, or very many: the size stays between 8 and 32
        assert_eq!(micro_batch_size(256, 1), 32);
        assert_eq!(micro_batch_size(256, 40), 8);
        assert_eq!(micro_batch_size(4, 40), 8);
    }
}
