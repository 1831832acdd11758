//! The runner of a sweep's worker thread: episodes one at a time or several envs in lockstep,
//! the trained policies' action chunks of each round sampled in one batch, each episode the
//! one it would be alone, bit for bit.

use std::collections::HashMap;

use m4d_env::{Action, Env, Observation, Step, THIRD_PERSON_CAMERA, TaskId};

use crate::agent::Agent;
use crate::episode::EpisodeInProgress;
use crate::error::{AgentError, Result};
use crate::floor_plan::FloorPlan;
use crate::policy_agent::PolicyAgent;
use crate::registry::{self, EnvNeeds};
use crate::sweep::{EpisodeJob, EpisodeRecord, EpisodeVideo, Sweep, VIDEO_STRIDE, VideoFrame, view_width};

/// Runs a sweep's episodes on one thread, one at a time or several in lockstep, keeping the
/// envs (and their GL contexts) of finished episodes for the next ones of the same task and
/// needs, and each trained policy loaded once (its episodes share the weights).
#[derive(Default)]
pub struct EpisodeRunner {
    idle_envs: HashMap<(TaskId, EnvNeeds), Vec<Env>>,
    policies: HashMap<(usize, TaskId), PolicyAgent>,
}

/// An episode a runner is stepping.
struct Running {
    job: EpisodeJob,
    seed: u64,
    agent: Box<dyn Agent + Send>,
    needs: EnvNeeds,
    env: Env,
    episode: EpisodeInProgress,
    video: EpisodeVideo,
    /// Seconds of the worker's time spent on this episode (with envs in lockstep, its share of
    /// each round).
    work_s: f64,
}

impl Running {
    /// `error`, said to have happened in this episode of `sweep`.
    fn in_episode(&self, sweep: &Sweep, error: AgentError) -> AgentError {
        episode_error(sweep, self.job, self.seed, error)
    }

    /// Keeps what a video needs of the step the env just took.
    fn film(&mut self, sweep: &Sweep, step: &Step) -> Result<()> {
        let (number, obs) = (step.info.step, &step.obs);
        if number == 1 {
            let goal = self.job.task.goal_site();
            self.video.floor_plan = FloorPlan::of(self.env.physics(), self.env.config().object, goal);
        }
        self.video.path.push((obs.base_pose, obs.ee_pose.pos, step.info.phase.clone()));
        if number % VIDEO_STRIDE == 1 || step.terminated || step.truncated {
            let height = sweep.video_height;
            let view = (height > 0)
                .then(|| self.env.render_view(THIRD_PERSON_CAMERA, view_width(height), height))
                .transpose()?;
            let (phase, cameras) = (step.info.phase.clone(), obs.images.clone());
            self.video.frames.push(VideoFrame { step: number, phase, view, cameras });
        }
        Ok(())
    }
}

impl EpisodeRunner {
    /// Runs episode `job` of `sweep`, with its video frames when the sweep records videos.
    pub fn run(&mut self, sweep: &Sweep, job: EpisodeJob) -> Result<(EpisodeRecord, EpisodeVideo)> {
        let (mut job, mut finished) = (Some(job), None);
        self.run_lockstep(
            sweep,
            1,
            || job.take(),
            |record, video| {
                finished = Some((record, video));
                Ok(())
            },
        )?;
        Ok(finished.expect("the runner finishes the episode it was given"))
    }

    /// Runs the episodes that `next` hands out, up to `envs` of them at a time in lockstep: each
    /// round, every running episode's agent acts (the chunks of the trained policies of one
    /// agent and task sampled in one batch), every env steps, and a finished episode goes to
    /// `finished` while the next job takes its place. Each episode is the one it would be alone,
    /// bit for bit.
    pub fn run_lockstep(
        &mut self,
        sweep: &Sweep,
        envs: usize,
        mut next: impl FnMut() -> Option<EpisodeJob>,
        mut finished: impl FnMut(EpisodeRecord, EpisodeVideo) -> Result<()>,
    ) -> Result<()> {
        let mut running: Vec<Running> = Vec::with_capacity(envs);
        loop {
            while running.len() < envs.max(1) {
                let Some(job) = next() else { break };
                running.push(self.start(sweep, job)?);
            }
            if running.is_empty() {
                return Ok(());
            }
            let round = std::time::Instant::now();
            let actions = act_all(sweep, &mut running)?;
            let mut ended = Vec::new();
            for (k, (r, action)) in running.iter_mut().zip(&actions).enumerate() {
                let step = r.env.step(action).map_err(|e| r.in_episode(sweep, e.into()))?;
                if sweep.video {
                    r.film(sweep, &step).map_err(|e| r.in_episode(sweep, e))?;
                }
                if let Some(outcome) = r.episode.record(&r.env, step) {
                    ended.push((k, outcome));
                }
            }
            let share = round.elapsed().as_secs_f64() / running.len() as f64;
            for r in &mut running {
                r.work_s += share;
            }
            for (k, outcome) in ended.into_iter().rev() {
                let r = running.remove(k);
                let record = EpisodeRecord {
                    task: r.job.task,
                    agent: sweep.agents[r.job.agent].clone(),
                    trial: r.job.trial,
                    outcome,
                    wall_s: r.work_s,
                };
                self.idle_envs.entry((r.job.task, r.needs)).or_default().push(r.env);
                finished(record, r.video)?;
            }
        }
    }

