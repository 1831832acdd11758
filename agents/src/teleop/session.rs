//! A teleoperation session: a device's commands executed through the whole-body controller as
//! `ee_twist` actions at the env rate, episode after episode, recorded in the dataset format.
//!
//! An episode ends when the task succeeds (kept), at the time limit (kept only with
//! `keep_failures`), or on the device's save (kept, with its outcome) or discard event; the
//! next one starts from the next seed. A recording keeps, per episode, the policy cameras'
//! images, the proprioception, `joint_velocity` labels (what the controller commanded),
//! `ee_goal` labels derived from the executed motion (see [`label_lookahead`]) and phases, plus
//! the device's commands as a script (`teleop/episode_NNNNNN.txt`) that replays the episode.

use std::path::{Path, PathBuf};

use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::observation::Observation;
use m4d_env::physics::Pose;
use m4d_env::{Action, ActionMode, EeTwistAction, Env, EnvConfig, ObjectKind, Placement, TaskId};
use m4d_policy::atomic::write_atomic;
use m4d_policy::dataset::{DatasetSpec, DatasetWriter, EpisodeData, episode_file_name};

use super::command::{TeleopCommand, TeleopEvent};
use super::script::script_lines;
use crate::collection::camera_images;
use crate::error::{AgentError, Result};

/// The agent name of teleoperated datasets.
pub const TELEOP_AGENT: &str = "teleop";
/// The folder of a recording that holds each kept episode's commands.
pub const SCRIPT_FOLDER: &str = "teleop";

/// The settings of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopSpec {
    /// Task to demonstrate.
    pub task: TaskId,
    /// Controller preset executing the twists.
    pub controller: Preset,
    /// The object.
    pub object: ObjectKind,
    /// The goal placement.
    pub placement: Placement,
    /// Cameras to record.
    pub cameras: Vec<String>,
    /// Side of the recorded square camera images (px).
    pub size: usize,
    /// Seed of the first episode (a resumed recording skips the seeds it holds).
    pub seed: u64,
    /// Dataset folder to record into, if any.
    pub record: Option<PathBuf>,
    /// Carry on the dataset in `record`.
    pub resume: bool,
    /// Keep episodes that reach the time limit too.
    pub keep_failures: bool,
}

/// How an episode ended.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeEnd {
    /// Its seed.
    pub seed: u64,
    /// Env steps taken.
    pub steps: usize,
    /// The task's success predicate held.
    pub success: bool,
    /// A collision happened.
    pub collided: bool,
    /// Why it ended: "success", "saved", "discarded", or the truncation reason.
    pub reason: String,
    /// The episode file written, if it was kept in a recording.
    pub file: Option<PathBuf>,
}

/// One line for the console: `episode 3: saved after 120 steps (success true, collided false),
/// kept as ...`.
impl std::fmt::Display for EpisodeEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "episode {}: {} after {} steps (success {}, collided {}), ",
            self.seed, self.reason, self.steps, self.success, self.collided
        )?;
        match &self.file {
            Some(file) => write!(f, "kept as {}", file.display()),
            None => write!(f, "not kept"),
        }
    }
}

/// The counters of the episode running, for the heads-up line.
#[derive(Debug, Clone, Default)]
struct Counters {
    steps: usize,
    collisions: usize,
    qp_failures: usize,
    icn: f64,
    phase: String,
    success: bool,
}

/// An episode being recorded: the dataset's data with placeholder `ee_goal` labels, and the
/// executed motion they are derived from.
struct Recording {
    data: EpisodeData,
    /// TCP poses before each step and after the last.
    poses: Vec<Pose>,
    /// Rear camera angles, likewise.
    cam_angles: Vec<f64>,
    /// The gripper target of each step.
    grippers: Vec<f64>,
}

/// A running session.
pub struct TeleopSession {
    spec: TeleopSpec,
    env: Env,
    dataset: Option<DatasetWriter>,
    seed: u64,
    obs: Observation,
    counters: Counters,
    recording: Option<Recording>,
    script: Vec<String>,
    kept: usize,
    lookahead: usize,
}

/// The number of env steps ahead whose TCP pose labels a step: the servo drives the TCP at
/// `gain * (goal - pose)`, so the goal that commands the velocity executed over the next
/// `1 / gain` seconds is the pose reached then, `round(1 / (gain * env_dt))` steps later
/// (7 at the default gain 1.5 1/s and 0.1 s steps). Steps near the end take the last pose.
pub fn label_lookahead(controller: &ControllerConfig, env_dt: f64) -> usize {
    ((1.0 / (controller.servo.gain_linear * env_dt)).round() as usize).max(1)
}

