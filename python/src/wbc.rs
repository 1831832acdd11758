//! The whole-body control benchmark from Python.

use m4d_agents::wbc::{Phase, WbcOptions, run_episode};
use m4d_controllers::Preset;
use m4d_env::ObjectKind;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{self, ConfigError};

/// Runs one episode of the four-phase benchmark (Tables I and II) with a controller preset and
/// returns its metrics as a dict (success, failure, phase_times, total_time, acc_rms, jerk_rms
/// (10 Hz zero-phase Butterworth-filtered), jerk_squared_integral, acc_rms_raw, jerk_rms_raw,
/// path_length, icn_mean, icn_min, qp_failures, ticks, collided) plus the top-down trajectory.
#[pyfunction]
#[pyo3(signature = (controller, seed, object = "banana"))]
pub fn run_wbc_episode<'py>(
    py: Python<'py>,
    controller: &str,
    seed: u64,
    object: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let preset = Preset::parse(controller).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let object = ObjectKind::parse(object).map_err(|e| errors::to_py(py, e))?;
    let options = WbcOptions { object, ..WbcOptions::default() };
    let episode = py.detach(|| run_episode(preset, seed, &options)).map_err(|e| errors::agent_to_py(py, e))?;
    let m = &episode.metrics;
    let dict = PyDict::new(py);
    dict.set_item("controller", preset.name())?;
    dict.set_item("seed", seed)?;
    dict.set_item("success", m.success)?;
    dict.set_item("failure", m.failure.as_deref())?;
    let phases = PyDict::new(py);
    for phase in Phase::ALL {
        phases.set_item(phase.name(), m.phase_times[phase.index()])?;
    }
    dict.set_item("phase_times", phases)?;
    dict.set_item("total_time", m.total_time)?;
    let motion = &m.motion.overall;
    dict.set_item("acc_rms", motion.acc_rms)?;
    dict.set_item("jerk_rms", motion.jerk_rms)?;
    dict.set_item("jerk_squared_integral", motion.jerk_squared_integral)?;
    dict.set_item("acc_rms_raw", motion.acc_rms_raw)?;
    dict.set_item("jerk_rms_raw", motion.jerk_rms_raw)?;
    dict.set_item("path_length", motion.path_length)?;
    dict.set_item("icn_mean", m.icn_mean)?;
    dict.set_item("icn_min", m.icn_min)?;
    dict.set_item("qp_failures", m.qp_failures)?;
    dict.set_item("ticks", m.ticks)?;
    dict.set_item("collided", m.collided)?;
    let ee: Vec<[f64; 3]> = episode.trajectory.iter().map(|s| s.ee).collect();
    let base: Vec<[f64; 3]> = episode.trajectory.iter().map(|s| s.base).collect();
    dict.set_item(
        "trajectory_ee",
        numpy::PyArray2::from_vec2(py, &ee.iter().map(|p| p.to_vec()).collect::<Vec<_>>())
            .map_err(|e| ConfigError::new_err(e.to_string()))?,
    )?;
    dict.set_item(
        "trajectory_base",
        numpy::PyArray2::from_vec2(py, &base.iter().map(|p| p.to_vec()).collect::<Vec<_>>())
            .map_err(|e| ConfigError::new_err(e.to_string()))?,
    )?;
    Ok(dict)
}
