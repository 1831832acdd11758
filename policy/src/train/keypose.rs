//! Training HoMeR's keypose policy on the point clouds recorded with demonstrations
//! (`m4d collect --point-clouds`), and running it. Each recorded cloud is a sample: the points
//! relative to the TCP (so a scene is the same wherever in the room it is), the proprioception
//! that does not depend on where the robot is (TCP orientation, gripper, arm joints), and the
//! labels of what to do from that step (`dataset::keyposes`): at a segment's last step, the
//! next segment's. The salient point is the cloud's point nearest the keypose position.
//!
//! A checkpoint is a folder with `config.json` ([`KeyposeTrainConfig`]), `model.safetensors`
//! (the weights) and `train_state.json` (the step and loss, to resume from).

use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::checkpoint::{self, MODEL_FILE, TrainState};
use super::trainer::{learning_rate, snapshot};
use crate::atomic::write_atomic;
use crate::config::read_config_file;
use crate::dataset::keyposes::{KeyposeMode, StepLabel, keypose_labels};
use crate::dataset::{EpisodeData, POINT_LEN, PROPRIO_FIELDS};
use crate::error::{PolicyError, Result};
use crate::init::SeededVarMap;
use crate::nets::keypose::{KeyposeConfig, KeyposeNet, KeyposeTarget};

/// The proprioception the keypose policy reads, by [`PROPRIO_FIELDS`] name.
pub const KEYPOSE_PROPRIO: [&str; 12] =
    ["ee_qw", "ee_qx", "ee_qy", "ee_qz", "gripper", "q1", "q2", "q3", "q4", "q5", "q6", "q7"];

/// The keypose network and its training.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KeyposeTrainConfig {
    /// Token width. Default 128.
    pub width: usize,
    /// Transformer blocks. Default 4.
    pub layers: usize,
    /// Attention heads. Default 4.
    pub heads: usize,
    /// Points read from each cloud (the first ones of its farthest point sample, itself a
    /// farthest point sample). Default 1024 (HoMeR's).
    pub points: usize,
    /// Peak learning rate. Default 3e-4.
    pub learning_rate: f64,
    /// AdamW weight decay. Default 1e-2.
    pub weight_decay: f64,
    /// Linear warm-up steps before the cosine decay. Default 100.
    pub warmup_steps: usize,
    /// Optimiser steps. Default 2000.
    pub train_steps: usize,
    /// Batch size. Default 16.
    pub batch_size: usize,
    /// Seed of initialisation and batching. Default 0.
    pub seed: u64,
}

impl Default for KeyposeTrainConfig {
    fn default() -> Self {
        Self {
            width: 128,
            layers: 4,
            heads: 4,
            points: 1024,
            learning_rate: 3e-4,
            weight_decay: 1e-2,
            warmup_steps: 100,
            train_steps: 2000,
            batch_size: 16,
            seed: 0,
        }
    }
}

fn bad(field: &'static str, reason: impl Into<String>) -> PolicyError {
    PolicyError::Config { field, reason: reason.into() }
}

impl KeyposeTrainConfig {
    /// The network's sizes.
    pub fn network(&self) -> KeyposeConfig {
        KeyposeConfig { width: self.width, layers: self.layers, heads: self.heads, proprio_dim: KEYPOSE_PROPRIO.len() }
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("width", self.width),
            ("layers", self.layers),
            ("heads", self.heads),
            ("points", self.points),
            ("train_steps", self.train_steps),
            ("batch_size", self.batch_size),
        ] {
            if value == 0 {
                return Err(bad(field, "must be at least 1"));
            }
        }
        // past these, a run would only exhaust memory: refused before anything is allocated
        for (field, value, max) in
            [("width", self.width, 8_192), ("points", self.points, 65_536), ("batch_size", self.batch_size, 65_536)]
        {
            if value > max {
                return Err(bad(field, format!("must be at most {max}, got {value}")));
            }
        }
        if !self.width.is_multiple_of(self.heads) {
            return Err(bad("heads", format!("width {} must be divisible by heads {}", self.width, self.heads)));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(bad("learning_rate", format!("{} must be positive", self.learning_rate)));
        }
        Ok(())
    }

    /// Reads and validates a config file (JSON or TOML by extension).
    pub fn load(path: &Path) -> Result<Self> {
        let config: Self = read_config_file(path)?;
        config.validate().map_err(|e| PolicyError::File { path: path.to_owned(), reason: e.to_string() })?;
        Ok(config)
    }
}

