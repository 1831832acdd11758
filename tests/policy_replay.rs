//! A policy overfit on one short demonstration of the expert replays its actions closely from
//! the recorded observations (open loop), far closer than the same network before training.

use std::process::Command;

use candle_core::Device;
use m4d_policy::dataset::load_episodes;
use m4d_policy::train::{Checkpoint, Normalizers, Trainer, TrainingData, replay_error};
use m4d_policy::{ActionSpace, DiffusionConfig, Network};

#[test]
fn a_policy_overfit_on_one_episode_replays_its_actions() {
    let dir = tempfile::tempdir().unwrap();
    let data_dir = dir.path().join("data");
    let collected = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args(["collect", "--task", "reach-easy", "--episodes", "1", "--size", "24", "--out"])
        .arg(&data_dir)
        .output()
        .unwrap();
    assert!(collected.status.success(), "{}", String::from_utf8_lossy(&collected.stderr));
    let (spec, episodes) = load_episodes(&data_dir).unwrap();
    let config = DiffusionConfig {
        network: Network::Transformer,
        action_space: ActionSpace::EeGoal,
        views: vec!["wrist".into(), "front".into()],
        image_size: 24,
        crop_size: 22,
        horizon: 8,
        obs_steps: 2,
        action_steps: 4,
        width: 32,
        encoder_layers: 1,
        denoiser_layers: 2,
        heads: 4,
        encoder_channels: vec![8, 16],
        groups: 4,
        keypoints: 8,
        diffusion_steps: 20,
        inference_steps: 10,
        learning_rate: 2e-3,
        warmup_steps: 20,
        train_steps: 1500,
        batch_size: 16,
        seed: 3,
        ..DiffusionConfig::default()
    };
    let data = TrainingData::new(&config, &spec, &episodes).unwrap();
    let device = Device::Cpu;
    let mut trainer = Trainer::new(&config, &device).unwrap();
    let untrained = replay_error(trainer.model(), &data, 64, 0).unwrap();
    while trainer.step() < config.train_steps as u64 {
        trainer.train_step(&data).unwrap();
    }
    let normalizers = Normalizers { proprio: data.proprio_normalizer.clone(), action: data.action_normalizer.clone() };
    trainer.save(&dir.path().join("run"), &normalizers, 0.0).unwrap();
    let checkpoint = Checkpoint::load(&dir.path().join("run"), &device).unwrap();
    let trained = replay_error(&checkpoint.model, &data, 64, 0).unwrap();
    assert!(
        trained < 0.1 && trained < untrained / 4.0,
        "replay error {trained:.4} after training, {untrained:.4} before"
    );
}
