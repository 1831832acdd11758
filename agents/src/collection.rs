//! Demonstration collection: what `m4d collect` (and Python's cluster collection) records,
//! one episode at a time, as the dataset's episode data.

use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::{Action, ActionMode, Env, EnvConfig, ObjectKind, Observation, Placement, TaskId};
use m4d_policy::dataset::{DatasetSpec, EpisodeData};

use crate::agent::Agent;
use crate::episode::{EpisodeOutcome, run_relabelled_episode};
use crate::error::{AgentError, Result};
use crate::expert::ScriptedExpert;
use crate::goal_noise::GoalNoise;
use crate::homer::{CLOUD_CAMERAS, KeyframeClouds, observed_cloud};
use crate::registry;

/// The settings of a collection, as `m4d collect` takes them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollectionSpec {
    /// Task to demonstrate.
    pub task: TaskId,
    /// The demonstrating (labelling) agent.
    pub agent: String,
    /// Controller preset executing `ee_goal` actions.
    pub controller: Preset,
    /// The object.
    pub object: ObjectKind,
    /// The goal placement.
    pub placement: Placement,
    /// Side of the recorded square camera images (px).
    pub size: usize,
    /// Cameras to record.
    pub cameras: Vec<String>,
    /// Standard deviation (m) of the noise injected into the demonstrator's TCP goals.
    pub goal_noise: f64,
    /// The agent that drives the robot while `agent` labels (DAgger), if any.
    pub driver: Option<String>,
    /// Keep failed episodes too.
    pub keep_failures: bool,
    /// Points of the HoMeR point clouds recorded at the keyframes (0: none).
    #[serde(default)]
    pub point_clouds: usize,
}

/// One recorded episode.
pub struct RecordedEpisode {
    /// What was recorded, with its outcome in the metadata.
    pub data: EpisodeData,
    /// What happened.
    pub outcome: EpisodeOutcome,
    /// Whether it belongs in the dataset: a success, or any episode when failures are kept or
    /// another agent drove.
    pub keep: bool,
}

/// The RGB buffers of `cameras` in `obs`, in that order, as a dataset step takes them.
pub(crate) fn camera_images<'a>(obs: &'a Observation, cameras: &[String]) -> Result<Vec<&'a [u8]>> {
    cameras
        .iter()
        .map(|c| obs.image(c).map(|i| i.rgb.as_slice()))
        .collect::<Option<Vec<&[u8]>>>()
        .ok_or_else(|| AgentError::Recording(format!("a camera of {cameras:?} is missing from the observation")))
}

/// Records the episodes of one collection, reusing its env across them.
pub struct Collector {
    spec: CollectionSpec,
    dataset: DatasetSpec,
    env: Env,
    driver: Option<Box<dyn Agent + Send>>,
}

impl CollectionSpec {
    /// Checks the agents' names and the ranges (not the driver's action mode, which needs the
    /// driver).
    fn check(&self) -> Result<()> {
        registry::check(&self.agent, &[self.task])?;
        if self.size == 0 {
            return Err(AgentError::InvalidOption {
                option: "--size",
                value: "0".into(),
                expected: "a positive image size in pixels".into(),
            });
        }
        GoalNoise::new(self.goal_noise, 0)?;
        let missing = CLOUD_CAMERAS.iter().find(|c| !self.cameras.iter().any(|r| r == *c));
        if let (Some(camera), true) = (missing, self.point_clouds > 0) {
            return Err(AgentError::InvalidOption {
                option: "--cameras",
                value: self.cameras.join(","),
                expected: format!("the '{camera}' camera among them: point clouds fuse {CLOUD_CAMERAS:?}"),
            });
        }
        if let Some(name) = &self.driver {
            registry::check(name, &[self.task])?;
            if self.goal_noise > 0.0 {
                return Err(AgentError::InvalidOption {
                    option: "--goal-noise",
                    value: self.goal_noise.to_string(),
                    expected: "0 with --driver: the driver's actions are executed as they are".into(),
                });
            }
        }
        Ok(())
    }

    /// The env the episodes are recorded in.
    fn env_config(&self) -> EnvConfig {
        EnvConfig {
            task: Some(self.task),
            object: self.object,
            placement: self.placement,
            action_mode: ActionMode::EeGoal,
            controller: ControllerConfig::preset(self.controller),
            cameras: self.cameras.clone(),
            image_width: self.size,
            image_height: self.size,
            depth: self.point_clouds > 0,
            ..EnvConfig::default()
        }
    }

    /// What every episode of the dataset shares (checked as [`Collector::new`] checks it, but
    /// without building an env: for the writer of a dataset that others record).
    pub fn dataset_spec(&self) -> Result<DatasetSpec> {
        self.check()?;
        Ok(self.dataset_spec_unchecked())
    }