/// The keypose policy's proprioception from a full proprioception vector.
pub fn keypose_proprio(proprio: &[f64]) -> Vec<f32> {
    KEYPOSE_PROPRIO
        .iter()
        .map(|name| proprio[PROPRIO_FIELDS.iter().position(|f| f == name).expect("a proprio field")] as f32)
        .collect()
}

/// The first `n` points of a flat world-frame cloud, their positions relative to `tcp`.
fn relative_points(cloud: &[f32], n: usize, tcp: [f64; 3]) -> Vec<f32> {
    let mut points = cloud[..n * POINT_LEN].to_vec();
    for point in points.chunks_exact_mut(POINT_LEN) {
        for d in 0..3 {
            point[d] = (f64::from(point[d]) - tcp[d]) as f32;
        }
    }
    points
}

/// One training sample.
#[derive(Debug, Clone)]
struct Sample {
    /// `points * POINT_LEN` values, positions relative to the TCP.
    points: Vec<f32>,
    proprio: Vec<f32>,
    salient: u32,
    /// Keypose position relative to the TCP.
    position: [f32; 3],
    rotation: [f32; 4],
    gripper: f32,
    mode: u32,
}

/// What to do from step `t`: its own label, or at the last step of a segment the next one's.
fn label_from(labels: &[StepLabel], t: usize) -> StepLabel {
    let own = labels[t];
    if own.keypose_step == t && own.mode != KeyposeMode::Terminate { labels[t + 1] } else { own }
}

/// The keypose samples of a set of demonstrations.
#[derive(Debug, Clone)]
pub struct KeyposeData {
    samples: Vec<Sample>,
    points: usize,
}

