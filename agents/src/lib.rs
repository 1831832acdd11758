//! Agents and runners over the m4diffuser environments: the [`Agent`] trait and the agents
//! that `m4d` and Python run by name (the scripted expert, the decoupled planner, trained
//! diffusion policies), the shared manipulation geometry, the controller benchmark's script
//! and runner, the episode runner with noise injection and DAgger relabelling, and resumable
//! demonstration collection and
//! evaluation sweeps.
//!
//! The scripted expert on one seeded episode of `reach-easy`, headless:
//!
//! ```no_run
//! use m4d_agents::{no_hook, registry, run_episode, AgentError};
//! use m4d_env::{ActionMode, Env, EnvConfig, ObjectKind, TaskId};
//!
//! let config = EnvConfig { task: Some(TaskId::ReachEasy), action_mode: ActionMode::EeGoal, ..EnvConfig::default() };
//! let mut env = Env::new(config)?;
//! let mut expert = registry::make("expert", TaskId::ReachEasy, ObjectKind::Banana)?;
//! let outcome = run_episode::<AgentError>(&mut env, expert.as_mut(), 7, no_hook)?;
//! println!("success {} after {} steps", outcome.success, outcome.steps);
//! # Ok::<(), AgentError>(())
//! ```

pub(crate) mod agent;
pub(crate) mod collection;
pub(crate) mod episode;
pub(crate) mod error;
pub(crate) mod expert;
pub(crate) mod floor_plan;
pub(crate) mod goal_noise;
pub mod homer;
pub(crate) mod lockstep;
pub(crate) mod manip;
pub mod planner;
pub(crate) mod policy_agent;
pub mod registry;
pub mod sweep;
pub mod teleop;
pub mod wbc;
pub mod workers;

pub use agent::{Agent, RandomAgent, ZeroAgent};
pub use collection::{CollectionSpec, Collector, RecordedEpisode};
pub use episode::{EpisodeOutcome, Transition, no_hook, run_episode, run_relabelled_episode};
pub use error::{AgentError, Result};
pub use expert::ScriptedExpert;
pub use floor_plan::FloorPlan;
pub use planner::DecoupledPlanner;
pub use policy_agent::PolicyAgent;
pub use registry::{BUILTIN_AGENTS, POLICY_AGENTS, checkpoint_dir, checkpoint_for};
pub use sweep::{EpisodeRecord, Sweep, SweepSpec};