    fn dataset_spec_unchecked(&self) -> DatasetSpec {
        DatasetSpec {
            task: self.task.name().into(),
            object: self.object.name().into(),
            placement: self.placement.name().into(),
            agent: self.agent.clone(),
            controller: self.controller.name().into(),
            cameras: self.cameras.clone(),
            image_size: [self.size, self.size],
            env_dt: self.env_config().env_dt,
            goal_noise: self.goal_noise,
            driver: self.driver.clone(),
            joint_velocity_relabelled: self.goal_noise > 0.0 || self.driver.is_some(),
            cloud_points: self.point_clouds,
        }
    }
}

impl Collector {
    /// Checks `spec` (names, ranges, the driver's action mode) and builds the env.
    pub fn new(spec: CollectionSpec) -> Result<Self> {
        spec.check()?;
        let driver = match &spec.driver {
            None => None,
            Some(name) => {
                let driver = registry::make(name, spec.task, spec.object)?;
                if driver.action_mode() != ActionMode::EeGoal {
                    return Err(AgentError::InvalidOption {
                        option: "--driver",
                        value: name.clone(),
                        expected: format!(
                            "a driver must send ee_goal actions; it sends '{}' actions",
                            driver.action_mode().name()
                        ),
                    });
                }
                Some(driver)
            }
        };
        let dataset = spec.dataset_spec_unchecked();
        let env = Env::new(spec.env_config())?;
        Ok(Self { spec, dataset, env, driver })
    }

    /// The settings it records with.
    pub fn spec(&self) -> &CollectionSpec {
        &self.spec
    }

    /// What every episode of the dataset shares.
    pub fn dataset_spec(&self) -> &DatasetSpec {
        &self.dataset
    }

    /// Records episode `seed`: the labelling agent's `ee_goal` labels, the joint velocities the
    /// controller commanded for them (looked ahead where another action was executed), the
    /// camera images, proprioception and phases, and with `point_clouds` the point clouds of
    /// the keyframes ([`KeyframeClouds`]).
    pub fn record(&mut self, seed: u64) -> Result<RecordedEpisode> {
        let mut agent = match (&self.driver, self.spec.agent.as_str()) {
            (Some(_), "expert") => Box::new(ScriptedExpert::labeller(self.spec.task, self.spec.object)),
            _ => registry::make(&self.spec.agent, self.spec.task, self.spec.object)?,
        };
        let mut data = EpisodeData::new(self.dataset.episode_meta(seed));
        let cameras = &self.spec.cameras;
        let mut noise = GoalNoise::new(self.spec.goal_noise, seed)?;
        let driver = &mut self.driver;
        if let Some(driver) = driver.as_mut() {
            driver.reset(seed);
        }
        let cloud_points = self.spec.point_clouds;
        // a step's cloud is made before the step, with the cameras where the observation was
        // rendered; the hook keeps those of the keyframes
        let latest_cloud = std::cell::Cell::new(None);
        // where another action than the label is executed, the label's own joint command,
        // looked ahead from the state before the step
        let labelled_command = std::cell::Cell::new(None);
        let mut keyframes = KeyframeClouds::default();
        let outcome = run_relabelled_episode(
            &mut self.env,
            agent.as_mut(),
            seed,
            |label, obs, env| -> Result<_> {
                if cloud_points > 0 {
                    latest_cloud.set(Some(observed_cloud(obs, env.physics(), cloud_points)?));
                }
                let executed = match driver.as_mut() {
                    Some(driver) => driver.act(obs, env.physics())?,
                    None => noise.perturb(label),
                };
                if let (true, Action::EeGoal(goal)) = (executed != *label, label) {
                    labelled_command.set(Some(env.joint_command_towards(goal)?));
                }
                Ok(executed)
            },
            |t| -> Result<()> {
                let command = labelled_command.take().unwrap_or_else(|| t.env.last_joint_command());
                let joint = Action::JointVelocity(command).to_flat();
                let rgb = camera_images(t.obs, cameras)?;
                data.push(&rgb, &t.obs.proprio(), &t.action.to_flat(), &joint, t.phase)
                    .map_err(|e| AgentError::Recording(e.to_string()))?;
                match latest_cloud.take() {
                    Some(cloud) => keyframes.record(&mut data, t.phase, cloud),
                    None => Ok(()),
                }
            },
        )?;
        keyframes.finish(&mut data)?;
        data.meta.success = outcome.success;
        data.meta.collided = outcome.collided;
        let keep = outcome.success || self.spec.keep_failures || self.driver.is_some();
        Ok(RecordedEpisode { data, outcome, keep })
    }
}
