//! `_core.VecEnv`: several envs stepped together, each on its own Rust thread (which owns the
//! env and its GL context), with the GIL released while they run.

use std::sync::Mutex;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

use m4d_env::{Action, Env, EnvConfig, Info, Observation, Step};
use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::convert;
use crate::env::config_from;
use crate::errors::{self, EpisodeError};

enum Command {
    Reset(u64),
    Step(Vec<f64>),
}

enum Reply {
    Ready,
    Reset(Observation, Info),
    Step(Step),
}

struct Worker {
    commands: Sender<Command>,
    replies: Mutex<Receiver<Result<Reply, m4d_env::EnvError>>>,
    handle: Option<JoinHandle<()>>,
}

impl Worker {
    fn receive(&self) -> Result<Reply, m4d_env::EnvError> {
        let ended = || m4d_env::EnvError::WorkerEnded;
        match self.replies.lock() {
            Ok(replies) => replies.recv().unwrap_or_else(|_| Err(ended())),
            Err(_) => Err(ended()),
        }
    }
}

fn serve(config: EnvConfig, commands: Receiver<Command>, replies: Sender<Result<Reply, m4d_env::EnvError>>) {
    let mut env = match Env::new(config.clone()) {
        Ok(env) => env,
        Err(e) => {
            let _ = replies.send(Err(e));
            return;
        }
    };
    let _ = replies.send(Ok(Reply::Ready));
    while let Ok(command) = commands.recv() {
        let reply = match command {
            Command::Reset(seed) => env.reset(seed).map(|(o, i)| Reply::Reset(o, i)),
            Command::Step(values) => {
                Action::from_flat(config.action_mode, &values).and_then(|a| env.step(&a)).map(Reply::Step)
            }
        };
        if replies.send(reply).is_err() {
            break;
        }
    }
}

/// A batch of envs; `step` takes one action row per env and autoresets finished envs on the
/// following call (Gymnasium's next-step autoreset).
#[pyclass(name = "VecEnv", module = "m4diffuser._core")]
pub struct PyVecEnv {
    workers: Vec<Worker>,
    action_len: usize,
    /// Envs whose episode ended at the last step, to be reset at the next one.
    pending_reset: Vec<bool>,
}

impl PyVecEnv {
    fn exchange(&self, py: Python<'_>, commands: Vec<Option<Command>>) -> PyResult<Vec<Option<Reply>>> {
        if self.workers.is_empty() {
            return Err(EpisodeError::new_err("the vector env is closed"));
        }
        let sent: Vec<bool> = commands
            .into_iter()
            .zip(&self.workers)
            .map(|(c, w)| c.map(|c| w.commands.send(c).is_ok()).unwrap_or(false))
            .collect();
        let results: Vec<Option<Result<Reply, m4d_env::EnvError>>> =
            py.detach(|| self.workers.iter().zip(&sent).map(|(w, &s)| s.then(|| w.receive())).collect());
        results.into_iter().map(|r| r.transpose().map_err(|e| errors::to_py(py, e))).collect()
    }
}

fn stack_observations<'py>(py: Python<'py>, observations: Vec<Observation>) -> PyResult<Bound<'py, PyDict>> {
    let dicts: Vec<Bound<'py, PyDict>> =
        observations.into_iter().map(|o| convert::observation(py, o)).collect::<PyResult<_>>()?;
    let np = py.import("numpy")?;
    let stacked = PyDict::new(py);
    let first = &dicts[0];
    for (key, value) in first.iter() {
        if let Ok(inner) = value.cast::<PyDict>() {
            let nested = PyDict::new(py);
            for (name, _) in inner.iter() {
                let items: Vec<Bound<'py, PyAny>> = dicts
                    .iter()
                    .map(|d| {
                        d.get_item(&key)
                            .and_then(|v| v.expect("same keys").cast_into::<PyDict>().map_err(Into::into))
                            .and_then(|v| v.get_item(&name).map(|x| x.expect("same keys")))
                    })
                    .collect::<PyResult<_>>()?;
                nested.set_item(&name, np.call_method1("stack", (PyList::new(py, items)?,))?)?;
            }
            stacked.set_item(&key, nested)?;
        } else {
            let items: Vec<Bound<'py, PyAny>> =
                dicts.iter().map(|d| d.get_item(&key).map(|v| v.expect("same keys"))).collect::<PyResult<_>>()?;
            stacked.set_item(&key, np.call_method1("stack", (PyList::new(py, items)?,))?)?;
        }
    }
    Ok(stacked)
}

fn stack_infos<'py>(py: Python<'py>, infos: &[Info]) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("step", PyArray1::from_vec(py, infos.iter().map(|i| i.step as i64).collect()))?;
    dict.set_item("time", PyArray1::from_vec(py, infos.iter().map(|i| i.time).collect()))?;
    dict.set_item("success", PyArray1::from_vec(py, infos.iter().map(|i| i.success).collect()))?;
    dict.set_item("collision", PyArray1::from_vec(py, infos.iter().map(|i| i.collision).collect()))?;
    dict.set_item("collided", PyArray1::from_vec(py, infos.iter().map(|i| i.collided).collect()))?;
    // per-env values that are strings, absent or lists: Python lists, which the Python layer
    // turns into object arrays as Gymnasium's vector envs hold them
    dict.set_item("phase", PyList::new(py, infos.iter().map(|i| i.phase.clone()))?)?;
    dict.set_item("truncation", PyList::new(py, infos.iter().map(|i| i.truncation.clone()))?)?;
    let clipped = infos.iter().map(|i| PyList::new(py, &i.action_clipped)).collect::<PyResult<Vec<_>>>()?;
    dict.set_item("action_clipped", PyList::new(py, clipped)?)?;
    Ok(dict)
}

