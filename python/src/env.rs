//! `_core.Env`: one Rust environment, driven from Python.

use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::{Action, Env, EnvConfig};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};

use crate::convert;
use crate::errors::{self, ConfigError, EpisodeError};

/// Builds an env config from its JSON form and an optional controller preset name.
pub fn config_from(config_json: &str, controller: Option<&str>) -> PyResult<EnvConfig> {
    let mut config: EnvConfig =
        serde_json::from_str(config_json).map_err(|e| ConfigError::new_err(format!("env config: {e}")))?;
    if let Some(name) = controller {
        config.controller =
            ControllerConfig::preset(Preset::parse(name).map_err(|e| ConfigError::new_err(e.to_string()))?);
    }
    config.validate().map_err(|e| ConfigError::new_err(e.to_string()))?;
    Ok(config)
}

/// A simulated scene with the DARKO robot. Not thread-safe: use one per thread or process.
#[pyclass(name = "Env", module = "m4diffuser._core", unsendable)]
pub struct PyEnv {
    env: Option<Env>,
    config: EnvConfig,
}

impl PyEnv {
    /// The Rust env, or an error once closed.
    pub(crate) fn env(&mut self) -> PyResult<&mut Env> {
        self.env.as_mut().ok_or_else(|| EpisodeError::new_err("the env is closed"))
    }
}

/// `(obs, reward, terminated, truncated, info)` of a step.
pub fn step_tuple<'py>(py: Python<'py>, step: m4d_env::Step) -> PyResult<Bound<'py, PyTuple>> {
    let info = convert::info(py, &step.info)?;
    let obs = convert::observation(py, step.obs)?;
    PyTuple::new(
        py,
        [
            obs.into_any(),
            step.reward.into_pyobject(py)?.into_any(),
            pyo3::types::PyBool::new(py, step.terminated).to_owned().into_any(),
            pyo3::types::PyBool::new(py, step.truncated).to_owned().into_any(),
            info.into_any(),
        ],
    )
}

#[pymethods]
impl PyEnv {
    /// Creates an env from a JSON `EnvConfig` (unknown fields are errors) and, optionally, a
    /// controller preset name for `ee_goal` / `ee_twist` actions.
    #[new]
    #[pyo3(signature = (config_json = "{}", controller = None))]
    fn new(py: Python<'_>, config_json: &str, controller: Option<&str>) -> PyResult<Self> {
        let config = config_from(config_json, controller)?;
        let env = Env::new(config.clone()).map_err(|e| errors::to_py(py, e))?;
        Ok(Self { env: Some(env), config })
    }

    /// The effective configuration as JSON.
    fn config_json(&self) -> String {
        serde_json::to_string(&self.config).expect("configs serialize")
    }

    /// Starts an episode from the state that `seed` draws: `(obs, info)`.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        let (obs, info) = self.env()?.reset(seed).map_err(|e| errors::to_py(py, e))?;
        let info = convert::info(py, &info)?;
        PyTuple::new(py, [convert::observation(py, obs)?.into_any(), info.into_any()])
    }

    /// Advances one env step with a flat float64 action: `(obs, reward, terminated, truncated, info)`.
    fn step<'py>(&mut self, py: Python<'py>, action: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyTuple>> {
        let mode = self.config.action_mode;
        let values = action.as_slice().map_err(|e| {
            errors::to_py(py, m4d_env::EnvError::InvalidAction { field: "action", reason: e.to_string() })
        })?;
        let action = Action::from_flat(mode, values).map_err(|e| errors::to_py(py, e))?;
        let step = self.env()?.step(&action).map_err(|e| errors::to_py(py, e))?;
        step_tuple(py, step)
    }

    /// Renders every configured camera from the current state: a list of `(H, W, 3)` arrays.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let images = self.env()?.render().map_err(|e| errors::to_py(py, e))?;
        let arrays = images.into_iter().map(|i| convert::image(py, i)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, arrays)
    }

    /// Renders `camera` (by default the scene's third-person view) at `width` x `height` from
    /// the current state, apart from the observation's cameras: an `(H, W, 3)` array.
    #[pyo3(signature = (width, height, camera = m4d_env::THIRD_PERSON_CAMERA))]
    fn render_view<'py>(
        &mut self,
        py: Python<'py>,
        width: usize,
        height: usize,
        camera: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let image = self.env()?.render_view(camera, width, height).map_err(|e| errors::to_py(py, e))?;
        convert::image(py, image)
    }

    /// Frees the simulation and the GL context; calling it again does nothing.
    fn close(&mut self) {
        self.env = None;
    }

    /// Whether `close` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.env.is_none()
    }

    /// Lower and upper bounds of the flat action.
    fn action_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (lower, upper) = self.config.action_mode.bounds();
        (PyArray1::from_vec(py, lower), PyArray1::from_vec(py, upper))
    }

    /// What each value of the flat action means.
    #[getter]
    fn action_layout(&self) -> &'static str {
        self.config.action_mode.layout()
    }

    /// The model's offscreen buffer (width, height in px): the largest image it renders.
    fn offscreen_size(&mut self) -> PyResult<(usize, usize)> {
        let global = &self.env()?.physics().model().vis().global;
        Ok((global.offwidth as usize, global.offheight as usize))
    }

    /// Env step period (s).
    #[getter]
    fn env_dt(&self) -> f64 {
        self.config.env_dt
    }

    /// The env's compiled model in MuJoCo's binary format (MJB), with its visual profile and
    /// hidden geoms applied: `mujoco.MjModel.from_binary_path("env.mjb", {"env.mjb": bytes})`.
    fn mujoco_model<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self.env()?.physics().model_mjb().map_err(|e| errors::to_py(py, e))?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// The full physics state (`mjSTATE_INTEGRATION`: time, positions, velocities, actuation,
    /// mocap poses), for `mujoco.mj_setState` on the model of [`mujoco_model`].
    fn mujoco_state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, self.env()?.physics().snapshot().values()))
    }

    /// Simulation state for tests and tools: base pose, EE pose, arm joints, time.
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let physics = self.env()?.physics();
        let dict = PyDict::new(py);
        dict.set_item("time", physics.time())?;
        dict.set_item("base_pose", PyArray1::from_slice(py, &physics.base_pose()))?;
        dict.set_item("ee_pose", PyArray1::from_slice(py, &physics.ee_pose().to_array()))?;
        dict.set_item("arm_qpos", PyArray1::from_slice(py, &physics.arm_qpos()))?;
        Ok(dict)
    }
}
