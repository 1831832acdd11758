//! `EnvConfig`: everything that defines an environment, with documented defaults, loadable
//! from TOML or JSON and validated before use.

use std::path::PathBuf;

use crate::action::ActionMode;
use crate::assets::{ModelSource, SceneId};
use crate::error::{EnvError, Result};
use crate::objects::ObjectKind;
use crate::render::{GlBackend, VisualProfile};
use crate::robot::CAMERAS;
use crate::task::{Placement, TaskId};
use m4d_controllers::ControllerConfig;

pub use crate::placing::ResetNoise;

/// The configuration of an [`crate::Env`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Scene to simulate. Default `two_table`; a task sets its own scene.
    pub scene: SceneId,
    /// The task, if any: it sets the scene, the reset distribution, the time limit, the
    /// success predicate (reward 1 and termination on success) and the phases.
    pub task: Option<TaskId>,
    /// Goal placement of the task (`nominal` or `shifted`).
    pub placement: Placement,
    /// An MJCF file to load instead of the embedded scene (it must keep the scene's names).
    pub mjcf: Option<PathBuf>,
    /// The graspable object in use. Default `banana`.
    pub object: ObjectKind,
    /// Action interpretation. Default `joint_velocity`.
    pub action_mode: ActionMode,
    /// The whole-body controller that executes `ee_goal` and `ee_twist` actions. Default: the
    /// `rem-qp` preset.
    pub controller: ControllerConfig,
    /// Give the controller collision dampers between the furniture and obstacles and the robot's
    /// base chassis, its sensor mounts, the shoulder and the elbow. Default true.
    pub collision_dampers: bool,
    /// Physics time step (s). Default 0.002.
    pub physics_dt: f64,
    /// Controller period (s), a multiple of `physics_dt`. Default 0.01 (100 Hz).
    pub control_dt: f64,
    /// Env step period (s), a multiple of `control_dt`. Default 0.1 (10 Hz).
    pub env_dt: f64,
    /// Cameras to render, in observation order. Default wrist, front, rear.
    pub cameras: Vec<String>,
    /// Image width (px). Default 128.
    pub image_width: usize,
    /// Image height (px). Default 128.
    pub image_height: usize,
    /// Open a renderer for the cameras (needed for images in observations and `Env::render`).
    /// Default true.
    pub render: bool,
    /// With `render`, put the camera images into every observation; with `false`, the renderer
    /// only serves `Env::render` (e.g. for videos every few steps). Default true.
    pub observe_images: bool,
    /// Add depth images (m) to the camera images. Default false.
    pub depth: bool,
    /// Add the lidar scans to observations. Default false.
    pub lidar: bool,
    /// Beams per lidar fan. Default 91.
    pub lidar_beams: usize,
    /// Visual profile. Default `fast`.
    pub profile: VisualProfile,
    /// OpenGL backend; default: `MUJOCO_GL`, else EGL.
    pub gl_backend: Option<GlBackend>,
    /// A cap on the episode length (env steps) below the time limit, which the task sets (or
    /// [`SCENE_TIME_LIMIT`] in a scene without a task). Default none (`usize::MAX`).
    pub max_episode_steps: usize,
    /// Reset randomisation.
    pub reset_noise: ResetNoise,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            scene: SceneId::TwoTable,
            task: None,
            placement: Placement::Nominal,
            mjcf: None,
            object: ObjectKind::Banana,
            action_mode: ActionMode::JointVelocity,
            controller: ControllerConfig::default(),
            collision_dampers: true,
            physics_dt: 0.002,
            control_dt: 0.01,
            env_dt: 0.1,
            cameras: CAMERAS.iter().map(|c| c.to_string()).collect(),
            image_width: 128,
            image_height: 128,
            render: true,
            observe_images: true,
            depth: false,
            lidar: false,
            lidar_beams: 91,
            profile: VisualProfile::Fast,
            gl_backend: None,
            max_episode_steps: usize::MAX,
            reset_noise: ResetNoise::default(),
        }
    }
}

impl EnvConfig {
    /// The scene simulated: the task's, if a task is set.
    pub fn effective_scene(&self) -> SceneId {
        self.task.map_or(self.scene, TaskId::scene)
    }

    /// Where the model comes from.
    pub fn model_source(&self) -> ModelSource {
        match &self.mjcf {
            Some(path) => ModelSource::File(path.clone()),
            None => ModelSource::Embedded(self.effective_scene()),
        }
    }

    /// Env steps after which an episode is truncated: the time limit of the task (or of a scene
    /// without one) at the env rate, or `max_episode_steps` if that is fewer. The one source of
    /// the episode length: the CLI and the Gymnasium registrations read it from here.
    pub fn episode_steps(&self) -> usize {
        let limit = self.task.map_or(SCENE_TIME_LIMIT, |t| t.time_limit());
        self.max_episode_steps.min((limit / self.env_dt).round() as usize)
    }

