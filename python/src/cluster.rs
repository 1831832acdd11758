//! The parts of a sweep and of a demonstration collection that a cluster driver and its
//! workers run apart (Python's `m4diffuser.cluster` hands them out with Ray): the driver opens
//! the folder, lists what is left, and appends what workers send back through the same log
//! and dataset writer as `m4d eval` and `m4d collect`; a worker runs episodes and returns
//! plain JSON and bytes, never a Rust object.

use std::path::PathBuf;

use m4d_agents::sweep::{EpisodeJob, EpisodeRecord, EpisodeRunner, Sweep, SweepLog, SweepSpec};
use m4d_agents::{CollectionSpec, Collector, registry};
use m4d_env::TaskId;
use m4d_policy::dataset::DatasetWriter;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::errors::{self, ConfigError};

/// A sweep as Python describes it (JSON): the tasks, agents, trials and shared settings.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepSettings {
    tasks: Vec<String>,
    agents: Vec<String>,
    trials: u64,
    spec: SweepSpec,
}

/// The checked sweep of `settings_json`.
fn sweep_from(py: Python<'_>, settings_json: &str) -> PyResult<Sweep> {
    let settings: SweepSettings =
        serde_json::from_str(settings_json).map_err(|e| ConfigError::new_err(format!("sweep settings: {e}")))?;
    let tasks = settings
        .tasks
        .iter()
        .map(|t| TaskId::parse(t))
        .collect::<m4d_env::Result<Vec<_>>>()
        .map_err(|e| errors::to_py(py, e))?;
    let sweep = Sweep {
        spec: settings.spec,
        tasks,
        agents: settings.agents,
        trials: settings.trials,
        // a Ray worker runs one episode a call
        jobs: 1,
        envs_per_job: 1,
        video: false,
        video_height: 0,
    };
    sweep.validate().map_err(|e| errors::agent_to_py(py, e))?;
    for agent in &sweep.agents {
        registry::check(agent, &sweep.tasks).map_err(|e| errors::agent_to_py(py, e))?;
    }
    Ok(sweep)
}

fn record_from(record_json: &str) -> PyResult<EpisodeRecord> {
    serde_json::from_str(record_json).map_err(|e| ConfigError::new_err(format!("episode record: {e}")))
}

/// The driver's side of a sweep: its folder opened as `m4d eval` opens it (refused if it holds
/// another run unless resumed, or a run with other settings), the episodes left, and the log
/// that records are appended to as workers finish them.
#[pyclass(name = "SweepLog", module = "m4diffuser._core")]
pub struct PySweepLog {
    sweep: Sweep,
    log: SweepLog,
}

#[pymethods]
impl PySweepLog {
    #[new]
    fn new(py: Python<'_>, settings_json: &str, out: PathBuf, resume: bool) -> PyResult<Self> {
        let sweep = sweep_from(py, settings_json)?;
        let log = sweep.open(&out, resume).map_err(|e| errors::agent_to_py(py, e))?;
        Ok(Self { sweep, log })
    }

    /// The episodes not in the log yet, in sweep order, as (task, agent index, trial).
    fn pending(&self) -> Vec<(&'static str, usize, u64)> {
        self.sweep.pending(&self.log).into_iter().map(|j| (j.task.name(), j.agent, j.trial)).collect()
    }

    /// The number of episodes in the sweep.
    #[getter]
    fn total(&self) -> u64 {
        self.sweep.total()
    }

    /// Appends a worker's record (JSON, as `SweepWorker.run` returns it) to the log, flushed.
    fn append(&mut self, py: Python<'_>, record_json: &str) -> PyResult<()> {
        let record = record_from(record_json)?;
        if !self
            .sweep
            .pending(&self.log)
            .iter()
            .any(|j| j.task == record.task && self.sweep.agents[j.agent] == record.agent && j.trial == record.trial)
        {
            return Err(ConfigError::new_err(format!(
                "episode record {} / {} / trial {}: not an episode this sweep still needs",
                record.task, record.agent, record.trial
            )));
        }
        self.log.append(record).map_err(|e| errors::agent_to_py(py, e))
    }

    /// The sweep's records (earlier runs' included), sorted by task, agent and trial, as JSON.
    fn records_json(&self) -> String {
        serde_json::to_string(&self.sweep.select(self.log.records().to_vec())).expect("records serialize")
    }
}

/// A worker's side of a sweep: it runs the episodes it is handed and returns their records as
/// JSON. Its envs (and GL contexts) are made on first use in the thread that runs it and kept.
#[pyclass(name = "SweepWorker", module = "m4diffuser._core", unsendable)]
pub struct PySweepWorker {
    sweep: Sweep,
    runner: EpisodeRunner,
}

