//! The agents that `m4d collect` and `m4d eval` can run, by name.

use anyhow::Result;
use m4d_env::{Agent, BUILTIN_AGENTS, ObjectKind, TaskId};

/// Names of the agents, as `--agent` and `--agents` spell them.
pub const AGENTS: [&str; 2] = BUILTIN_AGENTS;

/// Checks an agent name, listing the valid ones.
pub fn check_name(name: &str) -> Result<()> {
    if !AGENTS.contains(&name) {
        anyhow::bail!("unknown agent '{name}'; valid: {}", AGENTS.join(", "));
    }
    Ok(())
}

/// The agent `name` for episodes of `task` with `object`.
pub fn make(name: &str, task: TaskId, object: ObjectKind) -> Result<Box<dyn Agent + Send>> {
    Ok(m4d_env::agent::builtin(name, task, object)?)
}
