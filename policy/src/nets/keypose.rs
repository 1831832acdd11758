//! HoMeR's keypose network: a transformer over a coloured point cloud (xyz + rgb per point) and
//! a proprioception token. Per point it gives a salient-point logit and an offset from the
//! point to the keypose's position; from the proprio token, the keypose's rotation (a unit
//! quaternion), the gripper (a logit) and the mode (arm keypose, dense, terminate, base
//! keypose). The keypose's position is the most salient point plus its offset.
//!
//! Losses, as HoMeR trains it: cross-entropy of the salient point and of the mode, binary
//! cross-entropy of the gripper, mean squared error of the rotation and of the offsets.

use candle_core::{D, DType, Module, Result, Tensor};
use candle_nn::VarBuilder;
use candle_nn::ops::{log_softmax, sigmoid};

use super::activation::gelu;
use super::attention::Block;
use super::linear::{Linear, linear};
use super::norm::{LayerNorm, layer_norm};

/// The number of modes of the mode head.
pub const MODES: usize = 4;
/// What the mode head chooses among.
pub const MODE_NAMES: [&str; MODES] = ["arm_keypose", "dense", "terminate", "base_keypose"];

/// Sizes of the keypose network (HoMeR: 1024 points, 6 layers of width 512, 8 heads).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyposeConfig {
    /// Token width.
    pub width: usize,
    /// Transformer blocks.
    pub layers: usize,
    /// Attention heads (dividing `width`).
    pub heads: usize,
    /// Length of the proprioception vector.
    pub proprio_dim: usize,
}

/// What the network predicts for a batch.
#[derive(Debug, Clone)]
pub struct KeyposeOutput {
    /// `(B, N)` salient-point logits.
    pub salient_logits: Tensor,
    /// `(B, N, 3)` offsets from each point to the keypose position (m).
    pub offsets: Tensor,
    /// `(B, 4)` keypose rotation, a unit quaternion (w, x, y, z).
    pub rotation: Tensor,
    /// `(B)` gripper logit (positive: open).
    pub gripper_logit: Tensor,
    /// `(B, 4)` mode logits, in the order of [`MODE_NAMES`].
    pub mode_logits: Tensor,
}

/// The labels of a batch.
#[derive(Debug, Clone)]
pub struct KeyposeTarget {
    /// `(B)` u32 index of the salient point (the point nearest the keypose position).
    pub salient: Tensor,
    /// `(B, 3)` keypose position (m).
    pub position: Tensor,
    /// `(B, 4)` keypose rotation quaternion, w >= 0.
    pub rotation: Tensor,
    /// `(B)` gripper target, 1 open, 0 closed.
    pub gripper: Tensor,
    /// `(B)` u32 mode index.
    pub mode: Tensor,
}

/// The loss terms (scalars) and their sum.
#[derive(Debug, Clone)]
pub struct KeyposeLoss {
    /// Sum of the terms.
    pub total: Tensor,
    /// Cross-entropy of the salient point.
    pub salient: Tensor,
    /// Mean squared error of the offsets (every point's, towards the true position).
    pub offset: Tensor,
    /// Mean squared error of the rotation.
    pub rotation: Tensor,
    /// Binary cross-entropy of the gripper.
    pub gripper: Tensor,
    /// Cross-entropy of the mode.
    pub mode: Tensor,
}

/// The keypose network.
#[derive(Debug, Clone)]
pub struct KeyposeNet {
    point_in: Linear,
    point_hidden: Linear,
    proprio_in: Linear,
    blocks: Vec<Block>,
    norm: LayerNorm,
    salient: Linear,
    offset: Linear,
    rotation: Linear,
    gripper: Linear,
    mode: Linear,
}

impl KeyposeNet {
    /// A network of `config`, its weights in `vb`.
    pub fn new(config: &KeyposeConfig, vb: VarBuilder) -> Result<Self> {
        let w = config.width;
        if config.heads == 0 || !w.is_multiple_of(config.heads) {
            candle_core::bail!("keypose width {w} is not divisible by {} heads", config.heads);
        }
        Ok(Self {
            point_in: linear(6, w, vb.pp("point_in"))?,
            point_hidden: linear(w, w, vb.pp("point_hidden"))?,
            proprio_in: linear(config.proprio_dim, w, vb.pp("proprio_in"))?,
            blocks: (0..config.layers)
                .map(|i| Block::new(w, config.heads, false, vb.pp(format!("block{i}"))))
                .collect::<Result<_>>()?,
            norm: layer_norm(w, 1e-5, vb.pp("norm"))?,
            salient: linear(w, 1, vb.pp("salient"))?,
            offset: linear(w, 3, vb.pp("offset"))?,
            rotation: linear(w, 4, vb.pp("rotation"))?,
            gripper: linear(w, 1, vb.pp("gripper"))?,
            mode: linear(w, MODES, vb.pp("mode"))?,
        })
    }

