//! Training on tiny recorded datasets: the data is checked against the config before training,
//! the loss falls, a run repeats bit for bit from its seed, checkpoints load and resume, and a
//! mismatched checkpoint names the file and the field.

use candle_core::{Device, Tensor};
use m4d_policy::dataset::{DatasetSpec, EpisodeData, EpisodeMeta};
use m4d_policy::train::{Checkpoint, Normalizers, Trainer, TrainingData, learning_rate};
use m4d_policy::{ActionSpace, DiffusionConfig, Network};

const SIZE: usize = 24;

fn spec() -> DatasetSpec {
    DatasetSpec {
        task: "reach-easy".into(),
        object: "banana".into(),
        placement: "nominal".into(),
        agent: "expert".into(),
        controller: "rem-qp".into(),
        cameras: vec!["wrist".into(), "front".into()],
        image_size: [SIZE, SIZE],
        env_dt: 0.1,
        goal_noise: 0.0,
        driver: None,
        joint_velocity_relabelled: false,
        cloud_points: 0,
    }
}

/// An episode whose joint-velocity actions follow its proprioception (a smooth ramp).
fn episode(seed: u64, steps: usize) -> EpisodeData {
    let meta = EpisodeMeta { success: true, ..spec().episode_meta(seed) };
    let mut data = EpisodeData::new(meta);
    for k in 0..steps {
        let phase = k as f64 / steps as f64;
        let images: Vec<Vec<u8>> =
            (0..2).map(|c| (0..SIZE * SIZE * 3).map(|p| ((p % 3) * 40 + k * 8 + c * 30) as u8).collect()).collect();
        let rgb: Vec<&[u8]> = images.iter().map(Vec::as_slice).collect();
        let proprio: Vec<f64> = (0..19).map(|i| phase + 0.01 * i as f64 + 0.1 * seed as f64).collect();
        let mut joint = [0.0; 12];
        joint[0] = 0.3 * (1.0 - phase);
        joint[3] = (phase * 3.0).sin() * 0.5;
        joint[10] = if phase < 0.5 { 1.0 } else { 0.0 };
        let ee_goal = [1.0 + phase, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, joint[10], 0.0];
        data.push(&rgb, &proprio, &ee_goal, &joint, "navigate").unwrap();
    }
    data
}

fn config(network: Network) -> DiffusionConfig {
    DiffusionConfig {
        network,
        action_space: ActionSpace::JointVelocity,
        views: vec!["wrist".into()],
        crop_size: 20,
        image_size: SIZE,
        horizon: 8,
        obs_steps: 2,
        action_steps: 4,
        width: 32,
        encoder_layers: 1,
        denoiser_layers: 2,
        heads: 4,
        encoder_channels: vec![8, 16],
        groups: 4,
        diffusion_steps: 20,
        inference_steps: 10,
        learning_rate: 3e-3,
        warmup_steps: 10,
        train_steps: 300,
        batch_size: 16,
        seed: 5,
        ..DiffusionConfig::default()
    }
}

#[test]
fn the_learning_rate_warms_up_then_decays_by_a_cosine() {
    assert!((learning_rate(1.0, 10, 110, 0) - 0.1).abs() < 1e-12);
    assert!((learning_rate(1.0, 10, 110, 9) - 1.0).abs() < 1e-12);
    assert!((learning_rate(1.0, 10, 110, 60) - 0.5).abs() < 1e-12);
    assert!(learning_rate(1.0, 10, 110, 110).abs() < 1e-12);
}

#[test]
fn a_dataset_that_does_not_fit_the_config_is_refused_before_training() {
    let episodes = [episode(0, 10)];
    let rear = DiffusionConfig { views: vec!["rear".into()], ..config(Network::Unet) };
    let error = TrainingData::new(&rear, &spec(), &episodes).unwrap_err().to_string();
    assert!(error.contains("views") && error.contains("rear"), "{error}");
    let bigger = DiffusionConfig { image_size: 32, crop_size: 28, ..config(Network::Unet) };
    let error = TrainingData::new(&bigger, &spec(), &episodes).unwrap_err().to_string();
    assert!(error.contains("image_size") && error.contains("24x24"), "{error}");
    // noise-injected demonstrations whose joint velocities are the executed ones teach ee_goal
    // policies only
    let noisy = DatasetSpec { goal_noise: 0.03, ..spec() };
    let error = TrainingData::new(&config(Network::Unet), &noisy, &episodes).unwrap_err().to_string();
    assert!(error.contains("action_space") && error.contains("goal noise 0.03"), "{error}");
    let ee_goal = DiffusionConfig { action_space: ActionSpace::EeGoal, ..config(Network::Unet) };
    assert!(TrainingData::new(&ee_goal, &noisy, &episodes).is_ok());
    // so are states another agent drove to (DAgger)
    let driven = DatasetSpec { driver: Some("runs/policy".into()), ..spec() };
    let error = TrainingData::new(&config(Network::Unet), &driven, &episodes).unwrap_err().to_string();
    assert!(error.contains("action_space") && error.contains("driven by 'runs/policy'"), "{error}");
    assert!(TrainingData::new(&ee_goal, &driven, &episodes).is_ok());
    // relabelled with the demonstrator's own joint velocities, both teach joint_velocity ones
    for spec in [noisy, driven] {
        let relabelled = DatasetSpec { joint_velocity_relabelled: true, ..spec };
        assert!(TrainingData::new(&config(Network::Unet), &relabelled, &episodes).is_ok());
    }
}