    /// Physics steps per controller tick and controller ticks per env step.
    pub fn substeps(&self) -> Result<(usize, usize)> {
        self.validate()?;
        Ok((ratio(self.control_dt, self.physics_dt), ratio(self.env_dt, self.control_dt)))
    }

    /// Checks every field; the error names the first invalid one.
    pub fn validate(&self) -> Result<()> {
        let invalid = |field: &'static str, value: String, expected: &str| {
            Err(EnvError::InvalidConfig { field, value, expected: expected.to_owned() })
        };
        for (field, value, (lo, hi)) in [
            ("physics_dt", self.physics_dt, PHYSICS_DT_RANGE),
            ("control_dt", self.control_dt, CONTROL_DT_RANGE),
            ("env_dt", self.env_dt, ENV_DT_RANGE),
        ] {
            if !(value.is_finite() && value >= lo && value <= hi) {
                return invalid(field, value.to_string(), &format!("expected a period in [{lo}, {hi}] seconds"));
            }
        }
        if !is_multiple(self.control_dt, self.physics_dt) {
            return invalid(
                "control_dt",
                self.control_dt.to_string(),
                &format!("expected a whole multiple of physics_dt = {}", self.physics_dt),
            );
        }
        if !is_multiple(self.env_dt, self.control_dt) {
            return invalid(
                "env_dt",
                self.env_dt.to_string(),
                &format!("expected a whole multiple of control_dt = {}", self.control_dt),
            );
        }
        if self.cameras.is_empty() && self.render {
            return invalid("cameras", "[]".into(), "expected at least one camera when render = true");
        }
        if let Some(twice) = self.cameras.iter().enumerate().find(|(k, c)| self.cameras[..*k].contains(c)) {
            return invalid(
                "cameras",
                format!("{:?}", self.cameras),
                &format!("expected each camera once; '{}' is listed twice", twice.1),
            );
        }
        if self.image_width == 0 || self.image_height == 0 {
            return invalid(
                "image_width/image_height",
                format!("{}x{}", self.image_width, self.image_height),
                "expected positive sizes",
            );
        }
        if self.lidar && !(1..=MAX_LIDAR_BEAMS).contains(&self.lidar_beams) {
            return invalid(
                "lidar_beams",
                self.lidar_beams.to_string(),
                &format!("expected 1 to {MAX_LIDAR_BEAMS} beams per fan"),
            );
        }
        if self.max_episode_steps == 0 {
            return invalid("max_episode_steps", "0".into(), "expected at least one step");
        }
        self.controller.validate()?;
        let n = &self.reset_noise;
        for (field, value) in [
            ("reset_noise.base_xy", n.base_xy),
            ("reset_noise.base_yaw", n.base_yaw),
            ("reset_noise.arm", n.arm),
            ("reset_noise.object_xy", n.object_xy),
            ("reset_noise.object_yaw", n.object_yaw),
        ] {
            if !(value.is_finite() && (0.0..=1.0).contains(&value)) {
                return invalid(field, value.to_string(), "expected a range in [0, 1]");
            }
        }
        Ok(())
    }

    /// Reads a config from a TOML (`.toml`) or JSON file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| EnvError::Io { path: path.to_owned(), source })?;
        let parsed: Self = if path.extension().is_some_and(|e| e == "json") {
            serde_json::from_str(&text)
                .map_err(|e| EnvError::ConfigFile { path: path.to_owned(), reason: e.to_string() })?
        } else {
            toml::from_str(&text).map_err(|e| EnvError::ConfigFile { path: path.to_owned(), reason: e.to_string() })?
        };
        parsed.validate()?;
        Ok(parsed)
    }
}

/// The physics time steps MuJoCo integrates this model at (s): the contacts' and the servos'
/// time constants are 0.01 s and under, and MuJoCo needs a step of at most half of that.
pub const PHYSICS_DT_RANGE: (f64, f64) = (1e-4, 0.005);
/// Time limit of an episode in a scene without a task (s).
pub const SCENE_TIME_LIMIT: f64 = 60.0;
/// Most beams per lidar fan (a SICK microScan3 resolves 0.1 degrees over 270: 2,700).
pub const MAX_LIDAR_BEAMS: usize = 4096;
/// Control periods (s): from one physics step up to 10 Hz.
pub const CONTROL_DT_RANGE: (f64, f64) = (1e-4, 0.1);
/// Env step periods (s): up to one second per step.
pub const ENV_DT_RANGE: (f64, f64) = (1e-4, 1.0);

fn ratio(a: f64, b: f64) -> usize {
    (a / b).round() as usize
}

fn is_multiple(a: f64, b: f64) -> bool {
    let r = a / b;
    r.round() >= 1.0 && (r - r.round()).abs() < 1e-6
}
