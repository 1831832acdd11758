//! One recorded episode as a safetensors file: per-step camera images, proprioception, the
//! action in both `ee_goal` and `joint_velocity` form and the phase, with the episode's
//! description (task, seed, success, ...) in the header's metadata.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::episode_error::EpisodeFileError;
use crate::error::{PolicyError, Result};

/// Values of the env's flat `ee_goal` action: TCP position, quaternion (w, x, y, z), gripper,
/// camera pan angle.
pub const EE_GOAL_LEN: usize = 9;
/// Values of the env's flat `joint_velocity` action: base twist, seven arm joint velocities,
/// gripper, camera pan rate.
pub const JOINT_VELOCITY_LEN: usize = 12;

/// Layout version written into every file.
pub const FORMAT: &str = "m4d-episode/1";
/// Names of the proprioception values, in order (`Observation::proprio`).
pub const PROPRIO_FIELDS: [&str; 19] = [
    "ee_x",
    "ee_y",
    "ee_z",
    "ee_qw",
    "ee_qx",
    "ee_qy",
    "ee_qz",
    "cam_angle",
    "base_x",
    "base_y",
    "base_yaw",
    "q1",
    "q2",
    "q3",
    "q4",
    "q5",
    "q6",
    "q7",
    "gripper",
];

/// What an episode file says about its episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeMeta {
    /// Layout version ([`FORMAT`]).
    pub format: String,
    /// Task name.
    pub task: String,
    /// Object name.
    pub object: String,
    /// Placement name.
    pub placement: String,
    /// The agent that acted.
    pub agent: String,
    /// Episode seed.
    pub seed: u64,
    /// The task's success predicate held at the end.
    pub success: bool,
    /// A collision happened.
    pub collided: bool,
    /// Number of steps recorded.
    pub steps: usize,
    /// Env step period (s).
    pub env_dt: f64,
    /// Camera names, in the order of the `rgb.<camera>` tensors.
    pub cameras: Vec<String>,
    /// Image width and height (px).
    pub image_size: [usize; 2],
    /// The phase names that the `phase` tensor indexes.
    pub phases: Vec<String>,
    /// Points of each recorded point cloud (0: the episode has none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub cloud_points: usize,
}

/// Whether a count is zero (episodes without point clouds leave it out of their metadata).
fn is_zero(value: &usize) -> bool {
    *value == 0
}

/// Values per point of a point cloud: world position (m) and colour in [0, 1].
pub const POINT_LEN: usize = 6;

/// A recorded episode in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeData {
    /// The description.
    pub meta: EpisodeMeta,
    /// Per camera, `steps * height * width * 3` bytes.
    pub rgb: Vec<Vec<u8>>,
    /// `steps * 19` proprioception values.
    pub proprio: Vec<f32>,
    /// `steps * 9` actions in `ee_goal` form.
    pub ee_goal: Vec<f32>,
    /// `steps * 12` actions in `joint_velocity` form.
    pub joint_velocity: Vec<f32>,
    /// `steps` phase indices into `meta.phases`.
    pub phase: Vec<u8>,
    /// The steps with a point cloud, ascending.
    pub cloud_steps: Vec<u32>,
    /// Per step of `cloud_steps`, `meta.cloud_points` points of [`POINT_LEN`] values.
    pub clouds: Vec<f32>,
}

impl EpisodeData {
    /// An empty episode of `meta` (its `steps` is counted as steps are pushed).
    pub fn new(meta: EpisodeMeta) -> Self {
        let cameras = meta.cameras.len();
        Self {
            meta: EpisodeMeta { steps: 0, ..meta },
            rgb: vec![Vec::new(); cameras],
            proprio: Vec::new(),
            ee_goal: Vec::new(),
            joint_velocity: Vec::new(),
            phase: Vec::new(),
            cloud_steps: Vec::new(),
            clouds: Vec::new(),
        }
    }

