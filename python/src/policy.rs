//! Trained diffusion policies from Python: they act on the observation dicts of the Gymnasium
//! envs (camera images and proprioception), so they need no access to the simulator.

use std::path::PathBuf;

use m4d_policy::{ActionSpace, DiffusionPolicy, PolicyError, PolicyInput};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::errors::{ConfigError, M4DError};

/// A policy error as a Python exception: a wrong input shape is a `ValueError`, a bad
/// checkpoint a `ConfigError`.
pub(crate) fn to_py(error: PolicyError) -> PyErr {
    match error {
        PolicyError::Shape { .. } | PolicyError::NonFinite { .. } => PyValueError::new_err(error.to_string()),
        PolicyError::Io { .. }
        | PolicyError::File { .. }
        | PolicyError::InvalidField { .. }
        | PolicyError::Config { .. }
        | PolicyError::DatasetFolder { .. } => ConfigError::new_err(error.to_string()),
        _ => M4DError::new_err(error.to_string()),
    }
}

/// A trained policy loaded from a checkpoint folder.
#[pyclass(name = "Policy", module = "m4diffuser._core", unsendable)]
pub struct PyPolicy {
    name: String,
    policy: DiffusionPolicy,
}

#[pymethods]
impl PyPolicy {
    /// The policy of checkpoint folder `path`, reported as `name`.
    #[new]
    fn new(py: Python<'_>, name: &str, path: PathBuf) -> PyResult<Self> {
        if m4d_agents::homer::is_homer_checkpoint(&path) {
            return Err(ConfigError::new_err(format!(
                "{} is a HoMeR checkpoint: it runs in m4diffuser.evaluate (its keypose policy reads point clouds \
                 made with the simulator's camera poses), not as a PolicyAgent",
                path.display()
            )));
        }
        let policy = py.detach(|| DiffusionPolicy::load(&path)).map_err(to_py)?;
        Ok(Self { name: name.to_owned(), policy })
    }

    /// The agent's name.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// The action mode the policy sends.
    #[getter]
    fn action_mode(&self) -> &'static str {
        match self.policy.config().action_space {
            ActionSpace::EeGoal => "ee_goal",
            ActionSpace::JointVelocity => "joint_velocity",
        }
    }

    /// The camera views it reads, in order.
    #[getter]
    fn views(&self) -> Vec<String> {
        self.policy.config().views.clone()
    }

    /// The side of the square images it reads (px).
    #[getter]
    fn image_size(&self) -> usize {
        self.policy.config().image_size
    }

    /// The training config as JSON.
    #[getter]
    fn config_json(&self) -> String {
        serde_json::to_string(self.policy.config()).expect("configs serialize")
    }

    /// Starts a new episode: forgets the observation history and queued actions.
    fn reset(&mut self, seed: u64) {
        self.policy.reset(seed);
    }

    /// The next flat action for `images` (one `(H, W, 3)` uint8 array per view, in `views`
    /// order) and `proprio` (19 float64 values). Sampling runs with the GIL released.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        images: Vec<PyReadonlyArray3<'py, u8>>,
        proprio: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let size = self.policy.config().image_size;
        let mut owned = Vec::with_capacity(images.len());
        for (k, image) in images.iter().enumerate() {
            if image.as_array().shape() != [size, size, 3] {
                return Err(PyValueError::new_err(format!(
                    "image {k} has shape {:?}, expected ({size}, {size}, 3)",
                    image.as_array().shape()
                )));
            }
            owned.push(image.as_array().iter().copied().collect::<Vec<u8>>());
        }
        let proprio = proprio.as_array().to_vec();
        let policy = &mut self.policy;
        let action = py
            .detach(|| {
                let views: Vec<&[u8]> = owned.iter().map(Vec::as_slice).collect();
                policy.act(PolicyInput { images: &views, proprio: &proprio })
            })
            .map_err(to_py)?;
        Ok(PyArray1::from_vec(py, action))
    }
}

/// The checkpoint of a policy agent name (under `M4D_CHECKPOINTS` or `checkpoints/`) or a
/// checkpoint path that acts in `task` (a folder of one checkpoint per task needs the task), or
/// a `ConfigError` listing the valid names or the tasks it has checkpoints for.
#[pyfunction]
#[pyo3(signature = (name, task = None))]
pub fn checkpoint_dir(name: &str, task: Option<&str>) -> PyResult<PathBuf> {
    let dir = m4d_agents::registry::checkpoint_dir(name).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let task = task.map(m4d_env::TaskId::parse).transpose().map_err(|e| ConfigError::new_err(e.to_string()))?;
    m4d_agents::registry::checkpoint_for(&dir, task).map_err(|e| ConfigError::new_err(e.to_string()))
}
