//! Evaluation sweeps: tasks x agents x seeds on worker threads, each worker with its own envs
//! (and GL contexts), results appended per episode so that an interrupted sweep resumes
//! without redoing finished episodes.

use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::episode::{EpisodeOutcome, run_episode};
use m4d_env::{ActionMode, CameraImage, Env, EnvConfig, ObjectKind, Placement, TaskId};

use crate::agents;

/// The settings a sweep's episodes share: a resumed sweep must keep them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Controller preset executing `ee_goal` actions.
    pub controller: String,
    /// Object name.
    pub object: String,
    /// Placement name.
    pub placement: String,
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
    /// Task name.
    pub task: String,
    /// Agent name.
    pub agent: String,
    /// Trial index.
    pub trial: u64,
    /// What happened.
    #[serde(flatten)]
    pub outcome: EpisodeOutcome,
    /// Wall-clock seconds the episode took (not deterministic).
    pub wall_s: f64,
}

/// One unit of work.
#[derive(Debug, Clone, Copy)]
struct Job {
    task: TaskId,
    /// Index into the sweep's agents.
    agent: usize,
    trial: u64,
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
    /// Write an animated GIF of each episode.
    pub video: bool,
}

/// File names inside a sweep folder.
pub const SPEC_FILE: &str = "sweep.json";
/// Per-episode records, one JSON object a line, appended as episodes finish.
pub const LOG_FILE: &str = "results.jsonl";

/// The most worker threads a sweep runs.
pub const MAX_JOBS: usize = 256;

