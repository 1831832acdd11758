//! Evaluation sweeps: tasks x agents x seeds on worker threads, each worker with its own envs
//! (and GL contexts), several of them stepped in lockstep (`lockstep`), results appended per
//! episode so that an interrupted sweep resumes
//! without redoing finished episodes. A [`SweepObserver`] sees the progress and each
//! episode's video frames (the command line shows a progress bar and writes GIFs).

use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::{CameraImage, EnvConfig, ObjectKind, Placement, TaskId};

use crate::episode::EpisodeOutcome;
use crate::error::{AgentError, Result};
use crate::floor_plan::FloorPlan;
pub use crate::lockstep::EpisodeRunner;
use crate::registry::{self, EnvNeeds};

/// The settings a sweep's episodes share: a resumed sweep must keep them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Controller preset executing `ee_goal` actions.
    pub controller: Preset,
    /// The object.
    pub object: ObjectKind,
    /// The goal placement.
    pub placement: Placement,
    /// First seed; trial k uses seed `seed_base + k`.
    pub seed_base: u64,
    /// Render camera images for the agents (needed by image-based policies and videos).
    pub render: bool,
    /// Image size (px).
    pub image_size: usize,
}

/// One evaluated episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// The task.
    pub task: TaskId,
    /// Agent name.
    pub agent: String,
    /// Trial index.
    pub trial: u64,
    /// What happened.
    #[serde(flatten)]
    pub outcome: EpisodeOutcome,
    /// Wall-clock seconds of its worker's time the episode took (with envs in lockstep, its share
    /// of each round; not deterministic).
    pub wall_s: f64,
}

/// One episode of a sweep: a task, an agent (its index in the sweep's agents) and a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeJob {
    /// The task.
    pub task: TaskId,
    /// Index into the sweep's agents.
    pub agent: usize,
    /// The trial (seed `seed_base + trial`).
    pub trial: u64,
}

/// A sweep to run.
pub struct Sweep {
    /// The shared settings.
    pub spec: SweepSpec,
    /// Tasks to evaluate.
    pub tasks: Vec<TaskId>,
    /// Agents to evaluate (names or checkpoint paths).
    pub agents: Vec<String>,
    /// Trials per task and agent.
    pub trials: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Envs each worker steps in lockstep, their policies' chunks sampled as one batch
    /// ([`DEFAULT_ENVS_PER_JOB`] unless told otherwise).
    pub envs_per_job: usize,
    /// Render every episode and hand its video frames to the observer.
    pub video: bool,
    /// Height of the third-person view in video frames (px; 4:3), 0 for none.
    pub video_height: usize,
}

/// What a sweep that records videos keeps of an episode: its frames, and for a top-down plot
/// its layout and the base pose and TCP position after every step, with the phase.
#[derive(Debug, Clone, Default)]
pub struct EpisodeVideo {
    /// Every [`VIDEO_STRIDE`]-th step's frame, and the last.
    pub frames: Vec<VideoFrame>,
    /// The tables, obstacles, object start and goal of the episode.
    pub floor_plan: FloorPlan,
    /// (base x, y, yaw; TCP position; phase) after every step.
    pub path: Vec<([f64; 3], [f64; 3], Option<String>)>,
}

/// One video frame of a sweep's episode: the step, the task phase, the scene's third-person
/// view (when the sweep renders one) and the robot's cameras.
#[derive(Debug, Clone)]
pub struct VideoFrame {
    /// The env step after which it was taken.
    pub step: usize,
    /// The task phase then.
    pub phase: Option<String>,
    /// The third-person view.
    pub view: Option<CameraImage>,
    /// The robot's cameras.
    pub cameras: Vec<CameraImage>,
}

/// What a running sweep reports. Its methods are called from the worker threads.
pub trait SweepObserver: Sync {
    /// The sweep starts with `finished` of its `total` episodes done by an earlier run.
    fn started(&self, _finished: u64, _total: u64) {}
    /// An episode finished (its record is already in the log); `video` holds its frames and
    /// path when the sweep records videos (and nothing otherwise).
    fn finished(&self, _record: &EpisodeRecord, _video: &EpisodeVideo) -> Result<()> {
        Ok(())
    }
    /// Whether what [`SweepObserver::finished`] made of an earlier run's episode is all there
    /// (its video files, say); a resumed sweep runs the episodes that are not complete again
    /// (the same seed gives the same record).
    fn complete(&self, _record: &EpisodeRecord) -> bool {
        true
    }
}

/// An observer that reports nothing.
pub struct Silent;

impl SweepObserver for Silent {}