    /// Predictions for `(B, N, 6)` points (xyz in metres, rgb in [0, 1]) and `(B, P)`
    /// proprioception.
    pub fn forward(&self, points: &Tensor, proprio: &Tensor) -> Result<KeyposeOutput> {
        let (b, n, _) = points.dims3()?;
        let point_tokens = self.point_hidden.forward(&gelu(&self.point_in.forward(points)?)?)?;
        let proprio_token = self.proprio_in.forward(proprio)?.unsqueeze(1)?;
        let mut x = Tensor::cat(&[&proprio_token, &point_tokens], 1)?;
        for block in &self.blocks {
            x = block.forward(&x, None)?;
        }
        let x = self.norm.forward(&x)?;
        let global = x.narrow(1, 0, 1)?.squeeze(1)?;
        let per_point = x.narrow(1, 1, n)?;
        let rotation = self.rotation.forward(&global)?;
        let norm = rotation.sqr()?.sum_keepdim(1)?.sqrt()?.clamp(1e-6, f64::INFINITY)?;
        Ok(KeyposeOutput {
            salient_logits: self.salient.forward(&per_point)?.reshape((b, n))?,
            offsets: self.offset.forward(&per_point)?,
            rotation: rotation.broadcast_div(&norm)?,
            gripper_logit: self.gripper.forward(&global)?.reshape(b)?,
            mode_logits: self.mode.forward(&global)?,
        })
    }
}

/// Mean cross-entropy of `(B, K)` logits against `(B)` u32 classes.
fn cross_entropy(logits: &Tensor, classes: &Tensor) -> Result<Tensor> {
    let picked = log_softmax(logits, D::Minus1)?.gather(&classes.unsqueeze(1)?, 1)?;
    picked.mean_all()?.neg()
}

impl KeyposeOutput {
    /// The losses against `target` for the batch's `points` (`(B, N, 6)`).
    pub fn loss(&self, points: &Tensor, target: &KeyposeTarget) -> Result<KeyposeLoss> {
        let xyz = points.narrow(2, 0, 3)?;
        let true_offsets = target.position.unsqueeze(1)?.broadcast_sub(&xyz)?;
        let offset = (&self.offsets - true_offsets)?.sqr()?.mean_all()?;
        let salient = cross_entropy(&self.salient_logits, &target.salient)?;
        let rotation = (&self.rotation - &target.rotation)?.sqr()?.mean_all()?;
        // binary cross-entropy from logits, stable: max(z, 0) - z y + log(1 + exp(-|z|))
        let z = &self.gripper_logit;
        let gripper = (z.relu()? - (z * &target.gripper)?)?.add(&z.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?)?;
        let gripper = gripper.mean_all()?;
        let mode = cross_entropy(&self.mode_logits, &target.mode)?;
        let total = (((&salient + &offset)? + &rotation)? + (&gripper + &mode)?)?;
        Ok(KeyposeLoss { total, salient, offset, rotation, gripper, mode })
    }

    /// The keypose of each batch row: the most salient point plus its offset `(B, 3)`, the
    /// rotation `(B, 4)`, the gripper opening probability `(B)` and the mode index `(B)`.
    pub fn keypose(&self, points: &Tensor) -> Result<(Tensor, Tensor, Tensor, Tensor)> {
        let best = self.salient_logits.argmax(D::Minus1)?.to_dtype(DType::U32)?;
        let index = best.reshape(((), 1, 1))?.broadcast_as((best.dim(0)?, 1, 3))?.contiguous()?;
        let xyz = points.narrow(2, 0, 3)?.contiguous()?;
        let position = (xyz.gather(&index, 1)? + self.offsets.contiguous()?.gather(&index, 1)?)?.squeeze(1)?;
        let mode = self.mode_logits.argmax(D::Minus1)?;
        Ok((position, self.rotation.clone(), sigmoid(&self.gripper_logit)?, mode))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{Device, Var};
    use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};