impl KeyposeData {
    /// The samples of every recorded cloud of `episodes`; an episode without clouds (or with
    /// fewer points than `config.points`, or phases without a HoMeR mode) is an error naming it.
    pub fn new(config: &KeyposeTrainConfig, episodes: &[EpisodeData]) -> Result<Self> {
        let mut samples = Vec::new();
        let width = PROPRIO_FIELDS.len();
        for episode in episodes {
            let name = || format!("episode seed {} of {}", episode.meta.seed, episode.meta.task);
            if episode.meta.cloud_points < config.points || episode.cloud_steps.is_empty() {
                return Err(bad(
                    "points",
                    format!(
                        "{} has {} clouds of {} points, {} points needed (record with m4d collect --point-clouds)",
                        name(),
                        episode.cloud_steps.len(),
                        episode.meta.cloud_points,
                        config.points
                    ),
                ));
            }
            let labels = keypose_labels(episode).ok_or_else(|| {
                bad("points", format!("{} has phases {:?} without a HoMeR mode", name(), episode.meta.phases))
            })?;
            for (k, &step) in episode.cloud_steps.iter().enumerate() {
                let t = step as usize;
                let proprio: Vec<f64> =
                    episode.proprio[t * width..(t + 1) * width].iter().map(|&v| f64::from(v)).collect();
                let tcp = [proprio[0], proprio[1], proprio[2]];
                let points = relative_points(episode.cloud(k), config.points, tcp);
                let label = label_from(&labels, t);
                let position: [f32; 3] = std::array::from_fn(|d| (f64::from(label.keypose[d]) - tcp[d]) as f32);
                let distance = |p: &[f32]| (0..3).map(|d| (p[d] - position[d]).powi(2)).sum::<f32>();
                let salient = points
                    .chunks_exact(POINT_LEN)
                    .enumerate()
                    .min_by(|a, b| distance(a.1).total_cmp(&distance(b.1)))
                    .map(|(i, _)| i as u32)
                    .expect("at least one point");
                samples.push(Sample {
                    points,
                    proprio: keypose_proprio(&proprio),
                    salient,
                    position,
                    rotation: std::array::from_fn(|d| label.keypose[3 + d]),
                    gripper: if label.keypose[7] > 0.5 { 1.0 } else { 0.0 },
                    mode: label.mode as u32,
                });
            }
        }
        if samples.is_empty() {
            return Err(PolicyError::EmptyDataset);
        }
        Ok(Self { samples, points: config.points })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// How many samples have each mode, in the order of `nets::keypose::MODE_NAMES`.
    pub fn mode_counts(&self) -> [usize; crate::nets::keypose::MODES] {
        let mut counts = [0; crate::nets::keypose::MODES];
        for sample in &self.samples {
            counts[sample.mode as usize] += 1;
        }
        counts
    }

    /// The batch of `indices`: points `(B, N, 6)`, proprioception `(B, P)` and the labels.
    pub fn batch(&self, indices: &[usize], device: &Device) -> Result<(Tensor, Tensor, KeyposeTarget)> {
        let b = indices.len();
        let picked: Vec<&Sample> = indices.iter().map(|&i| &self.samples[i]).collect();
        let flat = |f: &dyn Fn(&Sample) -> Vec<f32>| picked.iter().flat_map(|s| f(s)).collect::<Vec<f32>>();
        let points = Tensor::from_vec(flat(&|s| s.points.clone()), (b, self.points, POINT_LEN), device)?;
        let proprio = Tensor::from_vec(flat(&|s| s.proprio.clone()), (b, KEYPOSE_PROPRIO.len()), device)?;
        let target = KeyposeTarget {
            salient: Tensor::from_vec(picked.iter().map(|s| s.salient).collect::<Vec<u32>>(), b, device)?,
            position: Tensor::from_vec(flat(&|s| s.position.to_vec()), (b, 3), device)?,
            rotation: Tensor::from_vec(flat(&|s| s.rotation.to_vec()), (b, 4), device)?,
            gripper: Tensor::from_vec(flat(&|s| vec![s.gripper]), b, device)?,
            mode: Tensor::from_vec(picked.iter().map(|s| s.mode).collect::<Vec<u32>>(), b, device)?,
        };
        Ok((points, proprio, target))
    }
}

/// A keypose training run.
pub struct KeyposeTrainer {
    config: KeyposeTrainConfig,
    varmap: VarMap,
    net: KeyposeNet,
    optimizer: AdamW,
    step: u64,
    /// The step of the last checkpoint this run saved (or resumed from).
    saved_step: Option<u64>,
    rng: ChaCha8Rng,
    device: Device,
}

impl KeyposeTrainer {
    /// A fresh run of `config` (validated), its weights drawn from the config's seed.
    pub fn new(config: &KeyposeTrainConfig, device: &Device) -> Result<Self> {
        config.validate()?;
        let varmap = VarMap::new();
        let net = KeyposeNet::new(&config.network(), SeededVarMap::new(varmap.clone(), config.seed).builder(device))?;
        let params =
            ParamsAdamW { lr: config.learning_rate, weight_decay: config.weight_decay, ..ParamsAdamW::default() };
        let optimizer = AdamW::new(varmap.all_vars(), params)?;
        Ok(Self {
            config: config.clone(),
            varmap,
            net,
            optimizer,
            step: 0,
            saved_step: None,
            rng: ChaCha8Rng::seed_from_u64(config.seed ^ 0x6b65_7970),
            device: device.clone(),
        })
    }

    /// Carries on the run saved in `dir` (its weights and step; the optimiser's moments start
    /// afresh and the generator is reseeded from the step).
    pub fn resume(config: &KeyposeTrainConfig, dir: &Path, device: &Device) -> Result<Self> {
        let path = dir.join(checkpoint::CONFIG_FILE);
        // the schedule's length may change (a run carried on to more steps); nothing else
        let saved = KeyposeTrainConfig { train_steps: config.train_steps, ..KeyposeTrainConfig::load(&path)? };
        if saved != *config {
            return Err(PolicyError::File {
                path,
                reason: format!(
                    "the run was trained with another config ({}); resume it with its own (train_steps may differ), or train into another folder",
                    crate::differences::describe_differences(&saved, config)
                ),
            });
        }
        let mut trainer = Self::new(config, device)?;
        let state = checkpoint::load_state(dir)?.ok_or_else(|| PolicyError::File {
            path: dir.join(checkpoint::STATE_JSON),
            reason: "no training state to resume".into(),
        })?;
        checkpoint::load_into(&trainer.varmap, &dir.join(MODEL_FILE), device)?;
        trainer.step = state.step;
        trainer.saved_step = Some(state.step);
        trainer.rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x6b65_7970 ^ state.step.wrapping_mul(0x9e37_79b9));
        Ok(trainer)
    }