/// File names inside a sweep folder.
pub const SPEC_FILE: &str = "sweep.json";
/// Per-episode records, one JSON object a line, appended as episodes finish.
pub const LOG_FILE: &str = "results.jsonl";

/// The most worker threads a sweep runs.
pub const MAX_JOBS: usize = 256;

/// The most envs a sweep's worker steps in lockstep.
pub const MAX_ENVS_PER_JOB: usize = 64;

/// The envs a sweep's worker steps in lockstep by default. On the reference machine (one worker
/// on one core, `pick-place-easy`, 32 px) 8 envs ran 1.18x the episodes per minute of one env
/// for `m4diffuser` and 1.19x for `dp-multi-remqp`; 4 and 16 did no better than 8.
pub const DEFAULT_ENVS_PER_JOB: usize = 8;

/// Cuts a last line that a kill left without its newline off the log, so that the next record
/// appended starts on a line of its own (and is not lost with the torn one).
fn repair_log_tail(path: &Path) -> Result<()> {
    let Ok(bytes) = std::fs::read(path) else { return Ok(()) };
    if bytes.last().is_none_or(|b| *b == b'\n') {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    tracing::warn!("{}: dropped a torn last record ({} bytes)", path.display(), bytes.len() - keep);
    let file = std::fs::OpenOptions::new().write(true).open(path).map_err(AgentError::io(path))?;
    file.set_len(keep as u64).map_err(AgentError::io(path))?;
    file.sync_all().map_err(AgentError::io(path))
}

/// Reads the finished records of an earlier run; a line cut short by a kill is dropped.
fn read_log(path: &Path) -> Result<Vec<EpisodeRecord>> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(Vec::new()) };
    let mut records = Vec::new();
    for (number, line) in text.lines().enumerate() {
        match serde_json::from_str::<EpisodeRecord>(line) {
            Ok(record) => records.push(record),
            Err(error) => tracing::warn!("{}:{}: dropped an unreadable record ({error})", path.display(), number + 1),
        }
    }
    Ok(records)
}

impl Sweep {
    /// Checks the sweep's ranges before anything is written; the message names the option.
    pub fn validate(&self) -> Result<()> {
        let invalid =
            |option, value: String, expected: String| Err(AgentError::InvalidOption { option, value, expected });
        if self.jobs == 0 || self.jobs > MAX_JOBS {
            return invalid("--jobs", self.jobs.to_string(), format!("expected 1 to {MAX_JOBS} worker threads"));
        }
        if self.envs_per_job == 0 || self.envs_per_job > MAX_ENVS_PER_JOB {
            let expected = format!("expected 1 to {MAX_ENVS_PER_JOB} envs a worker");
            return invalid("--envs-per-job", self.envs_per_job.to_string(), expected);
        }
        if self.trials == 0 {
            return invalid("--trials", "0".into(), "expected at least one trial".into());
        }
        let names: Vec<&str> = self.tasks.iter().map(|t| t.name()).collect();
        for (option, list) in [("--tasks", names), ("--agents", self.agents.iter().map(String::as_str).collect())] {
            if let Some((k, _)) = list.iter().enumerate().find(|(k, name)| list[..*k].contains(name)) {
                let expected = format!("each once; '{}' is listed twice", list[k]);
                return invalid(option, list.join(","), expected);
            }
        }
        if self.tasks.is_empty() || self.agents.is_empty() {
            let counts = format!("{} tasks, {} agents", self.tasks.len(), self.agents.len());
            return invalid("--tasks/--agents", counts, "a sweep needs at least one task and one agent".into());
        }
        if self.spec.seed_base.checked_add(self.trials - 1).is_none() {
            return invalid(
                "--seed",
                format!("{} with --trials {}", self.spec.seed_base, self.trials),
                format!("trial seeds would pass {}; expected --seed + --trials - 1 <= {}", u64::MAX, u64::MAX),
            );
        }
        if self.episode_count().is_none() {
            let counts = format!("{} tasks x {} agents x trials", self.tasks.len(), self.agents.len());
            return invalid("--trials", self.trials.to_string(), format!("{counts} overflows a count"));
        }
        if self.spec.image_size == 0 {
            return invalid("--size", "0".into(), "expected a positive image size in pixels".into());
        }
        if self.video && !VIDEO_HEIGHTS.contains(&self.video_height) {
            return invalid("--video-size", self.video_height.to_string(), video_heights_expected());
        }
        Ok(())
    }

    /// Episodes in the sweep, if the count fits.
    fn episode_count(&self) -> Option<u64> {
        (self.tasks.len() as u64).checked_mul(self.agents.len() as u64)?.checked_mul(self.trials)
    }