    use crate::init::SeededVarMap;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// A batch of scenes: random points on the floor and one small box whose top centre is the
    /// keypose; the gripper and mode follow from the box's colour.
    fn batch(rng: &mut ChaCha8Rng, b: usize, n: usize, device: &Device) -> (Tensor, Tensor, KeyposeTarget) {
        let (mut points, mut proprio, mut position, mut salient, mut gripper, mut mode) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..b {
            let centre = [rng.random_range(-0.5..0.5f32), rng.random_range(-0.5..0.5f32), 0.1f32];
            let red = rng.random_bool(0.5);
            let on_box = rng.random_range(0..n);
            for i in 0..n {
                if i == on_box || i % 8 == 0 {
                    let jitter = if i == on_box { 0.0 } else { 0.02 };
                    points.extend([
                        centre[0] + rng.random_range(-jitter..=jitter),
                        centre[1] + rng.random_range(-jitter..=jitter),
                        centre[2],
                    ]);
                    points.extend(if red { [0.9f32, 0.1, 0.1] } else { [0.1f32, 0.1, 0.9] });
                } else {
                    points.extend([rng.random_range(-0.6..0.6f32), rng.random_range(-0.6..0.6f32), 0.0]);
                    points.extend([0.5f32, 0.5, 0.5]);
                }
            }
            proprio.extend([0.0f32; 4]);
            position.extend(centre);
            salient.push(on_box as u32);
            gripper.push(if red { 1.0f32 } else { 0.0 });
            mode.push(if red { 0u32 } else { 1 });
        }
        let points = Tensor::from_vec(points, (b, n, 6), device).unwrap();
        let rotation = Tensor::from_vec([1.0f32, 0.0, 0.0, 0.0].repeat(b), (b, 4), device).unwrap();
        let target = KeyposeTarget {
            salient: Tensor::from_vec(salient, b, device).unwrap(),
            position: Tensor::from_vec(position, (b, 3), device).unwrap(),
            rotation,
            gripper: Tensor::from_vec(gripper, b, device).unwrap(),
            mode: Tensor::from_vec(mode, b, device).unwrap(),
        };
        (points, Tensor::from_vec(proprio, (b, 4), device).unwrap(), target)
    }

    #[test]
    fn shapes_losses_that_fall_and_a_keypose_near_the_target() {
        let device = Device::Cpu;
        let varmap = VarMap::new();
        let vb = SeededVarMap::new(varmap.clone(), 0).builder(&device);
        let config = KeyposeConfig { width: 32, layers: 2, heads: 4, proprio_dim: 4 };
        let net = KeyposeNet::new(&config, vb).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (points, proprio, target) = batch(&mut rng, 4, 64, &device);
        let out = net.forward(&points, &proprio).unwrap();
        assert_eq!(out.salient_logits.dims(), [4, 64]);
        assert_eq!(out.offsets.dims(), [4, 64, 3]);
        assert_eq!(out.rotation.dims(), [4, 4]);
        assert_eq!(out.gripper_logit.dims(), [4]);
        assert_eq!(out.mode_logits.dims(), [4, MODES]);
        let norms: Vec<f32> = out.rotation.sqr().unwrap().sum(1).unwrap().to_vec1().unwrap();
        assert!(norms.iter().all(|n| (n - 1.0).abs() < 1e-4), "{norms:?}");

        let vars: Vec<Var> = varmap.all_vars();
        let mut optimizer = AdamW::new(vars, ParamsAdamW { lr: 3e-3, ..ParamsAdamW::default() }).unwrap();
        let first = out.loss(&points, &target).unwrap().total.to_scalar::<f32>().unwrap();
        let mut last = None;
        for _ in 0..150 {
            let (points, proprio, target) = batch(&mut rng, 16, 64, &device);
            let loss = net.forward(&points, &proprio).unwrap().loss(&points, &target).unwrap();
            optimizer.backward_step(&loss.total).unwrap();
            last = Some(loss);
        }
        let last = last.unwrap();
        let scalar = |t: &Tensor| t.to_scalar::<f32>().unwrap();
        println!(
            "keypose loss {first:.3} -> {:.3} (salient {:.3}, offset {:.4}, rotation {:.4}, gripper {:.3}, mode {:.3})",
            scalar(&last.total),
            scalar(&last.salient),
            scalar(&last.offset),
            scalar(&last.rotation),
            scalar(&last.gripper),
            scalar(&last.mode)
        );
        assert!(scalar(&last.total) < 0.5 * first, "{first} -> {}", scalar(&last.total));
        assert!(scalar(&last.gripper) < 0.2 && scalar(&last.mode) < 0.2, "the colour decides gripper and mode");
        // the predicted keypose lands near the box's top on new scenes: much nearer than the
        // scenes' mean box position is (the best guess without looking)
        let (points, proprio, target) = batch(&mut rng, 16, 64, &device);
        let (position, _, _, _) = net.forward(&points, &proprio).unwrap().keypose(&points).unwrap();
        let mean_distance = |p: &Tensor| p.sqr().unwrap().sum(1).unwrap().sqrt().unwrap().mean_all().unwrap();
        let error = scalar(&mean_distance(&(position - &target.position).unwrap()));
        let centred = target.position.broadcast_sub(&target.position.mean_keepdim(0).unwrap()).unwrap();
        let blind = scalar(&mean_distance(&centred));
        println!("keypose position error {error:.4} m (blind guess {blind:.4} m)");
        assert!(error < 0.4 * blind, "mean keypose position error {error} m against {blind} m blind");
    }
}