    /// Optimiser steps done.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// One optimiser step on a random batch of `data`; returns the loss, or an error naming
    /// the step when it is not finite (nothing is updated then).
    pub fn train_step(&mut self, data: &KeyposeData) -> Result<f32> {
        let c = &self.config;
        let indices: Vec<usize> = (0..c.batch_size).map(|_| self.rng.random_range(0..data.len())).collect();
        let (points, proprio, target) = data.batch(&indices, &self.device)?;
        let loss = self.net.forward(&points, &proprio)?.loss(&points, &target)?.total;
        let value = loss.to_scalar::<f32>()?;
        if !value.is_finite() {
            return Err(PolicyError::NonFiniteLoss { step: self.step + 1, loss: value, kept: self.saved_step });
        }
        self.optimizer.set_learning_rate(learning_rate(c.learning_rate, c.warmup_steps, c.train_steps, self.step));
        self.optimizer.backward_step(&loss)?;
        self.step += 1;
        Ok(value)
    }

    /// How closely the network predicts `count` samples of `data` spread evenly through it.
    pub fn score(&self, data: &KeyposeData, count: usize) -> Result<KeyposeScores> {
        score(&self.net, data, count, &self.device)
    }

    /// Writes the checkpoint (config, weights, step and loss) into `dir`, every file atomically.
    pub fn save(&mut self, dir: &Path, loss: f32) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(PolicyError::io(dir, "create the folder"))?;
        let config = serde_json::to_string_pretty(&self.config).expect("a config serializes");
        write_atomic(&dir.join(checkpoint::CONFIG_FILE), config.as_bytes())?;
        checkpoint::save_tensors(&dir.join(MODEL_FILE), &snapshot(&self.varmap)?)?;
        checkpoint::save_state(dir, &TrainState { step: self.step, loss })?;
        self.saved_step = Some(self.step);
        Ok(())
    }
}

/// How closely the network predicts its training labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyposeScores {
    /// Samples scored.
    pub samples: usize,
    /// Share of samples whose mode is right.
    pub mode_accuracy: f64,
    /// Share of samples whose gripper (open or closed) is right.
    pub gripper_accuracy: f64,
    /// Mean distance of the predicted keypose position from the label's, over the keypose
    /// samples (arm and base keyposes) (m).
    pub position_error: f64,
}

/// Scores `net` on `count` samples of `data` spread evenly through it.
fn score(net: &KeyposeNet, data: &KeyposeData, count: usize, device: &Device) -> Result<KeyposeScores> {
    let count = count.clamp(1, data.len());
    let indices: Vec<usize> = (0..count).map(|k| k * data.len() / count).collect();
    let (mut modes, mut grippers, mut distance, mut keyposes) = (0usize, 0usize, 0.0, 0usize);
    for chunk in indices.chunks(32) {
        let (points, proprio, _) = data.batch(chunk, device)?;
        let (position, _, gripper, mode) = net.forward(&points, &proprio)?.keypose(&points)?;
        let (position, gripper, mode): (Vec<Vec<f32>>, Vec<f32>, Vec<u32>) =
            (position.to_vec2()?, gripper.to_vec1()?, mode.to_vec1()?);
        for (k, &i) in chunk.iter().enumerate() {
            let sample = &data.samples[i];
            modes += usize::from(mode[k] == sample.mode);
            grippers += usize::from((gripper[k] > 0.5) == (sample.gripper > 0.5));
            if [KeyposeMode::ArmKeypose as u32, KeyposeMode::BaseKeypose as u32].contains(&sample.mode) {
                keyposes += 1;
                distance += (0..3).map(|d| f64::from(position[k][d] - sample.position[d]).powi(2)).sum::<f64>().sqrt();
            }
        }
    }
    Ok(KeyposeScores {
        samples: count,
        mode_accuracy: modes as f64 / count as f64,
        gripper_accuracy: grippers as f64 / count as f64,
        position_error: if keyposes == 0 { f64::NAN } else { distance / keyposes as f64 },
    })
}

/// A keypose prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypose {
    /// TCP position (m, world).
    pub position: [f64; 3],
    /// TCP orientation, a unit quaternion (w, x, y, z).
    pub rotation: [f64; 4],
    /// Probability that the gripper is open there.
    pub gripper_open: f64,
    /// What to do.
    pub mode: KeyposeMode,
}

/// A trained keypose policy.
pub struct KeyposePolicy {
    config: KeyposeTrainConfig,
    net: KeyposeNet,
    device: Device,
}

