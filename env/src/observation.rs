//! Observations (the paper's eq. 1: three RGB views, EE pose, camera angle, base pose, plus
//! arm joints and gripper) and the per-step `Info`.

use m4d_controllers::controller::ControllerStats;
use sha2::{Digest, Sha256};

use crate::physics::{ContactPair, Pose};
use crate::render::CameraImage;

/// The fields of [`Observation::proprio`] in order, with their lengths: what policies read and
/// Python's observation spaces list.
pub const PROPRIO_LAYOUT: [(&str, usize); 5] =
    [("ee_pose", 7), ("cam_angle", 1), ("base_pose", 3), ("arm_qpos", 7), ("gripper", 1)];

/// What the agent sees after a reset or a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// One RGB image per configured camera, in the configured order (empty when rendering is off).
    pub images: Vec<CameraImage>,
    /// Tool centre point pose in the world.
    pub ee_pose: Pose,
    /// Rear camera pan angle phi_cam (rad).
    pub cam_angle: f64,
    /// Base pose in the world: x, y (m), yaw (rad).
    pub base_pose: [f64; 3],
    /// Arm joint positions (rad).
    pub arm_qpos: [f64; 7],
    /// Gripper opening: 0 closed, 1 open.
    pub gripper: f64,
    /// Ranges (m) of both lidar fans, front then rear, when lidar is enabled.
    pub lidar: Option<Vec<f32>>,
}

impl Observation {
    /// The proprioceptive part of the observation of the current state (no images, no lidar).
    pub fn proprioceptive(physics: &crate::physics::Physics) -> Self {
        Observation {
            images: Vec::new(),
            ee_pose: physics.ee_pose(),
            cam_angle: physics.cam_angle(),
            base_pose: physics.base_pose(),
            arm_qpos: physics.arm_qpos(),
            gripper: physics.gripper_opening(),
            lidar: None,
        }
    }

    /// The proprioceptive part as one vector, laid out as [`PROPRIO_LAYOUT`].
    pub fn proprio(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(PROPRIO_LAYOUT.iter().map(|(_, n)| n).sum());
        v.extend_from_slice(&self.ee_pose.to_array());
        v.push(self.cam_angle);
        v.extend_from_slice(&self.base_pose);
        v.extend_from_slice(&self.arm_qpos);
        v.push(self.gripper);
        v
    }

    /// SHA-256 of every value (images, depth and lidar included), as hex: equal digests mean
    /// bit-identical observations.
    pub fn digest(&self) -> String {
        let mut hasher = Sha256::new();
        for value in self.proprio() {
            hasher.update(value.to_le_bytes());
        }
        for image in &self.images {
            hasher.update(image.camera.as_bytes());
            hasher.update((image.width as u64).to_le_bytes());
            hasher.update((image.height as u64).to_le_bytes());
            hasher.update(&image.rgb);
            for d in image.depth.iter().flatten() {
                hasher.update(d.to_le_bytes());
            }
        }
        for r in self.lidar.iter().flatten() {
            hasher.update(r.to_le_bytes());
        }
        hasher.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The image of a camera, if it was rendered.
    pub fn image(&self, camera: &str) -> Option<&CameraImage> {
        self.images.iter().find(|i| i.camera == camera)
    }
}

/// Diagnostics of a reset or a step.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Info {
    /// Env steps since the reset.
    pub step: usize,
    /// Simulation time (s).
    pub time: f64,
    /// Whether the task's success predicate holds (always false without a task).
    pub success: bool,
    /// Whether the robot touched the scene outside the allowed contacts during this step.
    pub collision: bool,
    /// Whether that happened at any step of the episode.
    pub collided: bool,
    /// The offending contacts of this step.
    pub collision_pairs: Vec<ContactPair>,
    /// The task phase, when a task defines phases.
    pub phase: Option<String>,
    /// Action fields that were out of range and clipped.
    pub action_clipped: Vec<&'static str>,
    /// Why the episode was truncated (time limit, physics divergence), if it was.
    pub truncation: Option<String>,
    /// The whole-body controller's account of this step, for `ee_goal` and `ee_twist` actions.
    pub controller: Option<ControllerInfo>,
}

/// What the whole-body controller did during one env step.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ControllerInfo {
    /// The step's solves: ticks run; ticks whose QP failed (the safe command, the previous
    /// command braked at the acceleration limits, was sent on those); ticks solved only with
    /// the acceleration bounds widened (infeasible as configured, e.g. a joint-limit damper
    /// demanding a faster stop than the limits allow) or dropped; solve times.
    #[serde(flatten)]
    pub solves: ControllerStats,
    /// Status of the last failed solve, if any.
    pub last_failure: Option<String>,
    /// Distance of the TCP to the goal at the last tick (m; 0 for twists).
    pub position_error: f64,
    /// Angle of the TCP to the goal at the last tick (rad; 0 for twists).
    pub angle_error: f64,
    /// Whether the servo reported arrival at the last tick.
    pub arrived: bool,
    /// ICN of the whole-body Jacobian at the last tick.
    pub icn: f64,
}

/// The result of `Env::step`.
#[derive(Debug, Clone)]
pub struct Step {
    /// The new observation.
    pub obs: Observation,
    /// The task reward (0 without a task).
    pub reward: f64,
    /// The episode ended in a terminal state (success or failure of the task).
    pub terminated: bool,
    /// The episode was cut short (time limit or physics divergence); see `info.truncation`.
    pub truncated: bool,
    /// Diagnostics.
    pub info: Info,
}
