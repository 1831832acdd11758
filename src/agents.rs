//! The agents that `m4d collect` and `m4d eval` can run, by name: the built-in expert and
//! planner, the trained policies of the paper's Table III (checkpoints under `checkpoints/`),
//! or any checkpoint folder given by its path.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use m4d_env::{Agent, BUILTIN_AGENTS, ObjectKind, TaskId};

use crate::policy_agent::PolicyAgent;

/// The trained policies, each loaded from `checkpoints/<name>`.
pub const POLICY_AGENTS: [&str; 4] = ["m4diffuser", "dp-multi-remqp", "dp-multi", "dp-single"];

/// Where the shipped checkpoints live, relative to the working folder (override with
/// `M4D_CHECKPOINTS`).
fn checkpoint_root() -> PathBuf {
    std::env::var_os("M4D_CHECKPOINTS").map_or_else(|| PathBuf::from("checkpoints"), PathBuf::from)
}

/// The checkpoint folder of a policy agent name or path, if it is one.
pub fn checkpoint_dir(name: &str) -> Option<PathBuf> {
    if POLICY_AGENTS.contains(&name) {
        return Some(checkpoint_root().join(name));
    }
    let path = Path::new(name);
    path.join("config.json").is_file().then(|| path.to_owned())
}

/// The error of an unknown agent name, listing the valid ones.
pub fn unknown(name: &str) -> anyhow::Error {
    anyhow!(
        "unknown agent '{name}'; valid: {}, {}, or the path of a checkpoint folder",
        BUILTIN_AGENTS.join(", "),
        POLICY_AGENTS.join(", ")
    )
}

/// Checks an agent name, listing the valid ones.
pub fn check_name(name: &str) -> Result<()> {
    if BUILTIN_AGENTS.contains(&name) || checkpoint_dir(name).is_some() { Ok(()) } else { Err(unknown(name)) }
}

/// The agent `name` for episodes of `task` with `object`.
pub fn make(name: &str, task: TaskId, object: ObjectKind) -> Result<Box<dyn Agent + Send>> {
    if BUILTIN_AGENTS.contains(&name) {
        return Ok(m4d_env::agent::builtin(name, task, object)?);
    }
    let dir = checkpoint_dir(name).ok_or_else(|| unknown(name))?;
    Ok(Box::new(PolicyAgent::load(name, &dir)?))
}