/// Cuts a last line that a kill left without its newline off the log, so that the next record
/// appended starts on a line of its own (and is not lost with the torn one).
fn repair_log_tail(path: &Path) -> Result<()> {
    let Ok(bytes) = std::fs::read(path) else { return Ok(()) };
    if bytes.last().is_none_or(|b| *b == b'\n') {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    tracing::warn!("{}: dropped a torn last record ({} bytes)", path.display(), bytes.len() - keep);
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .with_context(|| format!("cannot repair {}", path.display()))?;
    file.set_len(keep as u64).with_context(|| format!("cannot repair {}", path.display()))?;
    file.sync_all()?;
    Ok(())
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
        if self.jobs == 0 || self.jobs > MAX_JOBS {
            bail!("--jobs {}: expected 1 to {MAX_JOBS} worker threads", self.jobs);
        }
        if self.trials == 0 {
            bail!("--trials 0: expected at least one trial");
        }
        if self.tasks.is_empty() || self.agents.is_empty() {
            bail!("a sweep needs at least one task and one agent");
        }
        if self.spec.seed_base.checked_add(self.trials - 1).is_none() {
            bail!(
                "--seed {} with --trials {}: trial seeds would pass {}; expected --seed + --trials - 1 <= {}",
                self.spec.seed_base,
                self.trials,
                u64::MAX,
                u64::MAX
            );
        }
        if self.episode_count().is_none() {
            bail!(
                "--trials {}: {} tasks x {} agents x trials overflows a count",
                self.trials,
                self.tasks.len(),
                self.agents.len()
            );
        }
        if self.spec.image_size == 0 {
            bail!("--size 0: expected a positive image size in pixels");
        }
        Preset::parse(&self.spec.controller).map_err(anyhow::Error::msg)?;
        ObjectKind::parse(&self.spec.object)?;
        Placement::parse(&self.spec.placement)?;
        Ok(())
    }

    /// Episodes in the sweep, if the count fits.
    fn episode_count(&self) -> Option<u64> {
        (self.tasks.len() as u64).checked_mul(self.agents.len() as u64)?.checked_mul(self.trials)
    }

    /// Whether an episode of `task` by `agent`, trial `trial`, belongs to this sweep (a resumed
    /// folder may hold records of other tasks, agents or more trials).
    fn includes(&self, task: &str, agent: &str, trial: u64) -> bool {
        self.tasks.iter().any(|t| t.name() == task) && self.agents.iter().any(|a| a == agent) && trial < self.trials
    }

    /// The `index`-th job of the sweep (task-major, then agent, then trial).
    fn job(&self, index: u64) -> Job {
        let per_task = self.agents.len() as u64 * self.trials;
        Job {
            task: self.tasks[(index / per_task) as usize],
            agent: ((index % per_task) / self.trials) as usize,
            trial: index % self.trials,
        }
    }

    /// Runs the sweep into `out` (refused if it holds another run, unless `resume`), returning
    /// every record of the sweep (earlier ones included), sorted. A folder whose earlier sweep
    /// finished no episode (it failed before its first) holds no run and is reused.
    pub fn run(&self, out: &Path, resume: bool) -> Result<Vec<EpisodeRecord>> {
        self.validate()?;
        crate::output::ensure_dir(out)?;
        let spec_path = out.join(SPEC_FILE);
        let log_path = out.join(LOG_FILE);
        let mut records: Vec<EpisodeRecord> = read_log(&log_path)?;
        let other_files = std::fs::read_dir(out)?
            .filter_map(|entry| entry.ok())
            .filter(|entry| {
                let name = entry.file_name();
                let empty_videos =
                    name == "videos" && std::fs::read_dir(entry.path()).is_ok_and(|mut d| d.next().is_none());
                !(name == SPEC_FILE || name == LOG_FILE || empty_videos)
            })
            .count();
        let holds_run = !records.is_empty() || other_files > 0;
        if holds_run && !resume {
            bail!(
                "{} is not empty; pass --resume to carry on the sweep there, or choose another folder",
                out.display()
            );
        }
        if spec_path.exists() && !records.is_empty() {
            let earlier: SweepSpec = serde_json::from_str(&std::fs::read_to_string(&spec_path)?)
                .with_context(|| format!("{} is not a sweep description", spec_path.display()))?;
            if earlier != self.spec {
                bail!("{} was run with {earlier:?}; this run asks for {:?}", out.display(), self.spec);
            }
        } else if holds_run && !spec_path.exists() {
            bail!("{} holds files but no {SPEC_FILE}: it is not a sweep to resume", out.display());
        }
        crate::output::write_json(&spec_path, &self.spec)?;
        repair_log_tail(&log_path)?;
        let done: HashSet<(String, String, u64)> =
            records.iter().map(|r| (r.task.clone(), r.agent.clone(), r.trial)).collect();
        let total = self.episode_count().expect("validated");
        let is_done =
            |job: &Job| done.contains(&(job.task.name().to_owned(), self.agents[job.agent].clone(), job.trial));
        let finished = done.iter().filter(|(task, agent, trial)| self.includes(task, agent, *trial)).count() as u64;
        let bar = ProgressBar::new(total).with_position(finished);
        bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} eta {eta} {msg}")?);
        // jobs are handed out lazily by index, skipping the finished ones
        let next = AtomicU64::new(0);
        let take = || loop {
            let index = next.fetch_add(1, Ordering::Relaxed);
            if index >= total {
                return None;
            }
            let job = self.job(index);
            if !is_done(&job) {
                return Some(job);
            }
        };
        let log = Mutex::new(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log_path)
                .with_context(|| format!("cannot open {}", log_path.display()))?,
        );
        let fresh = Mutex::new(Vec::new());
        let video_dir = out.join("videos");
        if self.video {
            crate::output::ensure_dir(&video_dir)?;
        }
        let workers = (self.jobs as u64).min(total - finished).max(1) as usize;
        std::thread::scope(|scope| -> Result<()> {
            let workers: Vec<_> = (0..workers)
                .map(|k| {
                    std::thread::Builder::new().name(format!("sweep-{k}")).spawn_scoped(scope, || -> Result<()> {
                        let mut envs: HashMap<(TaskId, ActionMode, Option<usize>), Env> = HashMap::new();
                        loop {
                            let Some(job) = take() else { return Ok(()) };
                            let (record, frames) = self.run_job(job, &mut envs)?;
                            if self.video {
                                let agent = self.agents[job.agent].replace(['/', '\\'], "_");
                                let name = format!("{}_{agent}_{:03}.gif", job.task.name(), job.trial);
                                crate::output::write_gif(&video_dir.join(name), &frames)?;
                            }
                            let line = serde_json::to_string(&record)?;
                            {
                                let mut file = log.lock().expect("log lock");
                                writeln!(file, "{line}")?;
                                file.flush()?;
                            }
                            bar.set_message(format!(
                                "{} {} #{}: {}",
                                record.task,
                                record.agent,
                                record.trial,
                                if record.outcome.success { "success" } else { "failure" }
                            ));
                            bar.inc(1);
                            fresh.lock().expect("records lock").push(record);
                        }
                    })
                })
                .collect::<std::io::Result<_>>()
                .context("cannot start the sweep's worker threads")?;
            for worker in workers {
                worker.join().map_err(|_| anyhow::anyhow!("a sweep worker panicked"))??;
            }
            Ok(())
        })?;
        bar.finish();
        records.extend(fresh.into_inner().expect("records lock"));
        records.retain(|r| self.includes(&r.task, &r.agent, r.trial));
        records.sort_by(|a, b| (&a.task, &a.agent, a.trial).cmp(&(&b.task, &b.agent, b.trial)));
        records.dedup_by(|a, b| a.task == b.task && a.agent == b.agent && a.trial == b.trial);
        Ok(records)
    }

    /// Runs one episode, with frames for the video when asked.
    fn run_job(
        &self,
        job: Job,
        envs: &mut HashMap<(TaskId, ActionMode, Option<usize>), Env>,
    ) -> Result<(EpisodeRecord, Vec<Vec<CameraImage>>)> {
        let object = ObjectKind::parse(&self.spec.object)?;
        let name = &self.agents[job.agent];
        let mut agent = agents::make(name, job.task, object)?;
        let (mode, images) = (agent.action_mode(), agent.image_size());
        let env = match envs.entry((job.task, mode, images)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(Env::new(self.env_config(job.task, mode, images)?)?)
            }
        };
        let seed = self.spec.seed_base + job.trial;
        let started = std::time::Instant::now();
        let mut frames = Vec::new();
        let outcome = run_episode(env, agent.as_mut(), seed, |t| {
            if self.video && t.step.info.step % VIDEO_STRIDE == 1 {
                frames.push(t.step.obs.images.clone());
            }
            Ok(())
        })
        .with_context(|| format!("{} with {name} (seed {seed})", job.task.name()))?;
        let record = EpisodeRecord {
            task: job.task.name().into(),
            agent: name.clone(),
            trial: job.trial,
            outcome,
            wall_s: started.elapsed().as_secs_f64(),
        };
        Ok((record, frames))
    }

    /// The env of `task` for an agent of `mode` that needs images of side `images`, if any.
    fn env_config(&self, task: TaskId, mode: ActionMode, images: Option<usize>) -> Result<EnvConfig> {
        let preset = Preset::parse(&self.spec.controller).map_err(anyhow::Error::msg)?;
        let render = self.spec.render || self.video || images.is_some();
        let size = images.unwrap_or(self.spec.image_size);
        Ok(EnvConfig {
            task: Some(task),
            object: ObjectKind::parse(&self.spec.object)?,
            placement: Placement::parse(&self.spec.placement)?,
            action_mode: mode,
            controller: ControllerConfig::preset(preset),
            render,
            observe_images: render,
            image_width: size,
            image_height: size,
            ..EnvConfig::default()
        })
    }
}

/// Every this many env steps a video frame is kept (2 frames a second at 10 Hz).
const VIDEO_STRIDE: usize = 5;
