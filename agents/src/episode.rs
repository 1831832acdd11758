//! Runs one episode of an agent in an env and sums it up; a hook sees every transition (for
//! recording and video frames).

use crate::agent::Agent;
use crate::error::{AgentError, Result};
use m4d_env::action::Action;
use m4d_env::env::Env;
use m4d_env::observation::{Observation, Step};
use m4d_env::physics::ContactPair;

/// One transition: the observation the agent saw, its action, and the step that followed.
pub struct Transition<'a> {
    /// The env after the step (mutable for rendering other views of it, such as videos' third-person
    /// camera; a hook that changes its state changes the episode).
    pub env: &'a mut Env,
    /// The observation the action was chosen from.
    pub obs: &'a Observation,
    /// The phase of the task when the action was chosen.
    pub phase: &'a str,
    /// The agent's action (in [`run_relabelled_episode`], the label of the state: the env
    /// may have executed another).
    pub action: &'a Action,
    /// What the step returned.
    pub step: &'a Step,
}

/// The outcome of one episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeOutcome {
    /// The episode seed.
    pub seed: u64,
    /// The task's success predicate held.
    pub success: bool,
    /// A collision happened at some step.
    pub collided: bool,
    /// The colliding geom pairs (robot geom first), each once.
    pub collision_pairs: Vec<ContactPair>,
    /// Env steps taken.
    pub steps: usize,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Why the episode was cut short (time limit, divergence), if it was.
    pub truncation: Option<String>,
    /// The task phase at the end.
    pub final_phase: Option<String>,
    /// Distance the base travelled (m).
    pub base_path: f64,
    /// Control ticks whose QP was not solved.
    pub qp_failures: usize,
}

/// A hook that does nothing, for episodes that need only their outcome.
pub fn no_hook(_: &mut Transition) -> Result<()> {
    Ok(())
}

/// Runs episode `seed` of `agent` in `env` (configured for the agent's action mode) until it
/// terminates or is truncated, calling `hook` after every step. The hook's error type is the
/// runner's (the agents' own errors convert into it), so a caller's hook keeps its errors.
pub fn run_episode<E: From<AgentError>>(
    env: &mut Env,
    agent: &mut dyn Agent,
    seed: u64,
    hook: impl FnMut(&mut Transition) -> Result<(), E>,
) -> Result<EpisodeOutcome, E> {
    run_relabelled_episode(env, agent, seed, |action, _, _| Ok(*action), hook)
}

/// [`run_episode`], with the env executing `execute(action, observation, env)` (the env before
/// the step) in place of each of the agent's actions, while the hook sees the agent's own: demonstrations whose
/// states stray from the agent's (noise injection) or are another agent's (DAgger), labelled
/// by the agent.
pub fn run_relabelled_episode<E: From<AgentError>>(
    env: &mut Env,
    agent: &mut dyn Agent,
    seed: u64,
    mut execute: impl FnMut(&Action, &Observation, &mut Env) -> Result<Action, E>,
    mut hook: impl FnMut(&mut Transition) -> Result<(), E>,
) -> Result<EpisodeOutcome, E> {
    let mut episode = EpisodeInProgress::start(env, agent, seed)?;
    loop {
        let action = agent.act(episode.observation(), env.physics())?;
        let executed = execute(&action, episode.observation(), env)?;
        let step = env.step(&executed).map_err(AgentError::from)?;
        let (obs, phase) = (episode.observation(), episode.phase());
        hook(&mut Transition { env: &mut *env, obs, phase, action: &action, step: &step })?;
        if let Some(outcome) = episode.record(env, step) {
            return Ok(outcome);
        }
    }
}

/// An episode under way, stepped by its caller: [`run_relabelled_episode`] runs one to its
/// end, a sweep steps several side by side. Each step: the agent acts on
/// [`EpisodeInProgress::observation`], the env steps, and [`EpisodeInProgress::record`] sums
/// the step up.
#[derive(Debug)]
pub struct EpisodeInProgress {
    outcome: EpisodeOutcome,
    phase: String,
    base: [f64; 3],
    obs: Observation,
}

impl EpisodeInProgress {
    /// Starts episode `seed` of `agent` in `env` (configured for the agent's action mode):
    /// resets both.
    pub fn start(env: &mut Env, agent: &mut dyn Agent, seed: u64) -> Result<Self> {
        if agent.action_mode() != env.config().action_mode {
            return Err(AgentError::ActionModeMismatch {
                agent: agent.name().to_owned(),
                sends: agent.action_mode().name(),
                expects: env.config().action_mode.name(),
            });
        }
        agent.reset(seed);
        let (obs, info) = env.reset(seed)?;
        let phase = info.phase.unwrap_or_default();
        let outcome = EpisodeOutcome {
            seed,
            success: false,
            collided: false,
            collision_pairs: Vec::new(),
            steps: 0,
            sim_time: 0.0,
            truncation: None,
            final_phase: Some(phase.clone()),
            base_path: 0.0,
            qp_failures: 0,
        };
        Ok(Self { outcome, phase, base: env.physics().base_pose(), obs })
    }

    /// The observation the agent acts on next.
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// The task phase when that observation was made.
    pub fn phase(&self) -> &str {
        &self.phase
    }

    /// Sums up `step`, the one `env` just took: the outcome when the episode ended with it.
    pub fn record(&mut self, env: &Env, step: Step) -> Option<EpisodeOutcome> {
        let outcome = &mut self.outcome;
        let now = env.physics().base_pose();
        outcome.base_path += (now[0] - self.base[0]).hypot(now[1] - self.base[1]);
        self.base = now;
        outcome.steps = step.info.step;
        outcome.sim_time = step.info.time;
        outcome.collided |= step.info.collision;
        for pair in &step.info.collision_pairs {
            if !outcome.collision_pairs.contains(pair) {
                outcome.collision_pairs.push(pair.clone());
            }
        }
        outcome.qp_failures += step.info.controller.as_ref().map_or(0, |c| c.solves.failures);
        if let Some(p) = &step.info.phase {
            self.phase.clone_from(p);
        }
        outcome.final_phase = step.info.phase.clone();
        if step.terminated || step.truncated {
            outcome.success = step.info.success;
            outcome.truncation = step.info.truncation.clone();
            return Some(outcome.clone());
        }
        self.obs = step.obs;
        None
    }
}
