//! The built-in task agents (scripted expert, decoupled planner) from Python as callables bound
//! to an env, and evaluation sweeps of any agent (trained policies included): the Rust sweep of
//! `m4d eval`, run with the GIL released.

use m4d_agents::sweep::{Silent, Sweep, SweepSpec};
use m4d_agents::{Agent, registry};
use m4d_controllers::Preset;
use m4d_env::{Action, Env, ObjectKind, Observation, Placement, TaskId};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::env::PyEnv;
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
        let agent =
            m4d_agents::registry::builtin(name, task, env.config().object).map_err(|e| errors::agent_to_py(py, e))?;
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
        let action: Action = self.agent.act(&obs, env.physics()).map_err(|e| errors::agent_to_py(py, e))?;
        Ok(PyArray1::from_vec(py, action.to_flat()))
    }
}

/// Runs the evaluation sweep `tasks` x `agents` x `trials` (trial k with seed `seed + k`) on
/// `jobs` threads into the folder `out` (resumed with `resume`), as `m4d eval` does, and
/// returns every record as JSON. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (tasks, agents, trials, seed, controller, object, placement, jobs, out, resume))]
#[allow(clippy::too_many_arguments)]
pub fn run_sweep(
    py: Python<'_>,
    tasks: Vec<String>,
    agents: Vec<String>,
    trials: u64,
    seed: u64,
    controller: String,
    object: String,
    placement: String,
    jobs: usize,
    out: std::path::PathBuf,
    resume: bool,
) -> PyResult<String> {
    let tasks = tasks
        .iter()
        .map(|t| TaskId::parse(t))
        .collect::<m4d_env::Result<Vec<_>>>()
        .map_err(|e| errors::to_py(py, e))?;
    let spec = SweepSpec {
        controller: Preset::parse(&controller).map_err(|e| errors::to_py(py, e.into()))?,
        object: ObjectKind::parse(&object).map_err(|e| errors::to_py(py, e))?,
        placement: Placement::parse(&placement).map_err(|e| errors::to_py(py, e))?,
        seed_base: seed,
        render: false,
        image_size: 96,
    };
    let envs_per_job = m4d_agents::sweep::DEFAULT_ENVS_PER_JOB;
    let sweep = Sweep { spec, tasks, agents, trials, jobs, envs_per_job, video: false, video_height: 0 };
    let records = py
        .detach(|| -> m4d_agents::Result<_> {
            sweep.validate()?;
            for agent in &sweep.agents {
                registry::check(agent, &sweep.tasks)?;
            }
            sweep.run(&out, resume, &Silent)
        })
        .map_err(|e| errors::agent_to_py(py, e))?;
    Ok(serde_json::to_string(&records).expect("records serialize"))
}
