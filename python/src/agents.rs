//! The built-in task agents (scripted expert, decoupled planner) from Python as callables bound
//! to an env, and whole episodes of any agent (trained policies included) run in Rust with the
//! GIL released.

use m4d_env::episode::run_episode;
use m4d_env::{Action, Agent, Env, Observation, TaskId};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::env::{PyEnv, config_from};
use crate::errors::{self, ConfigError};

/// A built-in agent acting in a task env. It reads the env's simulator state (the expert and
/// the planner are privileged), so it is bound to the env it was made for.
#[pyclass(name = "Agent", module = "m4diffuser._core", unsendable)]
pub struct PyAgent {
    agent: Box<dyn Agent + Send>,
}

/// The task of an env, or a `ConfigError`.
fn task_of(env: &Env) -> PyResult<TaskId> {
    env.config().task.ok_or_else(|| ConfigError::new_err("agents need a task env (config field 'task')"))
}

#[pymethods]
impl PyAgent {
    /// The built-in agent `name` (expert, planner) for the task and object of `env`.
    #[new]
    fn new(py: Python<'_>, name: &str, env: &mut PyEnv) -> PyResult<Self> {
        let env = env.env()?;
        let task = task_of(env)?;
        let agent = m4d_env::agent::builtin(name, task, env.config().object).map_err(|e| errors::to_py(py, e))?;
        if agent.action_mode() != env.config().action_mode {
            return Err(ConfigError::new_err(format!(
                "agent '{name}' sends '{}' actions but the env's action_mode is '{}'",
                agent.action_mode().name(),
                env.config().action_mode.name()
            )));
        }
        Ok(Self { agent })
    }

    /// The agent's name.
    #[getter]
    fn name(&self) -> String {
        self.agent.name().to_owned()
    }

    /// The action mode the agent sends.
    #[getter]
    fn action_mode(&self) -> &'static str {
        self.agent.action_mode().name()
    }

    /// Starts a new episode (call it after each env reset).
    fn reset(&mut self, seed: u64) {
        self.agent.reset(seed);
    }

    /// The flat action for the current state of `env`.
    fn act<'py>(&mut self, py: Python<'py>, env: &mut PyEnv) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let env = env.env()?;
        let obs = Observation::proprioceptive(env.physics());
        let action: Action = self.agent.act(&obs, env.physics()).map_err(|e| errors::to_py(py, e))?;
        Ok(PyArray1::from_vec(py, action.to_flat()))
    }
}

/// The agent `name` (built-in, trained policy name or checkpoint path), or a `ConfigError`.
fn make(name: &str, task: TaskId, object: m4d_env::ObjectKind) -> PyResult<Box<dyn Agent + Send>> {
    m4diffuser::agents::make(name, task, object).map_err(|e| ConfigError::new_err(format!("{e:#}")))
}

/// What agent `name` needs of an env of `task`: its action mode and the side of the camera
/// images it reads (None for the privileged built-in agents).
#[pyfunction]
pub fn agent_requirements(name: &str, task: &str) -> PyResult<(&'static str, Option<usize>)> {
    let task = TaskId::parse(task).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let agent = make(name, task, m4d_env::ObjectKind::Banana)?;
    Ok((agent.action_mode().name(), agent.image_size()))
}

/// Runs episode `seed` of agent `agent` (built-in, trained policy name or checkpoint path) in
/// an env built from a JSON `EnvConfig` (with a task, the agent's action mode and, for
/// policies, camera images of their size) and returns the outcome as JSON. The GIL is released
/// while it runs, so threads run episodes in parallel.
#[pyfunction]
#[pyo3(signature = (config_json, agent, seed, controller = None))]
pub fn run_agent_episode(
    py: Python<'_>,
    config_json: &str,
    agent: &str,
    seed: u64,
    controller: Option<&str>,
) -> PyResult<String> {
    let config = config_from(config_json, controller)?;
    let task =
        config.task.ok_or_else(|| ConfigError::new_err("run_agent_episode needs a task (config field 'task')"))?;
    let mut agent = make(agent, task, config.object)?;
    let outcome = py
        .detach(|| -> m4d_env::Result<_> {
            let mut env = Env::new(config)?;
            run_episode(&mut env, agent.as_mut(), seed, |_| Ok(()))
        })
        .map_err(|e| errors::to_py(py, e))?;
    Ok(serde_json::to_string(&outcome).expect("outcomes serialize"))
}
