//! MuJoCo simulation of the DARKO mobile manipulator (holonomic base, Franka Panda, parallel
//! gripper, three cameras, two lidars) in the two-table and kitchen scenes, with gym-style
//! `Env::reset` / `Env::step` and headless multi-camera rendering.
//!
//! One episode step of `pick-place-easy`, headless (`MUJOCO_GL=egl` or `osmesa`):
//!
//! ```no_run
//! use m4d_env::{Action, Env, EnvConfig, JointVelocityAction, TaskId};
//!
//! let mut env = Env::new(EnvConfig { task: Some(TaskId::PickPlaceEasy), ..EnvConfig::default() })?;
//! let (observation, info) = env.reset(100_000)?;
//! println!("{} cameras, phase {:?}", observation.images.len(), info.phase);
//! let step = env.step(&Action::JointVelocity(JointVelocityAction::default()))?;
//! assert!(!step.terminated);
//! # Ok::<(), m4d_env::EnvError>(())
//! ```

pub mod action;
pub(crate) mod assets;
pub(crate) mod collision;
pub mod config;
pub mod env;
pub(crate) mod error;
pub(crate) mod lidar;
pub(crate) mod mujoco_errors;
pub mod objects;
pub mod observation;
pub mod physics;
pub(crate) mod placing;
pub mod point_cloud;
pub(crate) mod proximity;
pub mod render;
pub mod robot;
pub(crate) mod scene_index;
pub(crate) mod scene_start;
pub mod summary;
pub mod task;

pub use action::{Action, ActionMode, EeGoalAction, EeTwistAction, JointVelocityAction};
pub use assets::{ModelSource, SceneId};
pub use config::{EnvConfig, ResetNoise};
pub use env::Env;
pub use error::{EnvError, Result};
pub use objects::ObjectKind;
pub use observation::{ControllerInfo, Info, Observation, Step};
pub use physics::{ContactPair, Physics, PhysicsState, Pose};
pub use render::{CameraImage, GlBackend, Renderer, THIRD_PERSON_CAMERA, VisualProfile};
pub use scene_index::SceneIndex;
pub use task::{Placement, TaskId};