    /// Starts episode `job` of `sweep`: its agent (a loaded policy shared), an idle env of its
    /// task and needs or a new one, both reset to the episode's seed.
    fn start(&mut self, sweep: &Sweep, job: EpisodeJob) -> Result<Running> {
        let started = std::time::Instant::now();
        let name = sweep.agents.get(job.agent).ok_or_else(|| AgentError::InvalidOption {
            option: "agent",
            value: job.agent.to_string(),
            expected: format!("an index below the sweep's {} agents", sweep.agents.len()),
        })?;
        let seed = sweep.spec.seed_base + job.trial;
        let in_episode = |source| episode_error(sweep, job, seed, source);
        let mut agent: Box<dyn Agent + Send> = match self.policies.get(&(job.agent, job.task)) {
            Some(policy) => Box::new(policy.share()),
            None => registry::make(name, job.task, sweep.spec.object).map_err(in_episode)?,
        };
        if let Some(policy) = agent.as_policy() {
            self.policies.entry((job.agent, job.task)).or_insert_with(|| policy.share());
        }
        let needs = EnvNeeds::of(agent.as_ref());
        let mut env = match self.idle_envs.get_mut(&(job.task, needs)).and_then(Vec::pop) {
            Some(env) => env,
            None => Env::new(sweep.env_config(job.task, needs))?,
        };
        let episode = EpisodeInProgress::start(&mut env, agent.as_mut(), seed).map_err(in_episode)?;
        let work_s = started.elapsed().as_secs_f64();
        Ok(Running { job, seed, agent, needs, env, episode, video: EpisodeVideo::default(), work_s })
    }
}

/// The running episodes of one agent and task whose trained policy acts for them together:
/// the first one's job and seed (it stands for the batch in errors), their indices among the
/// running, their agents and observations.
struct PolicyGroup<'a> {
    first: (EpisodeJob, u64),
    members: Vec<usize>,
    agents: Vec<&'a mut PolicyAgent>,
    observations: Vec<&'a Observation>,
}

/// `error`, said to have happened in episode `job` (seed `seed`) of `sweep`.
fn episode_error(sweep: &Sweep, job: EpisodeJob, seed: u64, error: AgentError) -> AgentError {
    let agent = sweep.agents.get(job.agent).cloned().unwrap_or_default();
    AgentError::Episode { task: job.task.name(), agent, seed, source: Box::new(error) }
}

/// The action of every running episode's agent: the trained policies of one agent and task
/// act together, the other agents one by one.
fn act_all(sweep: &Sweep, running: &mut [Running]) -> Result<Vec<Action>> {
    let mut actions: Vec<Option<Action>> = vec![None; running.len()];
    let mut groups: HashMap<(usize, TaskId), PolicyGroup> = HashMap::new();
    for (k, r) in running.iter_mut().enumerate() {
        let Running { job, seed, agent, env, episode, .. } = r;
        let obs = episode.observation();
        if agent.as_policy().is_some() {
            let group = groups.entry((job.agent, job.task)).or_insert_with(|| PolicyGroup {
                first: (*job, *seed),
                members: Vec::new(),
                agents: Vec::new(),
                observations: Vec::new(),
            });
            group.members.push(k);
            group.agents.push(agent.as_policy().expect("checked just before"));
            group.observations.push(obs);
        } else {
            let action = agent.act(obs, env.physics()).map_err(|e| episode_error(sweep, *job, *seed, e))?;
            actions[k] = Some(action);
        }
    }
    for mut group in groups.into_values() {
        let (job, seed) = group.first;
        let together = PolicyAgent::act_together(&mut group.agents, &group.observations)
            .map_err(|e| episode_error(sweep, job, seed, e))?;
        for (k, action) in group.members.into_iter().zip(together) {
            actions[k] = Some(action);
        }
    }
    Ok(actions.into_iter().map(|a| a.expect("every running episode's agent acted")).collect())
}
