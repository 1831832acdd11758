//! The agents that `m4d collect` and `m4d eval` can run, by name: the built-in expert and
//! planner, the trained policies of the paper's Table III (checkpoints under `checkpoints/`),
//! or any checkpoint folder given by its path. A policy's folder holds one checkpoint for every
//! task, or one per task in subfolders named by the task (the paper trains a policy per task).

use std::path::{Path, PathBuf};

use m4d_env::{ActionMode, ObjectKind, TaskId};

use crate::agent::Agent;
use crate::error::{AgentError, Result};
use crate::expert::ScriptedExpert;
use crate::homer::agent::{DENSE_DIR, KEYPOSE_DIR};
use crate::homer::{HomerAgent, is_homer_checkpoint};
use crate::planner::DecoupledPlanner;
use crate::policy_agent::PolicyAgent;
use m4d_controllers::Preset;

/// Names of the built-in task agents: the scripted expert and the decoupled planner baseline.
pub const BUILTIN_AGENTS: [&str; 2] = ["expert", "planner"];

/// The built-in agent `name` for episodes of `task` with `object`; an unknown name lists the
/// valid ones.
pub fn builtin(name: &str, task: TaskId, object: ObjectKind) -> Result<Box<dyn Agent + Send>> {
    Ok(match name {
        "expert" => Box::new(ScriptedExpert::new(task, object)),
        "planner" => Box::new(DecoupledPlanner::new(task, object)),
        _ => {
            return Err(AgentError::UnknownAgent {
                name: name.to_owned(),
                valid: BUILTIN_AGENTS.iter().map(|n| n.to_string()).collect(),
            });
        }
    })
}

/// The trained agents of Table III, each loaded from `checkpoints/<name>` (`homer` is a HoMeR
/// folder of a keypose and a dense policy, the others diffusion policies).
pub const POLICY_AGENTS: [&str; 5] = ["m4diffuser", "dp-multi-remqp", "dp-multi", "dp-single", "homer"];

/// The file that marks a checkpoint folder.
const CONFIG_FILE: &str = "config.json";

/// Where the shipped checkpoints live, relative to the working folder (override with
/// `M4D_CHECKPOINTS`).
fn checkpoint_root() -> PathBuf {
    std::env::var_os("M4D_CHECKPOINTS").map_or_else(|| PathBuf::from("checkpoints"), PathBuf::from)
}

/// Whether `dir` holds a checkpoint: a policy's (`config.json`) or HoMeR's (`keypose/` and
/// `dense/`).
fn is_checkpoint(dir: &Path) -> bool {
    dir.join(CONFIG_FILE).is_file() || is_homer_checkpoint(dir)
}

/// The tasks that have a checkpoint of their own in `dir` (a `<task>/` checkpoint each).
fn tasks_with_checkpoints(dir: &Path) -> Vec<TaskId> {
    TaskId::ALL.iter().copied().filter(|task| is_checkpoint(&dir.join(task.name()))).collect()
}

/// The folder of a policy agent name or path: `checkpoints/<name>` for a policy of Table III,
/// else the folder the path names (whether it holds a checkpoint, [`checkpoint_for`] says). A
/// name that is neither a policy nor an existing path is an unknown agent; a path that exists
/// but is not a folder, or cannot be followed (a dangling link, a link loop), is named with
/// what is wrong with it.
pub fn checkpoint_dir(name: &str) -> Result<PathBuf> {
    if POLICY_AGENTS.contains(&name) {
        return Ok(checkpoint_root().join(name));
    }
    let path = Path::new(name);
    let problem = match (std::fs::symlink_metadata(path), std::fs::metadata(path)) {
        (Err(_), _) => return Err(unknown(name)),
        (Ok(_), Ok(meta)) if meta.is_dir() => return Ok(path.to_owned()),
        (Ok(_), Ok(_)) => {
            "is not a folder: an agent is a built-in name, a policy name or a checkpoint folder".to_owned()
        }
        (Ok(_), Err(error)) => format!("cannot be followed ({error})"),
    };
    Err(AgentError::Checkpoint { dir: path.to_owned(), problem })
}

/// The checkpoint that acts in `task` from the agent folder `dir`: the task's own
/// `<dir>/<task>/` when there is one, else `dir` itself. Without a task, `dir` must be a
/// checkpoint. The error names the folder and the tasks it has checkpoints for.
pub fn checkpoint_for(dir: &Path, task: Option<TaskId>) -> Result<PathBuf> {
    if let Some(task) = task {
        let own = dir.join(task.name());
        if is_checkpoint(&own) {
            return Ok(own);
        }
    }
    if is_checkpoint(dir) {
        return Ok(dir.to_owned());
    }
    let tasks: Vec<&str> = tasks_with_checkpoints(dir).into_iter().map(TaskId::name).collect();
    let problem = match (task, tasks.is_empty()) {
        (_, true) => format!(
            "holds no checkpoint (no {CONFIG_FILE} nor HoMeR's {KEYPOSE_DIR}/ and {DENSE_DIR}/, nor such a <task>/ folder)"
        ),
        (None, false) => format!("holds one checkpoint per task ({}): name the task", tasks.join(", ")),
        (Some(task), false) => format!(
            "has no checkpoint for the task '{}': it has {CONFIG_FILE}s for {} only",
            task.name(),
            tasks.join(", ")
        ),
    };
    Err(AgentError::Checkpoint { dir: dir.to_owned(), problem })
}