impl TeleopSession {
    /// Checks `spec`, builds the env (rendering the cameras only when recording), opens the
    /// dataset and starts the first episode.
    pub fn new(spec: TeleopSpec) -> Result<Self> {
        let (task, preset, object, placement) = (spec.task, spec.controller, spec.object, spec.placement);
        if spec.size == 0 {
            return Err(AgentError::InvalidOption {
                option: "--size",
                value: "0".into(),
                expected: "a positive image size in pixels".into(),
            });
        }
        let recording = spec.record.is_some();
        let config = EnvConfig {
            task: Some(task),
            object,
            placement,
            action_mode: ActionMode::EeTwist,
            controller: ControllerConfig::preset(preset),
            cameras: spec.cameras.clone(),
            image_width: spec.size,
            image_height: spec.size,
            render: recording,
            observe_images: recording,
            ..EnvConfig::default()
        };
        let lookahead = label_lookahead(&config.controller, config.env_dt);
        let dataset_spec = DatasetSpec {
            task: task.name().into(),
            object: object.name().into(),
            placement: placement.name().into(),
            agent: TELEOP_AGENT.into(),
            controller: preset.name().into(),
            cameras: spec.cameras.clone(),
            image_size: [spec.size, spec.size],
            env_dt: config.env_dt,
            goal_noise: 0.0,
            driver: None,
            joint_velocity_relabelled: false,
            cloud_points: 0,
        };
        let env = Env::new(config)?;
        let dataset = match &spec.record {
            Some(dir) => Some(DatasetWriter::open(dir, dataset_spec, spec.resume).map_err(AgentError::Write)?),
            None => None,
        };
        // a placeholder until `start_episode` resets the env
        let obs = Observation::proprioceptive(env.physics());
        let mut session = Self {
            seed: spec.seed,
            spec,
            env,
            dataset,
            obs,
            counters: Counters::default(),
            recording: None,
            script: Vec::new(),
            kept: 0,
            lookahead,
        };
        session.start_episode(session.spec.seed)?;
        Ok(session)
    }

    /// The env.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The env, mutable (for a viewer to show its physics).
    pub fn env_mut(&mut self) -> &mut Env {
        &mut self.env
    }

    /// Env steps taken in the episode running.
    pub fn steps(&self) -> usize {
        self.counters.steps
    }

    /// The seed of the episode running.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Episodes kept in the recording by this session.
    pub fn kept(&self) -> usize {
        self.kept
    }

    /// Ends the recording of a session that could not run (its window did not open): a
    /// recording that kept nothing leaves its folder as it found it.
    pub fn abandon_recording(&mut self) {
        if let Some(writer) = self.dataset.take() {
            writer.abandon_if_unused();
        }
    }

    /// Starts the episode of the first seed from `from` that the recording does not hold.
    fn start_episode(&mut self, from: u64) -> Result<()> {
        let mut seed = from;
        if let Some(writer) = &self.dataset {
            while writer.has(seed) {
                seed += 1;
            }
        }
        self.seed = seed;
        let (obs, info) = self.env.reset(seed)?;
        self.obs = obs;
        self.counters = Counters { phase: info.phase.unwrap_or_default(), ..Counters::default() };
        self.script.clear();
        self.recording = self.dataset.as_ref().map(|writer| {
            let physics = self.env.physics();
            Recording {
                data: EpisodeData::new(writer.index().spec.episode_meta(seed)),
                poses: vec![physics.ee_pose()],
                cam_angles: vec![physics.cam_angle()],
                grippers: Vec::new(),
            }
        });
        Ok(())
    }

