//! `m4diffuser._core`: the Rust environments seen from Python. The pure-Python package
//! `m4diffuser` wraps them as Gymnasium environments.

mod agents;
mod cluster;
mod convert;
mod dataset;
mod env;
mod errors;
mod policy;
mod vec_env;
mod wbc;

use pyo3::prelude::*;

/// Names of the scenes the package ships.
#[pyfunction]
fn scenes() -> Vec<&'static str> {
    m4d_env::SceneId::ALL.iter().map(|s| s.name()).collect()
}

/// Names of the whole-body controller presets.
#[pyfunction]
fn controller_presets() -> Vec<&'static str> {
    m4d_controllers::Preset::ALL.iter().map(|p| p.name()).collect()
}

/// Names of the built-in agents (any other agent name is a trained policy).
#[pyfunction]
fn builtin_agents() -> Vec<&'static str> {
    m4d_agents::BUILTIN_AGENTS.to_vec()
}

/// Names of the trained policies of Table III, shipped under `checkpoints/<name>`.
#[pyfunction]
fn policy_agents() -> Vec<&'static str> {
    m4d_agents::POLICY_AGENTS.to_vec()
}

/// Names of every registered task, in the order of registration.
#[pyfunction]
fn tasks() -> Vec<&'static str> {
    m4d_env::TaskId::ALL.iter().map(|task| task.name()).collect()
}

/// Names of the five tasks of Table III, in its row order.
#[pyfunction]
fn table_iii_tasks() -> Vec<&'static str> {
    m4d_env::TaskId::table_iii().map(m4d_env::TaskId::name).collect()
}

/// The proprioception fields in the order policies read them, with their lengths.
#[pyfunction]
fn proprio_layout() -> Vec<(&'static str, usize)> {
    m4d_env::observation::PROPRIO_LAYOUT.to_vec()
}

/// The default env configuration as JSON.
#[pyfunction]
fn default_config_json() -> String {
    serde_json::to_string(&m4d_env::EnvConfig::default()).expect("configs serialize")
}

/// The number of env steps an episode of `config_json` lasts (the task's time limit, or a
/// scene's): what the Gymnasium registrations use as `max_episode_steps`.
#[pyfunction]
fn episode_steps(config_json: &str) -> PyResult<usize> {
    Ok(env::config_from(config_json, None)?.episode_steps())
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(scenes, m)?)?;
    m.add_function(wrap_pyfunction!(controller_presets, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_agents, m)?)?;
    m.add_function(wrap_pyfunction!(policy_agents, m)?)?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(table_iii_tasks, m)?)?;
    m.add_function(wrap_pyfunction!(proprio_layout, m)?)?;
    m.add_function(wrap_pyfunction!(default_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(episode_steps, m)?)?;
    m.add_function(wrap_pyfunction!(wbc::run_wbc_episode, m)?)?;
    m.add_function(wrap_pyfunction!(agents::run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(cluster::write_sweep_report, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::dataset_index, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::read_episode, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::proprio_value_names, m)?)?;
    m.add_function(wrap_pyfunction!(policy::checkpoint_dir, m)?)?;
    m.add_class::<agents::PyAgent>()?;
    m.add_class::<cluster::PySweepLog>()?;
    m.add_class::<cluster::PySweepWorker>()?;
    m.add_class::<cluster::PyDatasetLog>()?;
    m.add_class::<cluster::PyCollector>()?;
    m.add_class::<policy::PyPolicy>()?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<vec_env::PyVecEnv>()?;
    errors::register(m)?;
    Ok(())
}
