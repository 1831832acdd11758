//! Observations and infos as Python dicts of numpy arrays and plain values.

use m4d_env::{CameraImage, Info, Observation};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// An image as a `(height, width, 3)` uint8 array (the pixels are moved, not copied).
pub fn image(py: Python<'_>, image: CameraImage) -> PyResult<Bound<'_, PyAny>> {
    let (height, width) = (image.height, image.width);
    Ok(PyArray1::from_vec(py, image.rgb).reshape([height, width, 3])?.into_any())
}

fn vector<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyAny> {
    PyArray1::from_slice(py, values).into_any()
}

/// The observation dict: `rgb` (camera name to image), `ee_pose` (7), `cam_angle` (1),
/// `base_pose` (3), `arm_qpos` (7), `gripper` (1), and `lidar` / `depth` when enabled.
pub fn observation(py: Python<'_>, mut obs: Observation) -> PyResult<Bound<'_, PyDict>> {
    let dict = PyDict::new(py);
    let rgb = PyDict::new(py);
    let depth = PyDict::new(py);
    let has_images = !obs.images.is_empty();
    for mut camera in std::mem::take(&mut obs.images) {
        if let Some(d) = camera.depth.take() {
            depth.set_item(&camera.camera, PyArray1::from_vec(py, d).reshape([camera.height, camera.width])?)?;
        }
        let name = camera.camera.clone();
        rgb.set_item(name, image(py, camera)?)?;
    }
    if has_images {
        dict.set_item("rgb", rgb)?;
    }
    if !depth.is_empty() {
        dict.set_item("depth", depth)?;
    }
    dict.set_item("ee_pose", vector(py, &obs.ee_pose.to_array()))?;
    dict.set_item("cam_angle", vector(py, &[obs.cam_angle]))?;
    dict.set_item("base_pose", vector(py, &obs.base_pose))?;
    dict.set_item("arm_qpos", vector(py, &obs.arm_qpos))?;
    dict.set_item("gripper", vector(py, &[obs.gripper]))?;
    if let Some(lidar) = &obs.lidar {
        dict.set_item("lidar", PyArray1::from_slice(py, lidar))?;
    }
    Ok(dict)
}

/// The info dict: success, collision, collided, collision_pairs, phase, action_clipped,
/// truncation, step, time and, for controller actions, a `controller` dict (ticks, failures,
/// errors, arrival, ICN).
pub fn info<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("step", info.step)?;
    dict.set_item("time", info.time)?;
    dict.set_item("success", info.success)?;
    dict.set_item("collision", info.collision)?;
    dict.set_item("collided", info.collided)?;
    let pairs = PyList::empty(py);
    for pair in &info.collision_pairs {
        pairs.append((pair.geom1.as_str(), pair.geom2.as_str()))?;
    }
    dict.set_item("collision_pairs", pairs)?;
    dict.set_item("phase", info.phase.as_deref())?;
    dict.set_item("action_clipped", PyList::new(py, &info.action_clipped)?)?;
    dict.set_item("truncation", info.truncation.as_deref())?;
    if let Some(c) = &info.controller {
        let controller = PyDict::new(py);
        controller.set_item("ticks", c.solves.ticks)?;
        controller.set_item("failures", c.solves.failures)?;
        controller.set_item("last_failure", c.last_failure.as_deref())?;
        controller.set_item("acceleration_widened", c.solves.acceleration_widened)?;
        controller.set_item("acceleration_dropped", c.solves.acceleration_dropped)?;
        controller.set_item("position_error", c.position_error)?;
        controller.set_item("angle_error", c.angle_error)?;
        controller.set_item("arrived", c.arrived)?;
        controller.set_item("icn", c.icn)?;
        // solve times are wall-clock and would break seeded determinism of the info dict;
        // `m4d bench` and `m4d wbc-bench` report them
        dict.set_item("controller", controller)?;
    }
    Ok(dict)
}