    /// Executes one command: an env step of its twist (turned from the base frame into the
    /// world's), or its event. Returns how the episode ended if it did (the next one has then
    /// started).
    pub fn tick(&mut self, command: &TeleopCommand) -> Result<Option<EpisodeEnd>> {
        match command.event {
            Some(TeleopEvent::Save) => {
                self.script.push("save".into());
                return self.finish(true, "saved".into()).map(Some);
            }
            Some(TeleopEvent::Discard) => return self.finish(false, "discarded".into()).map(Some),
            None => {}
        }
        let yaw = self.env.physics().base_pose()[2];
        let (s, c) = yaw.sin_cos();
        let rotate = |v: &[f64]| [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
        let (linear, angular) = (rotate(&command.twist[..3]), rotate(&command.twist[3..]));
        let action = Action::EeTwist(EeTwistAction {
            twist: [linear[0], linear[1], linear[2], angular[0], angular[1], angular[2]],
            gripper: command.gripper,
            cam_pan: command.cam_pan,
        });
        let step = self.env.step(&action)?;
        self.script.extend(script_lines(&TeleopCommand { event: None, ..*command }));
        if let Some(recording) = &mut self.recording {
            let rgb = camera_images(&self.obs, &recording.data.meta.cameras)?;
            let joint = Action::JointVelocity(self.env.last_joint_command()).to_flat();
            let placeholder = [0.0; m4d_policy::dataset::EE_GOAL_LEN];
            recording
                .data
                .push(&rgb, &self.obs.proprio(), &placeholder, &joint, &self.counters.phase)
                .map_err(|e| AgentError::Recording(e.to_string()))?;
            let physics = self.env.physics();
            recording.poses.push(physics.ee_pose());
            recording.cam_angles.push(physics.cam_angle());
            recording.grippers.push(command.gripper);
        }
        let counters = &mut self.counters;
        counters.steps = step.info.step;
        counters.collisions += usize::from(step.info.collision);
        if let Some(controller) = &step.info.controller {
            counters.qp_failures += controller.solves.failures;
            counters.icn = controller.icn;
        }
        if let Some(phase) = &step.info.phase {
            counters.phase.clone_from(phase);
        }
        counters.success = step.info.success;
        self.obs = step.obs;
        if step.terminated {
            return self.finish(true, "success".into()).map(Some);
        }
        if step.truncated {
            let reason = step.info.truncation.unwrap_or_else(|| "truncated".into());
            return self.finish(self.spec.keep_failures, reason).map(Some);
        }
        Ok(None)
    }

    /// Ends the episode running, keeps it in the recording if `keep`, and starts the next one.
    fn finish(&mut self, keep: bool, reason: String) -> Result<EpisodeEnd> {
        let mut file = None;
        let (collided, success) = (self.counters.collisions > 0, self.counters.success);
        if let (true, Some(writer), Some(recording)) = (keep, &mut self.dataset, self.recording.take())
            && recording.data.meta.steps > 0
        {
            let mut data = label(recording, self.lookahead);
            data.meta.success = success;
            data.meta.collided = collided;
            let name = episode_file_name(self.seed);
            let scripts = writer.dir().join(SCRIPT_FOLDER);
            std::fs::create_dir_all(&scripts).map_err(AgentError::io(&scripts))?;
            let script = scripts.join(Path::new(&name).with_extension("txt"));
            write_atomic(&script, (self.script.join("\n") + "\n").as_bytes()).map_err(AgentError::Write)?;
            writer.add(&data).map_err(AgentError::Write)?;
            self.kept += 1;
            file = Some(writer.dir().join(name));
        }
        let end = EpisodeEnd { seed: self.seed, steps: self.counters.steps, success, collided, reason, file };
        self.start_episode(self.seed + 1)?;
        Ok(end)
    }

    /// The heads-up line: task, seed, step, phase, success, collisions, ICN, controller
    /// failures, and the episodes kept.
    pub fn hud(&self) -> String {
        let c = &self.counters;
        let recorded = match &self.dataset {
            Some(_) => format!(" | kept {}", self.kept),
            None => String::new(),
        };
        format!(
            "{} seed {} | step {} ({:.1} s) | phase {} | success {} | collisions {} | ICN {:.3} | QP failures {}{recorded}",
            self.spec.task,
            self.seed,
            c.steps,
            c.steps as f64 * self.env.config().env_dt,
            c.phase,
            if c.success { "yes" } else { "no" },
            c.collisions,
            c.icn,
            c.qp_failures,
        )
    }
}

/// The episode's data with its `ee_goal` labels: per step, the TCP pose and camera angle
/// `lookahead` steps later (the last ones near the end) and the step's gripper target.
fn label(recording: Recording, lookahead: usize) -> EpisodeData {
    let Recording { mut data, poses, cam_angles, grippers } = recording;
    let last = poses.len() - 1;
    data.ee_goal.clear();
    for (t, gripper) in grippers.iter().enumerate() {
        let ahead = (t + lookahead).min(last);
        let pose = poses[ahead];
        let goal = [&pose.pos[..], &pose.quat, &[*gripper, cam_angles[ahead]]].concat();
        data.ee_goal.extend(goal.iter().map(|&v| v as f32));
    }
    data
}