    /// Whether an episode of `task` by `agent`, trial `trial`, belongs to this sweep (a resumed
    /// folder may hold records of other tasks, agents or more trials).
    fn includes(&self, task: TaskId, agent: &str, trial: u64) -> bool {
        self.tasks.contains(&task) && self.agents.iter().any(|a| a == agent) && trial < self.trials
    }

    /// The `index`-th episode of the sweep (task-major, then agent, then trial).
    fn job(&self, index: u64) -> EpisodeJob {
        let per_task = self.agents.len() as u64 * self.trials;
        EpisodeJob {
            task: self.tasks[(index / per_task) as usize],
            agent: ((index % per_task) / self.trials) as usize,
            trial: index % self.trials,
        }
    }

    /// Opens `out` for this sweep: refused if it holds another run (unless `resume`) or a run
    /// with other settings; writes the spec, cuts a torn last record off the log and reads the
    /// records of earlier runs. A folder whose earlier sweep finished no episode (it failed
    /// before its first) holds no run and is reused.
    pub fn open(&self, out: &Path, resume: bool) -> Result<SweepLog> {
        self.validate()?;
        let lock = m4d_policy::folder_lock::FolderLock::acquire(out).map_err(AgentError::Write)?;
        match self.open_locked(out, resume) {
            Ok((file, records)) => Ok(SweepLog { path: out.join(LOG_FILE), file, records, _lock: lock }),
            Err(error) => {
                // a refusal leaves the folder as it was
                lock.abandon();
                Err(error)
            }
        }
    }

    /// [`Sweep::open`]'s checks and preparation, with the folder locked: the log opened for
    /// appending and the records it holds.
    fn open_locked(&self, out: &Path, resume: bool) -> Result<(std::fs::File, Vec<EpisodeRecord>)> {
        let spec_path = out.join(SPEC_FILE);
        let log_path = out.join(LOG_FILE);
        let earlier: Vec<EpisodeRecord> = read_log(&log_path)?;
        let other_files = std::fs::read_dir(out)
            .map_err(AgentError::io(out))?
            .filter_map(|entry| entry.ok())
            .filter(|entry| {
                let name = entry.file_name();
                let empty_videos =
                    name == "videos" && std::fs::read_dir(entry.path()).is_ok_and(|mut d| d.next().is_none());
                !(name == SPEC_FILE || name == LOG_FILE || name == m4d_policy::folder_lock::LOCK_FILE || empty_videos)
            })
            .count();
        let holds_run = !earlier.is_empty() || other_files > 0;
        let folder = |problem: String| Err(AgentError::SweepFolder { path: out.to_owned(), problem });
        if holds_run && !resume {
            return folder("is not empty; pass --resume to carry on the sweep there, or choose another folder".into());
        }
        if spec_path.exists() && !earlier.is_empty() {
            let text = std::fs::read_to_string(&spec_path).map_err(AgentError::io(&spec_path))?;
            let before: SweepSpec =
                serde_json::from_str(&text).map_err(|source| AgentError::Json { path: spec_path.clone(), source })?;
            if before != self.spec {
                return folder(format!(
                    "was run with other settings than this sweep's ({}); sweep into another folder",
                    m4d_policy::differences::describe_differences(&before, &self.spec)
                ));
            }
        } else if holds_run && !spec_path.exists() {
            return folder(format!("holds files but no {SPEC_FILE}: it is not a sweep to resume"));
        }
        let spec_text = serde_json::to_string_pretty(&self.spec).expect("a sweep spec serializes");
        m4d_policy::atomic::write_atomic(&spec_path, spec_text.as_bytes()).map_err(AgentError::Write)?;
        repair_log_tail(&log_path)?;
        let file =
            std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(AgentError::io(&log_path))?;
        Ok((file, earlier))
    }

    /// The episodes of the sweep that `log` does not hold yet, in sweep order.
    pub fn pending(&self, log: &SweepLog) -> Vec<EpisodeJob> {
        let done: HashSet<(TaskId, &str, u64)> =
            log.records.iter().map(|r| (r.task, r.agent.as_str(), r.trial)).collect();
        let total = self.episode_count().expect("validated");
        (0..total)
            .map(|index| self.job(index))
            .filter(|job| !done.contains(&(job.task, self.agents[job.agent].as_str(), job.trial)))
            .collect()
    }