#[pymethods]
impl PyVecEnv {
    /// Starts `num_envs` worker threads, each creating an env from the same configuration.
    #[new]
    #[pyo3(signature = (config_json, num_envs, controller = None))]
    fn new(py: Python<'_>, config_json: &str, num_envs: usize, controller: Option<&str>) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(crate::errors::ConfigError::new_err("num_envs must be at least 1"));
        }
        let config = config_from(config_json, controller)?;
        let mut workers = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            let (command_tx, command_rx) = channel();
            let (reply_tx, reply_rx) = channel();
            let worker_config = config.clone();
            let handle = std::thread::spawn(move || serve(worker_config, command_rx, reply_tx));
            workers.push(Worker { commands: command_tx, replies: Mutex::new(reply_rx), handle: Some(handle) });
        }
        // each worker first reports whether its env could be created
        let ready: Vec<Result<Reply, m4d_env::EnvError>> = py.detach(|| workers.iter().map(Worker::receive).collect());
        for r in ready {
            r.map_err(|e| errors::to_py(py, e))?;
        }
        Ok(Self { workers, action_len: config.action_mode.flat_len(), pending_reset: vec![false; num_envs] })
    }

    /// Which envs will be reset by the next `step`.
    #[getter]
    fn pending_reset(&self) -> Vec<bool> {
        self.pending_reset.clone()
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.pending_reset.len()
    }

    /// Resets every env, env `i` with `seeds[i]`: `(obs, infos)` with stacked arrays.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<Bound<'py, PyTuple>> {
        if seeds.len() != self.num_envs() {
            return Err(crate::errors::ConfigError::new_err(format!(
                "{} seeds for {} envs",
                seeds.len(),
                self.num_envs()
            )));
        }
        let replies = self.exchange(py, seeds.iter().map(|s| Some(Command::Reset(*s))).collect())?;
        self.pending_reset.fill(false);
        let (mut observations, mut infos) = (Vec::new(), Vec::new());
        for reply in replies.into_iter().flatten() {
            if let Reply::Reset(o, i) = reply {
                observations.push(o);
                infos.push(i);
            }
        }
        PyTuple::new(py, [stack_observations(py, observations)?.into_any(), stack_infos(py, &infos)?.into_any()])
    }

    /// Steps every env with its row of `actions` (shape `(num_envs, action_len)`); envs that
    /// ended at the previous call are reset instead, with `reset_seeds[i]`, and report zero reward.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        reset_seeds: Vec<u64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        if reset_seeds.len() != self.num_envs() {
            return Err(crate::errors::ConfigError::new_err(format!(
                "{} reset seeds for {} envs",
                reset_seeds.len(),
                self.num_envs()
            )));
        }
        let shape = actions.shape();
        if shape != [self.num_envs(), self.action_len] {
            return Err(errors::to_py(
                py,
                m4d_env::EnvError::InvalidAction {
                    field: "actions",
                    reason: format!("shape {shape:?}, expected [{}, {}]", self.num_envs(), self.action_len),
                },
            ));
        }
        let array = actions.as_array();
        // the whole batch is checked before any env steps: all or nothing
        for i in (0..self.num_envs()).filter(|&i| !self.pending_reset[i]) {
            if let Some(j) = array.row(i).iter().position(|v| !v.is_finite()) {
                return Err(errors::to_py(
                    py,
                    m4d_env::EnvError::InvalidAction {
                        field: "actions",
                        reason: format!(
                            "row {i} (env {i}), column {j} is {}: expected finite values; no env stepped",
                            array[[i, j]]
                        ),
                    },
                ));
            }
        }
        let commands = (0..self.num_envs())
            .map(|i| {
                Some(if self.pending_reset[i] {
                    Command::Reset(reset_seeds[i])
                } else {
                    Command::Step(array.row(i).to_vec())
                })
            })
            .collect();
        let replies = self.exchange(py, commands)?;
        let n = self.num_envs();
        let (mut observations, mut infos) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut rewards, mut terminated, mut truncated) = (vec![0.0; n], vec![false; n], vec![false; n]);
        for (i, reply) in replies.into_iter().enumerate() {
            match reply {
                Some(Reply::Step(step)) => {
                    rewards[i] = step.reward;
                    terminated[i] = step.terminated;
                    truncated[i] = step.truncated;
                    self.pending_reset[i] = step.terminated || step.truncated;
                    observations.push(step.obs);
                    infos.push(step.info);
                }
                Some(Reply::Reset(o, info)) => {
                    self.pending_reset[i] = false;
                    observations.push(o);
                    infos.push(info);
                }
                Some(Reply::Ready) | None => return Err(EpisodeError::new_err(format!("env {i} did not answer"))),
            }
        }
        let obs = stack_observations(py, observations)?;
        let infos = stack_infos(py, &infos)?;
        PyTuple::new(
            py,
            [
                obs.into_any(),
                PyArray1::from_vec(py, rewards).into_any(),
                PyArray1::from_vec(py, terminated).into_any(),
                PyArray1::from_vec(py, truncated).into_any(),
                infos.into_any(),
            ],
        )
    }

    /// Stops the worker threads and frees their envs; calling it again does nothing.
    fn close(&mut self, py: Python<'_>) {
        let workers = std::mem::take(&mut self.workers);
        py.detach(move || {
            for mut worker in workers {
                drop(worker.commands);
                if let Some(handle) = worker.handle.take() {
                    let _ = handle.join();
                }
            }
        });
    }
}

impl Drop for PyVecEnv {
    fn drop(&mut self) {
        for worker in &mut self.workers {
            let (tx, _) = channel();
            drop(std::mem::replace(&mut worker.commands, tx));
            if let Some(handle) = worker.handle.take() {
                let _ = handle.join();
            }
        }
    }
}