#[test]
fn training_repeats_from_its_seed_and_checkpoints_round_trip() {
    let device = Device::Cpu;
    let config = config(Network::Transformer);
    let episodes = [episode(0, 24)];
    let data = TrainingData::new(&config, &spec(), &episodes).unwrap();
    let normalizers = Normalizers { proprio: data.proprio_normalizer.clone(), action: data.action_normalizer.clone() };

    let run = |steps: usize| {
        let mut trainer = Trainer::new(&config, &device).unwrap();
        let losses: Vec<f32> = (0..steps).map(|_| trainer.train_step(&data).unwrap()).collect();
        (trainer, losses)
    };
    let (_, a) = run(5);
    let (mut trainer, b) = run(config.train_steps);
    assert_eq!(a[..], b[..5], "the same seed gives the same run, bit for bit");
    let early: f32 = b[..10].iter().sum::<f32>() / 10.0;
    let late: f32 = b[b.len() - 10..].iter().sum::<f32>() / 10.0;
    assert!(late < 0.5 * early, "loss {early} -> {late}");

    // checkpoint round trip and resume
    let dir = tempfile::tempdir().unwrap();
    trainer.save(dir.path(), &normalizers, *b.last().unwrap()).unwrap();
    let checkpoint = Checkpoint::load(dir.path(), &device).unwrap();
    assert_eq!(checkpoint.config, config);
    assert_eq!(checkpoint.normalizers, normalizers);
    let resumed = Trainer::resume(&config, dir.path(), &device).unwrap();
    assert_eq!(resumed.step(), config.train_steps as u64);

    // sampling from the checkpoint gives finite, clipped action chunks
    let (obs, actions) = data.batch(&[9], None, &device).unwrap();
    let noise = Tensor::randn(0f32, 1.0, actions.dims(), &device).unwrap();
    let sampled: Vec<f32> =
        checkpoint.model.sample_ddim(&obs, &noise).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    assert!(sampled.iter().all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-5));

    // fine-tuning starts at step 0 from the checkpoint's EMA weights: it samples the same chunks
    let slower = DiffusionConfig { learning_rate: 1e-5, ..config.clone() };
    let tuned = Trainer::from_checkpoint(&slower, dir.path(), &device).unwrap();
    assert_eq!(tuned.step(), 0);
    let from_tuned: Vec<f32> =
        tuned.model().sample_ddim(&obs, &noise).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    assert_eq!(from_tuned, sampled);
    let wider = DiffusionConfig { width: 64, ..config.clone() };
    let error = Trainer::from_checkpoint(&wider, dir.path(), &device).err().unwrap().to_string();
    assert!(error.contains("model.safetensors") && error.contains("shape"), "{error}");

    // a checkpoint that does not fit its config names the file and the field
    let wrong = DiffusionConfig { width: 64, ..config.clone() };
    std::fs::write(dir.path().join("config.json"), serde_json::to_string(&wrong).unwrap()).unwrap();
    let error = Checkpoint::load(dir.path(), &device).err().unwrap().to_string();
    assert!(error.contains("model.safetensors") && error.contains("shape"), "{error}");
    std::fs::write(dir.path().join("config.json"), r#"{"action_space": "teleport"}"#).unwrap();
    let error = Checkpoint::load(dir.path(), &device).err().unwrap().to_string();
    assert!(error.contains("config.json") && error.contains("teleport"), "{error}");
    std::fs::write(dir.path().join("config.json"), serde_json::to_string(&config).unwrap()).unwrap();
    let bytes = std::fs::read(dir.path().join("model.safetensors")).unwrap();
    std::fs::write(dir.path().join("model.safetensors"), &bytes[..bytes.len() / 2]).unwrap();
    let error = Checkpoint::load(dir.path(), &device).err().unwrap().to_string();
    assert!(error.contains("model.safetensors"), "{error}");
    std::fs::remove_file(dir.path().join("normalizer.json")).unwrap();
    let error = Checkpoint::load(dir.path(), &device).err().unwrap().to_string();
    assert!(error.contains("normalizer.json"), "{error}");
}

#[test]
fn the_unet_trains_too() {
    let device = Device::Cpu;
    let config = DiffusionConfig { train_steps: 60, ..config(Network::Unet) };
    let data = TrainingData::new(&config, &spec(), &[episode(1, 20), episode(2, 20)]).unwrap();
    let mut trainer = Trainer::new(&config, &device).unwrap();
    let losses: Vec<f32> = (0..config.train_steps).map(|_| trainer.train_step(&data).unwrap()).collect();
    let early: f32 = losses[..10].iter().sum::<f32>() / 10.0;
    let late: f32 = losses[losses.len() - 10..].iter().sum::<f32>() / 10.0;
    assert!(late < early, "loss {early} -> {late}");
}
