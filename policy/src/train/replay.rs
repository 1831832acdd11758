//! Open-loop replay on demonstration windows: how closely a policy's sampled chunks reproduce
//! the recorded actions from the recorded observations. A policy that cannot replay its own
//! training data will not do better in closed loop, so this is checked before any sweep.

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::samples::TrainingData;
use crate::error::Result;
use crate::model::DiffusionModel;

/// Windows sampled per forward pass.
const BATCH: usize = 32;

/// Per action dimension, the mean absolute error in normalised units ([-1, 1] spans each
/// dimension's data range) of the first `action_steps` actions of DDIM-sampled chunks against
/// the recorded ones, over `count` windows spread evenly through `data` (centre crops, noise
/// seeded by `seed`).
pub fn replay_errors(model: &DiffusionModel, data: &TrainingData, count: usize, seed: u64) -> Result<Vec<f64>> {
    let config = model.config();
    let device = Device::Cpu;
    let count = count.clamp(1, data.len());
    let windows: Vec<usize> = (0..count).map(|k| k * data.len() / count).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut totals = vec![0.0; config.action_dim()];
    let mut rows = 0usize;
    for chunk in windows.chunks(BATCH) {
        let (obs, actions) = data.batch(chunk, None, &device)?;
        let noise: Vec<f32> = (0..actions.elem_count()).map(|_| StandardNormal.sample(&mut rng)).collect();
        let sampled = model.sample_ddim(&obs, &Tensor::from_vec(noise, actions.dims(), &device)?)?;
        let executed = |t: &Tensor| t.narrow(1, 0, config.action_steps);
        let error = (executed(&sampled)? - executed(&actions)?)?.abs()?;
        let per_dim: Vec<f32> = error.sum((0, 1))?.to_vec1()?;
        for (total, e) in totals.iter_mut().zip(per_dim) {
            *total += e as f64;
        }
        rows += chunk.len() * config.action_steps;
    }
    Ok(totals.iter().map(|t| t / rows as f64).collect())
}

/// The mean over dimensions of [`replay_errors`].
pub fn replay_error(model: &DiffusionModel, data: &TrainingData, count: usize, seed: u64) -> Result<f64> {
    let errors = replay_errors(model, data, count, seed)?;
    Ok(errors.iter().sum::<f64>() / errors.len() as f64)
}