impl KeyposePolicy {
    /// The policy of the checkpoint in `dir`.
    pub fn load(dir: &Path) -> Result<Self> {
        let config = KeyposeTrainConfig::load(&dir.join(checkpoint::CONFIG_FILE))?;
        let device = Device::Cpu;
        let varmap = VarMap::new();
        let net = KeyposeNet::new(&config.network(), SeededVarMap::new(varmap.clone(), config.seed).builder(&device))?;
        checkpoint::load_into(&varmap, &dir.join(MODEL_FILE), &device)?;
        Ok(Self { config, net, device })
    }

    /// The config it was trained with.
    pub fn config(&self) -> &KeyposeTrainConfig {
        &self.config
    }

    /// How closely the policy predicts `count` samples of `data` spread evenly through it.
    pub fn score(&self, data: &KeyposeData, count: usize) -> Result<KeyposeScores> {
        score(&self.net, data, count, &self.device)
    }

    /// The keypose for a world-frame `cloud` (at least `config.points` points of
    /// [`POINT_LEN`] values) and the full proprioception (`PROPRIO_FIELDS`).
    pub fn predict(&self, cloud: &[f32], proprio: &[f64]) -> Result<Keypose> {
        let n = self.config.points;
        if cloud.len() < n * POINT_LEN {
            return Err(PolicyError::Shape {
                what: "point cloud values".into(),
                expected: n * POINT_LEN,
                got: cloud.len(),
            });
        }
        if proprio.len() != PROPRIO_FIELDS.len() {
            return Err(PolicyError::Shape {
                what: "proprio".into(),
                expected: PROPRIO_FIELDS.len(),
                got: proprio.len(),
            });
        }
        let tcp = [proprio[0], proprio[1], proprio[2]];
        let points = Tensor::from_vec(relative_points(cloud, n, tcp), (1, n, POINT_LEN), &self.device)?;
        let own = Tensor::from_vec(keypose_proprio(proprio), (1, KEYPOSE_PROPRIO.len()), &self.device)?;
        let (position, rotation, gripper, mode) = self.net.forward(&points, &own)?.keypose(&points)?;
        let position: Vec<f32> = position.flatten_all()?.to_vec1()?;
        let rotation: Vec<f32> = rotation.flatten_all()?.to_vec1()?;
        let gripper: Vec<f32> = gripper.to_vec1()?;
        let mode: Vec<u32> = mode.to_vec1()?;
        Ok(Keypose {
            position: std::array::from_fn(|d| f64::from(position[d]) + tcp[d]),
            rotation: std::array::from_fn(|d| f64::from(rotation[d])),
            gripper_open: f64::from(gripper[0]),
            mode: KeyposeMode::from_index(mode[0] as usize).expect("the mode head has one logit per mode"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DatasetSpec, EE_GOAL_LEN, EpisodeData, JOINT_VELOCITY_LEN};

    /// An episode of `phases` whose TCP moves 0.1 m in x a step, with a cloud at `cloud_steps`:
    /// `n` points spread along x, the gripper closing after the grasp.
    fn episode(phases: &[&str], cloud_steps: &[usize], n: usize) -> EpisodeData {
        let spec = DatasetSpec::bare("pick-place-easy", n);
        let mut data = EpisodeData::new(spec.episode_meta(7));
        for (t, phase) in phases.iter().enumerate() {
            let mut proprio = [0.0; 19];
            proprio[0] = 0.1 * t as f64;
            proprio[3] = 1.0;
            proprio[18] = if *phase == "carry" { 0.0 } else { 1.0 };
            data.push(&[], &proprio, &[0.0; EE_GOAL_LEN], &[0.0; JOINT_VELOCITY_LEN], phase).unwrap();
            if cloud_steps.contains(&t) {
                let cloud: Vec<f32> = (0..n).flat_map(|i| [0.1 * i as f32, 0.0, 0.5, 0.5, 0.5, 0.5]).collect();
                data.attach_cloud(t, &cloud).unwrap();
            }
        }
        data
    }

    #[test]
    fn clouds_round_trip_and_become_samples_of_what_comes_next() {
        let phases = ["navigate", "navigate", "navigate", "grasp", "grasp", "carry", "carry", "place"];
        let data = episode(&phases, &[0, 2, 3, 5, 7], 16);
        // the file keeps the clouds; a bad attachment changes nothing
        let read = EpisodeData::from_bytes(&data.to_bytes().unwrap()).unwrap();
        assert_eq!(read, data);
        let mut copy = data.clone();
        assert!(copy.attach_cloud(7, &vec![0.0; 16 * POINT_LEN]).is_err(), "a step with a cloud already");
        assert!(copy.attach_cloud(8, &vec![0.0; 16 * POINT_LEN]).is_err(), "a step not recorded");
        assert!(copy.attach_cloud(7, &[0.0; 5]).is_err());
        assert_eq!(copy, data);

        let config =
            KeyposeTrainConfig { width: 16, layers: 1, heads: 2, points: 8, batch_size: 4, ..Default::default() };
        let samples = KeyposeData::new(&config, std::slice::from_ref(&data)).unwrap();
        use KeyposeMode::*;
        let modes: Vec<u32> = samples.samples.iter().map(|s| s.mode).collect();
        // step 0: navigate on; step 2 ends navigate: go dense; step 3: dense; 5: carry; 7: the end
        assert_eq!(modes, [BaseKeypose, Dense, Dense, ArmKeypose, Terminate].map(|m| m as u32));
        // step 0's keypose is the TCP at step 2, 0.2 m ahead: the point 0.2 m ahead of the TCP
        assert_eq!(samples.samples[0].position, [0.2, 0.0, 0.0]);
        assert_eq!(samples.samples[0].salient, 2);
        assert_eq!(samples.samples[0].points[2 * POINT_LEN], 0.2 - 0.0, "points relative to the TCP");
        assert_eq!(samples.samples[3].points[0], -0.5, "the TCP is at 0.5 m at step 5");
        assert_eq!(samples.samples[3].gripper, 0.0, "carry ends closed");
        assert_eq!(samples.mode_counts(), [1, 2, 1, 1]);

        // too few points, or no clouds, name the episode
        let error = KeyposeData::new(&KeyposeTrainConfig { points: 32, ..config.clone() }, &[data]).unwrap_err();
        assert!(error.to_string().contains("episode seed 7 of pick-place-easy"), "{error}");
    }

    #[test]
    fn a_trained_checkpoint_resumes_and_predicts() {
        let phases = ["navigate", "navigate", "navigate", "grasp", "grasp", "carry", "carry", "place"];
        let data = episode(&phases, &[0, 1, 2, 3, 4, 5, 6, 7], 16);
        let config = KeyposeTrainConfig {
            width: 16,
            layers: 1,
            heads: 2,
            points: 16,
            batch_size: 4,
            train_steps: 6,
            warmup_steps: 1,
            ..Default::default()
        };
        let samples = KeyposeData::new(&config, std::slice::from_ref(&data)).unwrap();
        let device = Device::Cpu;
        let dir = tempfile::tempdir().unwrap();
        let mut trainer = KeyposeTrainer::new(&config, &device).unwrap();
        let losses: Vec<f32> = (0..3).map(|_| trainer.train_step(&samples).unwrap()).collect();
        trainer.save(dir.path(), losses[2]).unwrap();
        let mut resumed = KeyposeTrainer::resume(&config, dir.path(), &device).unwrap();
        assert_eq!(resumed.step(), 3);
        resumed.train_step(&samples).unwrap();

        // the same seed trains the same weights
        let mut again = KeyposeTrainer::new(&config, &device).unwrap();
        let repeated: Vec<f32> = (0..3).map(|_| again.train_step(&samples).unwrap()).collect();
        assert_eq!(repeated, losses);

        let policy = KeyposePolicy::load(dir.path()).unwrap();
        let scores = policy.score(&samples, 100).unwrap();
        assert_eq!(scores.samples, samples.len());
        assert!((0.0..=1.0).contains(&scores.mode_accuracy) && scores.position_error.is_finite(), "{scores:?}");
        assert_eq!(resumed.score(&samples, 3).unwrap().samples, 3);
        let proprio: Vec<f64> = data.proprio[..19].iter().map(|&v| f64::from(v)).collect();
        let keypose = policy.predict(data.cloud(0), &proprio).unwrap();
        let norm: f64 = keypose.rotation.iter().map(|q| q * q).sum();
        assert!((norm - 1.0).abs() < 1e-5 && (0.0..=1.0).contains(&keypose.gripper_open), "{keypose:?}");
        assert!(policy.predict(&data.cloud(0)[..12], &proprio).is_err(), "too few points");
        assert!(policy.predict(data.cloud(0), &proprio[..5]).is_err(), "short proprio");
    }
}
