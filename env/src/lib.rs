//! MuJoCo simulation of the DARKO mobile manipulator (holonomic base, Franka Panda, parallel
//! gripper, three cameras, two lidars) in the two-table and kitchen scenes, with gym-style
//! `Env::reset` / `Env::step` and headless multi-camera rendering.

pub mod action;
pub mod agent;
pub mod assets;
pub mod collision;
pub mod config;
pub mod env;
pub mod episode;
pub mod error;
pub mod expert;
pub mod goal_noise;
pub mod layout;
pub mod lidar;
pub mod mujoco_errors;
pub mod objects;
pub mod observation;
pub mod physics;
pub mod planner;
pub mod proximity;
pub mod render;
pub mod reset;
pub mod robot;
pub mod summary;
pub mod task;
pub mod wbc;

pub use action::{Action, ActionMode, EeGoalAction, EeTwistAction, JointVelocityAction};
pub use agent::{Agent, BUILTIN_AGENTS, RandomAgent, ZeroAgent};
pub use assets::{ModelSource, SceneId};
pub use config::{EnvConfig, ResetNoise};
pub use env::Env;
pub use error::{EnvError, Result};
pub use expert::ScriptedExpert;
pub use objects::ObjectKind;
pub use observation::{ControllerInfo, Info, Observation, Step};
pub use physics::{ContactPair, Physics, PhysicsState, Pose};
pub use planner::DecoupledPlanner;
pub use render::{CameraImage, GlBackend, Renderer, VisualProfile};
pub use task::{Placement, TaskId};
