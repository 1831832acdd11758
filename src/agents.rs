//! The agents that `m4d collect` and `m4d eval` can run, by name.

use anyhow::{Result, bail};
use m4d_env::{Agent, DecoupledPlanner, ObjectKind, ScriptedExpert, TaskId};

/// Names of the agents, as `--agent` and `--agents` spell them.
pub const AGENTS: [&str; 2] = ["expert", "planner"];

/// Checks an agent name, listing the valid ones.
pub fn check_name(name: &str) -> Result<()> {
    if !AGENTS.contains(&name) {
        bail!("unknown agent '{name}'; valid: {}", AGENTS.join(", "));
    }
    Ok(())
}

/// The agent `name` for episodes of `task` with `object`.
pub fn make(name: &str, task: TaskId, object: ObjectKind) -> Result<Box<dyn Agent + Send>> {
    check_name(name)?;
    Ok(match name {
        "expert" => Box::new(ScriptedExpert::new(task, object)),
        "planner" => Box::new(DecoupledPlanner::new(task, object)),
        _ => unreachable!("checked above"),
    })
}