    /// Attaches a point cloud (`meta.cloud_points` points, each world x, y, z and r, g, b) to
    /// the recorded `step`. Rejected, with nothing changed, for a step not recorded or not after
    /// the last one with a cloud, or a cloud of the wrong size or with a non-finite value.
    pub fn attach_cloud(&mut self, step: usize, points: &[f32]) -> Result<()> {
        let expected = self.meta.cloud_points * POINT_LEN;
        if self.meta.cloud_points == 0 || points.len() != expected {
            return Err(PolicyError::Shape { what: "point cloud values".into(), expected, got: points.len() });
        }
        let after = self.cloud_steps.last().map_or(0, |&s| s as usize + 1);
        if !(after..self.meta.steps).contains(&step) {
            return Err(PolicyError::Config {
                field: "cloud step",
                reason: format!("step {step} is not in {after}..{} (recorded, after the last cloud)", self.meta.steps),
            });
        }
        if let Some(index) = points.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "point cloud value".into(),
                index,
                value: points[index].into(),
            });
        }
        self.cloud_steps.push(step as u32);
        self.clouds.extend_from_slice(points);
        Ok(())
    }

    /// The point cloud of the `k`-th step of `cloud_steps`.
    pub fn cloud(&self, k: usize) -> &[f32] {
        let width = self.meta.cloud_points * POINT_LEN;
        &self.clouds[k * width..(k + 1) * width]
    }

    /// Appends one step: the camera images the action was chosen from (one `height * width *
    /// 3` buffer per camera, in the order of `meta.cameras`), the proprioception, the action in
    /// both forms and the phase.
    pub fn push(
        &mut self,
        rgb: &[&[u8]],
        proprio: &[f64],
        ee_goal: &[f64],
        joint_velocity: &[f64],
        phase: &str,
    ) -> Result<()> {
        let [width, height] = self.meta.image_size;
        let shape = |what: String, expected: usize, got: usize| PolicyError::Shape { what, expected, got };
        if rgb.len() != self.meta.cameras.len() {
            return Err(shape("camera images of a step".into(), self.meta.cameras.len(), rgb.len()));
        }
        for (camera, image) in self.meta.cameras.iter().zip(rgb) {
            if image.len() != width * height * 3 {
                return Err(shape(format!("camera '{camera}' image bytes"), width * height * 3, image.len()));
            }
        }
        for (what, values, expected) in [
            ("proprioception", proprio, PROPRIO_FIELDS.len()),
            ("ee_goal action", ee_goal, EE_GOAL_LEN),
            ("joint_velocity action", joint_velocity, JOINT_VELOCITY_LEN),
        ] {
            if values.len() != expected {
                return Err(shape(what.into(), expected, values.len()));
            }
        }
        for (k, image) in rgb.iter().enumerate() {
            self.rgb[k].extend_from_slice(image);
        }
        self.proprio.extend(proprio.iter().map(|&v| v as f32));
        self.ee_goal.extend(ee_goal.iter().map(|&v| v as f32));
        self.joint_velocity.extend(joint_velocity.iter().map(|&v| v as f32));
        let index = match self.meta.phases.iter().position(|p| p == phase) {
            Some(i) => i,
            None => {
                self.meta.phases.push(phase.to_owned());
                self.meta.phases.len() - 1
            }
        };
        self.phase.push(u8::try_from(index).map_err(|_| PolicyError::TooManyPhases)?);
        self.meta.steps += 1;
        Ok(())
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let t = self.meta.steps;
        let [width, height] = self.meta.image_size;
        let f32_bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let (proprio, ee_goal, joint_velocity) =
            (f32_bytes(&self.proprio), f32_bytes(&self.ee_goal), f32_bytes(&self.joint_velocity));
        let mut tensors: Vec<(String, TensorView)> = Vec::new();
        fn view(dtype: Dtype, shape: Vec<usize>, data: &[u8]) -> Result<TensorView<'_>> {
            Ok(TensorView::new(dtype, shape, data)?)
        }
        for (camera, rgb) in self.meta.cameras.iter().zip(&self.rgb) {
            tensors.push((format!("rgb.{camera}"), view(Dtype::U8, vec![t, height, width, 3], rgb)?));
        }
        tensors.push(("proprio".into(), view(Dtype::F32, vec![t, PROPRIO_FIELDS.len()], &proprio)?));
        tensors.push(("action.ee_goal".into(), view(Dtype::F32, vec![t, EE_GOAL_LEN], &ee_goal)?));
        let jv = JOINT_VELOCITY_LEN;
        tensors.push(("action.joint_velocity".into(), view(Dtype::F32, vec![t, jv], &joint_velocity)?));
        tensors.push(("phase".into(), view(Dtype::U8, vec![t], &self.phase)?));
        let (cloud_steps, clouds) =
            (self.cloud_steps.iter().flat_map(|s| s.to_le_bytes()).collect::<Vec<u8>>(), f32_bytes(&self.clouds));
        if self.meta.cloud_points > 0 {
            let k = self.cloud_steps.len();
            tensors.push(("cloud.step".into(), view(Dtype::U32, vec![k], &cloud_steps)?));
            tensors
                .push(("cloud.points".into(), view(Dtype::F32, vec![k, self.meta.cloud_points, POINT_LEN], &clouds)?));
        }
        let meta = serde_json::to_string(&self.meta).expect("episode metadata serializes");
        let metadata = HashMap::from([("episode".to_owned(), meta)]);
        Ok(safetensors::serialize(tensors, Some(metadata))?)
    }

    /// Reads and validates an episode file: every tensor present with the shape and type the
    /// metadata implies.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(PolicyError::io(path, "read"))?;
        Self::from_bytes(&bytes).map_err(|error| PolicyError::File { path: path.to_owned(), reason: error.to_string() })
    }

    /// Parses and validates the bytes of an episode file.
    pub fn from_bytes(bytes: &[u8]) -> std::result::Result<Self, EpisodeFileError> {
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(EpisodeFileError::Container)?;
        let text = header.metadata().as_ref().and_then(|m| m.get("episode")).ok_or(EpisodeFileError::NoMetadata)?;
        let meta: EpisodeMeta = serde_json::from_str(text).map_err(EpisodeFileError::Metadata)?;
        if meta.format != FORMAT {
            return Err(EpisodeFileError::Format { found: meta.format, expected: FORMAT });
        }
        let tensors = SafeTensors::deserialize(bytes).map_err(EpisodeFileError::Container)?;
        let t = meta.steps;
        let [width, height] = meta.image_size;
        let get = |name: &str, dtype: Dtype, shape: Vec<usize>| -> std::result::Result<Vec<u8>, EpisodeFileError> {
            let tensor = tensors.tensor(name).map_err(|_| EpisodeFileError::MissingTensor(name.to_owned()))?;
            if tensor.dtype() != dtype || tensor.shape() != shape.as_slice() {
                return Err(EpisodeFileError::TensorLayout {
                    name: name.to_owned(),
                    dtype: tensor.dtype(),
                    shape: tensor.shape().to_vec(),
                    expected_dtype: dtype,
                    expected_shape: shape,
                });
            }
            Ok(tensor.data().to_vec())
        };
        let floats = |data: Vec<u8>| -> Vec<f32> {
            data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
        };
        let rgb = meta
            .cameras
            .iter()
            .map(|camera| get(&format!("rgb.{camera}"), Dtype::U8, vec![t, height, width, 3]))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let proprio = floats(get("proprio", Dtype::F32, vec![t, PROPRIO_FIELDS.len()])?);
        let ee_goal = floats(get("action.ee_goal", Dtype::F32, vec![t, EE_GOAL_LEN])?);
        let joint_velocity = floats(get("action.joint_velocity", Dtype::F32, vec![t, JOINT_VELOCITY_LEN])?);
        let phase = get("phase", Dtype::U8, vec![t])?;
        if let Some(bad) = phase.iter().find(|&&p| p as usize >= meta.phases.len()) {
            return Err(EpisodeFileError::PhaseIndex { index: *bad, phases: meta.phases.len() });
        }
        for (name, values, width) in [
            ("proprio", &proprio, PROPRIO_FIELDS.len()),
            ("action.ee_goal", &ee_goal, EE_GOAL_LEN),
            ("action.joint_velocity", &joint_velocity, JOINT_VELOCITY_LEN),
        ] {
            if let Some(i) = values.iter().position(|x| !x.is_finite()) {
                return Err(EpisodeFileError::NotFinite {
                    tensor: name,
                    value: values[i],
                    step: i / width,
                    column: i % width,
                });
            }
        }
        let (mut cloud_steps, mut clouds) = (Vec::new(), Vec::new());
        if meta.cloud_points > 0 {
            let k = tensors
                .tensor("cloud.step")
                .map_err(|_| EpisodeFileError::MissingTensor("cloud.step".to_owned()))?
                .shape()
                .first()
                .copied();
            let k = k.unwrap_or(0);
            cloud_steps = get("cloud.step", Dtype::U32, vec![k])?
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if cloud_steps.windows(2).any(|w| w[0] >= w[1]) || cloud_steps.last().is_some_and(|&s| s as usize >= t) {
                return Err(EpisodeFileError::CloudSteps { steps: cloud_steps, limit: t });
            }
            clouds = floats(get("cloud.points", Dtype::F32, vec![k, meta.cloud_points, POINT_LEN])?);
            if let Some(i) = clouds.iter().position(|x| !x.is_finite()) {
                return Err(EpisodeFileError::CloudNotFinite {
                    value: clouds[i],
                    cloud: i / (meta.cloud_points * POINT_LEN),
                });
            }
        }
        Ok(Self { meta, rgb, proprio, ee_goal, joint_velocity, phase, cloud_steps, clouds })
    }
}