#[pymethods]
impl PySweepWorker {
    #[new]
    fn new(py: Python<'_>, settings_json: &str) -> PyResult<Self> {
        Ok(Self { sweep: sweep_from(py, settings_json)?, runner: EpisodeRunner::default() })
    }

    /// Runs the episode of `task` by the sweep's `agent`-th agent, trial `trial`, and returns
    /// its record as JSON (the line `m4d eval` logs).
    fn run(&mut self, py: Python<'_>, task: &str, agent: usize, trial: u64) -> PyResult<String> {
        let task = TaskId::parse(task).map_err(|e| errors::to_py(py, e))?;
        if !self.sweep.tasks.contains(&task) || agent >= self.sweep.agents.len() || trial >= self.sweep.trials {
            return Err(ConfigError::new_err(format!(
                "episode {} / agent {agent} / trial {trial} is not in the sweep ({} agents, {} trials)",
                task.name(),
                self.sweep.agents.len(),
                self.sweep.trials
            )));
        }
        let (record, _) =
            self.runner.run(&self.sweep, EpisodeJob { task, agent, trial }).map_err(|e| errors::agent_to_py(py, e))?;
        Ok(serde_json::to_string(&record).expect("a record serializes"))
    }
}

/// Writes `results.json`, `table.md` and `success.png` of the sweep `records_json` into `out`
/// as `m4d eval` does, with `agents` as the table's columns; returns the table.
#[pyfunction]
pub fn write_sweep_report(
    py: Python<'_>,
    out: PathBuf,
    records_json: &str,
    tasks: Vec<String>,
    agents: Vec<String>,
) -> PyResult<String> {
    let records: Vec<EpisodeRecord> =
        serde_json::from_str(records_json).map_err(|e| ConfigError::new_err(format!("episode records: {e}")))?;
    let tasks = tasks
        .iter()
        .map(|t| TaskId::parse(t))
        .collect::<m4d_env::Result<Vec<_>>>()
        .map_err(|e| errors::to_py(py, e))?;
    let agents: Vec<&str> = agents.iter().map(String::as_str).collect();
    m4d_report::write_sweep_report(&out, &records, &tasks, &agents).map_err(|e| ConfigError::new_err(e.to_string()))
}

fn collection_from(spec_json: &str) -> PyResult<CollectionSpec> {
    serde_json::from_str(spec_json).map_err(|e| ConfigError::new_err(format!("collection settings: {e}")))
}

/// The driver's side of a collection: the dataset folder opened as `m4d collect` opens it, and
/// the one writer of its index; workers send their episodes' bytes.
#[pyclass(name = "DatasetLog", module = "m4diffuser._core")]
pub struct PyDatasetLog {
    writer: DatasetWriter,
}

#[pymethods]
impl PyDatasetLog {
    #[new]
    fn new(py: Python<'_>, spec_json: &str, out: PathBuf, resume: bool) -> PyResult<Self> {
        let spec = collection_from(spec_json)?.dataset_spec().map_err(|e| errors::agent_to_py(py, e))?;
        Ok(Self { writer: DatasetWriter::open(&out, spec, resume).map_err(crate::policy::to_py)? })
    }

    /// Whether episode `seed` is in the dataset.
    fn has(&self, seed: u64) -> bool {
        self.writer.has(seed)
    }

    /// The seeds in the dataset.
    fn seeds(&self) -> Vec<u64> {
        self.writer.index().episodes.iter().map(|e| e.seed).collect()
    }

    /// Adds an episode sent as its file's bytes (checked to belong here); returns its seed.
    fn add(&mut self, episode: &[u8]) -> PyResult<u64> {
        self.writer.add_encoded(episode).map_err(crate::policy::to_py)
    }
}

/// A worker's side of a collection: it records the seeds it is handed.
#[pyclass(name = "Collector", module = "m4diffuser._core", unsendable)]
pub struct PyCollector {
    collector: Collector,
}

#[pymethods]
impl PyCollector {
    #[new]
    fn new(py: Python<'_>, spec_json: &str) -> PyResult<Self> {
        let collector = Collector::new(collection_from(spec_json)?).map_err(|e| errors::agent_to_py(py, e))?;
        Ok(Self { collector })
    }

    /// Records episode `seed`; returns (the episode file's bytes, or None when it is not kept,
    /// success, collided, steps).
    fn record<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
    ) -> PyResult<(Option<Bound<'py, PyBytes>>, bool, bool, usize)> {
        let episode = self.collector.record(seed).map_err(|e| errors::agent_to_py(py, e))?;
        let bytes = if episode.keep {
            Some(PyBytes::new(py, &episode.data.to_bytes().map_err(crate::policy::to_py)?))
        } else {
            None
        };
        Ok((bytes, episode.outcome.success, episode.outcome.collided, episode.outcome.steps))
    }
}
