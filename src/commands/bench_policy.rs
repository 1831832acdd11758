//! The policy part of `m4d bench`: per shipped config, the latency of one action chunk (DDIM
//! with the config's inference steps, batch of one, as an agent samples it) against the 50 ms
//! target, and training throughput in samples per second. Weights are freshly initialised and
//! the training data is synthetic: neither changes the arithmetic being timed.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use candle_core::{Device, Tensor};
use m4d_policy::DiffusionConfig;
use m4d_policy::dataset::{DatasetSpec, EpisodeData};
use m4d_policy::model::blank_obs;
use m4d_policy::train::{Trainer, TrainingData};
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// The chunk latency the policy issue asks for on two CPU cores (ms).
pub const CHUNK_TARGET_MS: f64 = 50.0;

/// Timings of one config.
#[derive(Serialize)]
pub struct PolicyReport {
    /// Config file name.
    pub config: String,
    /// Network and views, for the reader.
    pub network: String,
    /// Camera views.
    pub views: usize,
    /// DDIM steps per chunk.
    pub inference_steps: usize,
    /// Median latency of one chunk (ms).
    pub chunk_ms_median: f64,
    /// Chunk latency over the 50 ms target.
    pub ratio_to_target: f64,
    /// Chunk latency spread over the actions it yields (ms per env step).
    pub chunk_ms_per_action: f64,
    /// Training samples per second at the config's batch size.
    pub train_samples_per_second: f64,
    /// Threads candle computes with.
    pub threads: usize,
}

/// A synthetic dataset of the config's shapes.
fn synthetic_data(config: &DiffusionConfig) -> Result<TrainingData> {
    let size = config.image_size;
    let spec = DatasetSpec {
        task: "pick-place-easy".into(),
        object: "banana".into(),
        placement: "nominal".into(),
        agent: "expert".into(),
        controller: "rem-qp".into(),
        cameras: config.views.clone(),
        image_size: [size, size],
        env_dt: 0.1,
        goal_noise: 0.0,
        driver: None,
        joint_velocity_relabelled: false,
        cloud_points: 0,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut episodes = Vec::new();
    for seed in 0..2 {
        let mut episode = EpisodeData::new(spec.episode_meta(seed));
        for _ in 0..64 {
            let images: Vec<Vec<u8>> =
                config.views.iter().map(|_| (0..size * size * 3).map(|_| rng.random()).collect()).collect();
            let rgb: Vec<&[u8]> = images.iter().map(Vec::as_slice).collect();
            let proprio: Vec<f64> = (0..config.proprio_dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            let ee_goal = [rng.random(), rng.random(), rng.random(), 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
            let joint: Vec<f64> = (0..12).map(|_| rng.random_range(-1.0..1.0)).collect();
            episode.push(&rgb, &proprio, &ee_goal, &joint, "navigate")?;
        }
        episodes.push(episode);
    }
    Ok(TrainingData::new(config, &spec, &episodes)?)
}

/// Training samples per second of `config` at its batch size: `steps` timed optimiser steps
/// (crops, forward, loss, backward, AdamW, EMA) after one warm-up step.
pub fn train_samples_per_second(config: &DiffusionConfig, steps: usize) -> Result<f64> {
    let device = Device::Cpu;
    let data = synthetic_data(config).context("synthetic training data")?;
    let mut trainer = Trainer::new(config, &device)?;
    trainer.train_step(&data)?;
    let start = Instant::now();
    for _ in 0..steps {
        trainer.train_step(&data)?;
    }
    Ok((steps * config.batch_size) as f64 / start.elapsed().as_secs_f64())
}

/// Times the config in `path`.
pub fn bench_config(path: &Path, quick: bool) -> Result<PolicyReport> {
    let config = DiffusionConfig::load(path)?;
    let device = Device::Cpu;
    let train_samples_per_second = train_samples_per_second(&config, if quick { 2 } else { 15 })
        .with_context(|| format!("training {}", path.display()))?;

    let trainer = Trainer::new(&config, &device)?;
    let model = trainer.model();
    let obs = blank_obs(&config, 1, &device)?;
    let noise = Tensor::randn(0f32, 1.0, (1, config.horizon, config.action_dim()), &device)?;
    model.sample_ddim(&obs, &noise)?;
    let mut times: Vec<f64> = (0..if quick { 3 } else { 20 })
        .map(|_| {
            let start = Instant::now();
            model.sample_ddim(&obs, &noise).map(|_| start.elapsed().as_secs_f64() * 1e3)
        })
        .collect::<m4d_policy::Result<_>>()?;
    times.sort_by(f64::total_cmp);
    let chunk_ms_median = times[times.len() / 2];
    Ok(PolicyReport {
        config: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        network: format!("{:?}", config.network).to_lowercase(),
        views: config.views.len(),
        inference_steps: config.inference_steps,
        chunk_ms_median,
        ratio_to_target: chunk_ms_median / CHUNK_TARGET_MS,
        chunk_ms_per_action: chunk_ms_median / config.action_steps as f64,
        train_samples_per_second,
        threads: candle_core::utils::get_num_threads(),
    })
}

/// Arguments of `m4d bench-train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// The policy config to time.
    #[arg(long)]
    pub config: std::path::PathBuf,
    /// Batch size (default: the config's).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub batch: Option<u64>,
    /// Timed optimiser steps after one warm-up step.
    #[arg(long, default_value_t = 15, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub steps: u64,
}

/// Runs `m4d bench-train`: one JSON line with the training throughput of a config (threads as
/// `RAYON_NUM_THREADS` sets them), for comparing the trainer with other engines.
pub fn run_train(args: TrainArgs) -> Result<()> {
    let mut config = DiffusionConfig::load(&args.config)?;
    if let Some(batch) = args.batch {
        config.batch_size = batch as usize;
    }
    let rate = train_samples_per_second(&config, args.steps as usize)?;
    let line = serde_json::json!({
        "config": args.config.file_name().map(|n| n.to_string_lossy().into_owned()),
        "batch": config.batch_size,
        "threads": candle_core::utils::get_num_threads(),
        "samples_per_second": rate,
    });
    println!("{line}");
    Ok(())
}