/// The error of an unknown agent name, listing the valid ones.
fn unknown(name: &str) -> AgentError {
    AgentError::UnknownAgent {
        name: name.to_owned(),
        valid: BUILTIN_AGENTS.iter().chain(&POLICY_AGENTS).map(|n| n.to_string()).collect(),
    }
}

/// Checks an agent name before any episode runs, listing the valid ones: a built-in agent,
/// or a policy with a checkpoint for each of `tasks`.
pub fn check(name: &str, tasks: &[TaskId]) -> Result<()> {
    if BUILTIN_AGENTS.contains(&name) {
        return Ok(());
    }
    let dir = checkpoint_dir(name)?;
    for task in tasks {
        checkpoint_for(&dir, Some(*task))?;
    }
    Ok(())
}

/// The agent `name` for episodes of `task` with `object`.
pub fn make(name: &str, task: TaskId, object: ObjectKind) -> Result<Box<dyn Agent + Send>> {
    if BUILTIN_AGENTS.contains(&name) {
        return builtin(name, task, object);
    }
    let dir = checkpoint_for(&checkpoint_dir(name)?, Some(task))?;
    Ok(if is_homer_checkpoint(&dir) {
        Box::new(HomerAgent::load(name, &dir)?)
    } else {
        Box::new(PolicyAgent::load(name, &dir)?)
    })
}

/// What an agent needs of its env: its action mode, the side of the camera images it reads
/// (if any), whether they carry depth, and its own controller preset (if it brings one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EnvNeeds {
    /// The action mode it sends.
    pub mode: ActionMode,
    /// The side of its square camera images.
    pub images: Option<usize>,
    /// Depth with the images.
    pub depth: bool,
    /// The controller preset it brings.
    pub controller: Option<Preset>,
}

impl EnvNeeds {
    /// What `agent` needs.
    pub fn of(agent: &dyn Agent) -> Self {
        Self {
            mode: agent.action_mode(),
            images: agent.image_size(),
            depth: agent.needs_depth(),
            controller: agent.controller(),
        }
    }
}

/// The env config an agent with `needs` acts in, from `config`: its action mode, for image
/// readers rendered camera images of their size (with depth if asked), and its controller.
pub fn config_for(mut config: m4d_env::EnvConfig, needs: EnvNeeds) -> m4d_env::EnvConfig {
    config.action_mode = needs.mode;
    if let Some(size) = needs.images {
        (config.render, config.observe_images) = (true, true);
        (config.image_width, config.image_height) = (size, size);
        config.depth |= needs.depth;
    }
    if let Some(preset) = needs.controller {
        config.controller = m4d_controllers::ControllerConfig::preset(preset);
    }
    config
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder that counts as a checkpoint for the resolution rules (only its config.json).
    fn fake_checkpoint(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join(CONFIG_FILE), "{}").unwrap();
    }

    #[test]
    fn a_task_takes_its_own_checkpoint_and_falls_back_to_the_shared_one() {
        let root = tempfile::tempdir().unwrap();
        let per_task = root.path().join("per-task");
        fake_checkpoint(&per_task.join("pick-place-easy"));
        fake_checkpoint(&per_task.join("reach-easy"));
        assert_eq!(checkpoint_dir(per_task.to_str().unwrap()).unwrap(), per_task);
        assert_eq!(checkpoint_for(&per_task, Some(TaskId::PickPlaceEasy)).unwrap(), per_task.join("pick-place-easy"));
        let missing = checkpoint_for(&per_task, Some(TaskId::OpenDoorKitchen)).unwrap_err().to_string();
        assert!(
            missing.contains("'open-door-kitchen'") && missing.contains("reach-easy, pick-place-easy"),
            "{missing}"
        );
        let untasked = checkpoint_for(&per_task, None).unwrap_err().to_string();
        assert!(untasked.contains("name the task"), "{untasked}");

        fake_checkpoint(&per_task);
        assert_eq!(checkpoint_for(&per_task, Some(TaskId::OpenDoorKitchen)).unwrap(), per_task);
        assert_eq!(checkpoint_for(&per_task, Some(TaskId::ReachEasy)).unwrap(), per_task.join("reach-easy"));

        let empty = root.path().join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        assert_eq!(checkpoint_dir(empty.to_str().unwrap()).unwrap(), empty);
        let none = check(empty.to_str().unwrap(), &[TaskId::ReachEasy]).unwrap_err().to_string();
        assert!(none.contains("empty") && none.contains("holds no checkpoint"), "{none}");
    }

    #[test]
    fn a_path_that_is_no_folder_is_named_with_what_is_wrong() {
        let root = tempfile::tempdir().unwrap();
        let file = root.path().join("model.safetensors");
        std::fs::write(&file, b"").unwrap();
        let not_folder = checkpoint_dir(file.to_str().unwrap()).unwrap_err().to_string();
        assert!(not_folder.contains("model.safetensors: is not a folder"), "{not_folder}");

        let looped = root.path().join("loop");
        std::os::unix::fs::symlink(&looped, &looped).unwrap();
        let loop_error = checkpoint_dir(looped.to_str().unwrap()).unwrap_err().to_string();
        assert!(loop_error.contains("loop: cannot be followed"), "{loop_error}");

        let unknown = checkpoint_dir("m4difuser").unwrap_err().to_string();
        assert!(unknown.starts_with("unknown agent 'm4difuser'"), "{unknown}");
    }
}
