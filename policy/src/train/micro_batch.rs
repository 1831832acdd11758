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
use rayon::prelude::*;

use crate::model::{DiffusionModel, ObsBatch};

/// Samples per micro-batch of a batch of `batch`: 32 where that still leaves two
/// micro-batches for two threads (from a batch of 64), 16 below. Measured on the shipped
/// configs at batch 256, 32 trains 1.2 times faster than 16 (its matrix products are
/// larger, and there are half as many gradients to sum) and 64 no faster than 32. The size
/// depends on the batch alone, never on the thread count, so a step is the same on any.
pub fn micro_batch_size(batch: usize) -> usize {
    if batch >= 64 { 32 } else { 16 }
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
    let mut parts = results.into_iter();
    let Some((mut loss, mut grads)) = parts.next() else {
        candle_core::bail!("a training batch needs at least one sample");
    };
    for (part_loss, part_grads) in parts {
        loss += part_loss;
        for var in vars {
            if let Some(g) = part_grads.get(var) {
                let sum = match grads.get(var) {
                    Some(total) => (total + g)?,
                    None => g.clone(),
                };
                grads.insert(var, sum);
            }
        }
    }
    Ok((loss, grads))
}
