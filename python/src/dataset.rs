//! Recorded demonstration datasets from Python, read through the Rust reader (index checked,
//! every episode file against its checksum), for exporters such as `m4diffuser.lerobot`.

use std::path::PathBuf;

use m4d_policy::dataset;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The index of the dataset in `dir` as JSON (`index.json`, checked).
#[pyfunction]
pub fn dataset_index(dir: PathBuf) -> PyResult<String> {
    let index = dataset::index(&dir).map_err(crate::policy::to_py)?;
    Ok(serde_json::to_string(&index).expect("an index serializes"))
}

/// Episode `seed` of the dataset in `dir`: `meta` (JSON), `rgb` (camera -> steps x H x W x 3
/// uint8), `proprio` (steps x 19), `ee_goal` (steps x 9) and `joint_velocity` (steps x 12),
/// float32, and `phase` (steps, indices into the meta's `phases`).
#[pyfunction]
pub fn read_episode(py: Python<'_>, dir: PathBuf, seed: u64) -> PyResult<Bound<'_, PyDict>> {
    let data = dataset::read_episode(&dir, seed).map_err(crate::policy::to_py)?;
    let steps = data.meta.steps;
    let [width, height] = data.meta.image_size;
    let out = PyDict::new(py);
    out.set_item("meta", serde_json::to_string(&data.meta).expect("meta serializes"))?;
    let rgb = PyDict::new(py);
    for (camera, pixels) in data.meta.cameras.iter().zip(data.rgb) {
        rgb.set_item(camera, PyArray1::from_vec(py, pixels).reshape([steps, height, width, 3])?)?;
    }
    out.set_item("rgb", rgb)?;
    let table = |values: Vec<f32>, width: usize| PyArray1::from_vec(py, values).reshape([steps, width]);
    out.set_item("proprio", table(data.proprio, dataset::PROPRIO_FIELDS.len())?)?;
    out.set_item("ee_goal", table(data.ee_goal, dataset::EE_GOAL_LEN)?)?;
    out.set_item("joint_velocity", table(data.joint_velocity, dataset::JOINT_VELOCITY_LEN)?)?;
    out.set_item("phase", PyArray1::from_vec(py, data.phase))?;
    Ok(out)
}

/// The names of the 19 proprioception values of a recorded step, in order.
#[pyfunction]
pub fn proprio_value_names() -> Vec<&'static str> {
    dataset::PROPRIO_FIELDS.to_vec()
}
