//! The scripted expert of the tasks (privileged state): a planner on the known map for the
//! base, and the TCP goals of grasping, carrying, placing and door opening, executed as
//! `ee_goal` actions through any controller preset.

mod agent;
pub mod map;
pub mod navigation;
pub mod plan;

pub use agent::ScriptedExpert;