    /// The episodes that `log` holds but whose outputs `observer` finds incomplete (a video
    /// that a killed run did not write), to run again.
    fn incomplete(&self, log: &SweepLog, observer: &dyn SweepObserver) -> Vec<EpisodeJob> {
        self.select(log.records.clone())
            .into_iter()
            .filter(|record| !observer.complete(record))
            .filter_map(|record| {
                let agent = self.agents.iter().position(|a| *a == record.agent)?;
                Some(EpisodeJob { task: record.task, agent, trial: record.trial })
            })
            .collect()
    }

    /// The number of episodes in the sweep ([`Sweep::validate`] checked that it fits).
    pub fn total(&self) -> u64 {
        self.episode_count().expect("validated")
    }

    /// The sweep's records among `records` (a resumed folder may hold others), sorted by task,
    /// agent and trial, one per episode.
    pub fn select(&self, mut records: Vec<EpisodeRecord>) -> Vec<EpisodeRecord> {
        records.retain(|r| self.includes(r.task, &r.agent, r.trial));
        records.sort_by(|a, b| (a.task.name(), &a.agent, a.trial).cmp(&(b.task.name(), &b.agent, b.trial)));
        records.dedup_by(|a, b| a.task == b.task && a.agent == b.agent && a.trial == b.trial);
        records
    }

    /// Runs the sweep into `out` (refused if it holds another run, unless `resume`) on
    /// [`Sweep::jobs`] threads, returning every record of the sweep (earlier ones included),
    /// sorted.
    pub fn run(&self, out: &Path, resume: bool, observer: &dyn SweepObserver) -> Result<Vec<EpisodeRecord>> {
        let log = self.open(out, resume)?;
        let mut pending = self.incomplete(&log, observer);
        pending.extend(self.pending(&log));
        let total = self.total();
        observer.started(total - pending.len() as u64, total);
        // episodes are handed out in order to whichever worker is free
        let log = Mutex::new(log);
        crate::workers::run_pool(
            pending.len(),
            self.jobs,
            "sweep",
            || Ok(EpisodeRunner::default()),
            |runner, queue| {
                let next = || queue.take().map(|index| pending[index]);
                runner.run_lockstep(self, self.envs_per_job, next, |record, video| {
                    log.lock().expect("log lock").append(record.clone())?;
                    observer.finished(&record, &video)
                })
            },
        )?;
        Ok(self.select(log.into_inner().expect("log lock").records))
    }

    /// The env of `task` for an agent with `needs`.
    pub(crate) fn env_config(&self, task: TaskId, needs: EnvNeeds) -> EnvConfig {
        let render = self.spec.render || self.video;
        let size = self.spec.image_size;
        let config = EnvConfig {
            task: Some(task),
            object: self.spec.object,
            placement: self.spec.placement,
            controller: ControllerConfig::preset(self.spec.controller),
            render,
            observe_images: render,
            image_width: size,
            image_height: size,
            ..EnvConfig::default()
        };
        registry::config_for(config, needs)
    }
}

/// A sweep folder's log opened for appending, with the records it holds.
#[derive(Debug)]
pub struct SweepLog {
    path: PathBuf,
    file: std::fs::File,
    records: Vec<EpisodeRecord>,
    /// The folder's lock, held while the sweep writes: a second sweep into it is refused.
    _lock: m4d_policy::folder_lock::FolderLock,
}

impl SweepLog {
    /// The records of earlier runs and those appended since.
    pub fn records(&self) -> &[EpisodeRecord] {
        &self.records
    }

    /// Appends one finished episode as a line of its own, flushed before this returns.
    pub fn append(&mut self, record: EpisodeRecord) -> Result<()> {
        // one write of the whole line, so that a kill leaves at most a torn last line
        let line = serde_json::to_string(&record).expect("a record serializes") + "\n";
        self.file.write_all(line.as_bytes()).map_err(AgentError::io(&self.path))?;
        self.records.push(record);
        Ok(())
    }
}

/// Every this many env steps a video frame is kept (2 frames a second at 10 Hz), and the last.
pub const VIDEO_STRIDE: usize = 5;

/// The heights of the third-person view that videos take: the H.264 encoder refuses frames
/// much smaller, and the scenes' offscreen buffer holds at most 960 rows.
pub const VIDEO_HEIGHTS: std::ops::RangeInclusive<usize> = 64..=960;

/// What [`VIDEO_HEIGHTS`] expects, for messages.
pub fn video_heights_expected() -> String {
    format!("expected a view height of {} to {} px", VIDEO_HEIGHTS.start(), VIDEO_HEIGHTS.end())
}

/// The width of a third-person view `height` px high (4:3, even, as H.264 needs).
pub fn view_width(height: usize) -> usize {
    (height * 4 / 3) & !1
}
