//! The training loop's state: model, optimiser, EMA weights, step and the seeded generator of
//! batches, crops, diffusion steps and noise.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::{ParamsAdamW, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::adam_ema::AdamWithAverage;
use super::checkpoint::{self, MODEL_FILE, Normalizers, STATE_FILE, TrainState};
use super::micro_batch::loss_and_gradients;
use super::samples::TrainingData;
use crate::config::DiffusionConfig;
use crate::error::{PolicyError, Result};
use crate::init::SeededVarMap;
use crate::model::DiffusionModel;

/// Learning rate at `step`: linear warm-up to `peak`, then cosine decay to zero at `total`.
pub fn learning_rate(peak: f64, warmup: usize, total: usize, step: u64) -> f64 {
    let step = step as f64;
    if step < warmup as f64 {
        return peak * (step + 1.0) / warmup as f64;
    }
    let progress = ((step - warmup as f64) / (total.saturating_sub(warmup).max(1)) as f64).min(1.0);
    peak * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
}

/// A training run in progress.
pub struct Trainer {
    config: DiffusionConfig,
    varmap: VarMap,
    model: DiffusionModel,
    optimizer: AdamWithAverage,
    ema: HashMap<String, Tensor>,
    step: u64,
    /// The step of the last checkpoint this run saved (or resumed from).
    saved_step: Option<u64>,
    rng: ChaCha8Rng,
    device: Device,
}

impl Trainer {
    /// A fresh run of `config` (validated), its weights drawn from the config's seed.
    pub fn new(config: &DiffusionConfig, device: &Device) -> Result<Self> {
        config.validate()?;
        let varmap = VarMap::new();
        let store = SeededVarMap::new(varmap.clone(), config.seed);
        let model = DiffusionModel::new(config, store.builder(device))?;
        let params = ParamsAdamW {
            lr: learning_rate(config.learning_rate, config.warmup_steps, config.train_steps, 0),
            beta1: 0.9,
            beta2: 0.95,
            eps: 1e-8,
            weight_decay: config.weight_decay,
        };
        let optimizer = AdamWithAverage::new(&varmap, params);
        let ema = snapshot(&varmap)?;
        Ok(Self {
            config: config.clone(),
            varmap,
            model,
            optimizer,
            ema,
            step: 0,
            saved_step: None,
            rng: ChaCha8Rng::seed_from_u64(config.seed ^ 0x7ea1_0000),
            device: device.clone(),
        })
    }

    /// Carries on the run saved in `dir`: raw and EMA weights and the step (the optimiser's
    /// moments start afresh, and the generator is reseeded from the step).
    pub fn resume(config: &DiffusionConfig, dir: &Path, device: &Device) -> Result<Self> {
        let mut trainer = Self::new(config, device)?;
        let Some(state) = checkpoint::load_state(dir)? else {
            return Err(PolicyError::File {
                path: dir.join(checkpoint::STATE_JSON),
                reason: "no training state to resume".into(),
            });
        };
        checkpoint::load_into(&trainer.varmap, &dir.join(STATE_FILE), device)?;
        let ema_vars = VarMap::new();
        for (name, tensor) in &trainer.ema {
            ema_vars.data().lock().expect("lock").insert(name.clone(), candle_core::Var::from_tensor(tensor)?);
        }
        checkpoint::load_into(&ema_vars, &dir.join(MODEL_FILE), device)?;
        trainer.ema = snapshot(&ema_vars)?;
        trainer.step = state.step;
        trainer.saved_step = Some(state.step);
        trainer.rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x7ea1_0000 ^ state.step.wrapping_mul(0x9e37_79b9));
        Ok(trainer)
    }

    /// A fresh run of `config` whose weights start from the checkpoint in `dir` (fine-tuning:
    /// step 0 of a new schedule, a new optimiser, the EMA starting at those weights). The
    /// checkpoint must hold every variable of `config`'s model with its shape.
    pub fn from_checkpoint(config: &DiffusionConfig, dir: &Path, device: &Device) -> Result<Self> {
        let mut trainer = Self::new(config, device)?;
        checkpoint::load_into(&trainer.varmap, &dir.join(MODEL_FILE), device)?;
        trainer.ema = snapshot(&trainer.varmap)?;
        Ok(trainer)
    }

    /// Optimiser steps done.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// The model (raw weights).
    pub fn model(&self) -> &DiffusionModel {
        &self.model
    }

    /// One optimiser step on a random batch of `data`; returns the loss, or an error naming
    /// the step when it is not finite (nothing is updated then).
    pub fn train_step(&mut self, data: &TrainingData) -> Result<f32> {
        let c = &self.config;
        let indices: Vec<usize> = (0..c.batch_size).map(|_| self.rng.random_range(0..data.len())).collect();
        let (obs, actions) = data.batch(&indices, Some(&mut self.rng), &self.device)?;
        let steps: Vec<usize> = (0..c.batch_size).map(|_| self.rng.random_range(0..c.diffusion_steps)).collect();
        let noise: Vec<f32> = (0..actions.elem_count()).map(|_| StandardNormal.sample(&mut self.rng)).collect();
        let noise = Tensor::from_vec(noise, actions.dims(), &self.device)?;
        let vars = self.varmap.all_vars();
        let (value, grads) = loss_and_gradients(&self.model, &vars, &obs, &actions, &steps, &noise)?;
        if !value.is_finite() {
            return Err(PolicyError::NonFiniteLoss { step: self.step + 1, loss: value, kept: self.saved_step });
        }
        self.optimizer.set_learning_rate(learning_rate(c.learning_rate, c.warmup_steps, c.train_steps, self.step));
        self.optimizer.step(&grads, &mut self.ema, c.ema.decay(self.step + 1))?;
        self.step += 1;
        Ok(value)
    }

    /// Writes the checkpoint (EMA weights, config, normalisers) and the state to resume from,
    /// every file atomically.
    pub fn save(&mut self, dir: &Path, normalizers: &Normalizers, loss: f32) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(PolicyError::io(dir, "create the folder"))?;
        checkpoint::save_meta(dir, &self.config, normalizers)?;
        checkpoint::save_tensors(&dir.join(MODEL_FILE), &self.ema)?;
        checkpoint::save_tensors(&dir.join(STATE_FILE), &snapshot(&self.varmap)?)?;
        checkpoint::save_state(dir, &TrainState { step: self.step, loss })?;
        self.saved_step = Some(self.step);
        Ok(())
    }
}

/// Copies of every variable's current value.
pub(crate) fn snapshot(varmap: &VarMap) -> Result<HashMap<String, Tensor>> {
    varmap
        .data()
        .lock()
        .expect("var map lock")
        .iter()
        .map(|(name, var)| Ok((name.clone(), var.as_tensor().copy()?)))
        .collect()
}
