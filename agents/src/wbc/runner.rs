//! Runs one benchmark episode with one controller preset and measures it.

use m4d_controllers::controller::ControllerStats;
use m4d_controllers::{ControllerConfig, Preset};

use crate::error::Result;
use m4d_env::action::{Action, ActionMode};
use m4d_env::config::EnvConfig;
use m4d_env::env::Env;
use m4d_env::objects::ObjectKind;
use m4d_env::physics::Physics;
use m4d_env::render::CameraImage;
use m4d_env::task::{object_in_region, object_position, object_released};

use super::metrics::{EpisodeMetrics, MotionAnalysis, Phase};
use super::script::{Stage, WbcScript};

/// Settings of a benchmark run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WbcOptions {
    /// The object moved. Default banana.
    pub object: ObjectKind,
    /// A phase that lasts longer than this fails the episode (s). Default 90.
    pub phase_timeout: f64,
    /// Keep one trajectory sample every this many control ticks. Default 10.
    pub trajectory_stride: usize,
    /// Render the cameras every this many control ticks (None: no rendering). Default None.
    pub frame_every: Option<usize>,
    /// Image size of those frames (px). Default 128.
    pub frame_size: usize,
}

impl Default for WbcOptions {
    fn default() -> Self {
        Self {
            object: ObjectKind::Banana,
            phase_timeout: 90.0,
            trajectory_stride: 10,
            frame_every: None,
            frame_size: 128,
        }
    }
}

/// One sample of the top-down trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrajectorySample {
    /// Simulation time (s).
    pub time: f64,
    /// TCP position in the world (m).
    pub ee: [f64; 3],
    /// Base pose (x, y, yaw).
    pub base: [f64; 3],
    /// The phase at that time.
    pub phase: Phase,
}

/// A finished benchmark episode.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WbcEpisode {
    /// Controller preset.
    pub preset: Preset,
    /// Episode seed.
    pub seed: u64,
    /// What was measured.
    pub metrics: EpisodeMetrics,
    /// Top-down trajectory samples.
    pub trajectory: Vec<TrajectorySample>,
    /// Camera frames, when `frame_every` asked for them.
    #[serde(skip)]
    pub frames: Vec<Vec<CameraImage>>,
}

/// Why the object does not rest inside the container, released; `None` when it does.
fn placement_failure(physics: &Physics, object: ObjectKind) -> Result<Option<String>> {
    if !object_in_region(physics, object, "container_inside")? {
        let site = physics.scene().site("container_inside")?;
        let (pos, centre) = (object_position(physics, object), physics.data().site_xpos()[site]);
        return Ok(Some(format!("the object is at {pos:.3?}, outside the container at {centre:.3?}")));
    }
    if !object_released(physics, object) {
        return Ok(Some("the object is in the container but still held".into()));
    }
    Ok(None)
}

/// Runs the benchmark episode `seed` with controller `preset`.
pub fn run_episode(preset: Preset, seed: u64, options: &WbcOptions) -> Result<WbcEpisode> {
    run_with_controller(preset, ControllerConfig::preset(preset), seed, options)
}

/// Runs the benchmark episode `seed` with a controller configuration of your own, reported
/// under `preset`'s name.
pub fn run_with_controller(
    preset: Preset,
    controller: ControllerConfig,
    seed: u64,
    options: &WbcOptions,
) -> Result<WbcEpisode> {
    let config = EnvConfig {
        action_mode: ActionMode::EeGoal,
        controller,
        object: options.object,
        env_dt: 0.01,
        control_dt: 0.01,
        render: options.frame_every.is_some(),
        observe_images: false,
        image_width: options.frame_size,
        image_height: options.frame_size,
        max_episode_steps: (4.0 * options.phase_timeout / 0.01) as usize + 1,
        ..EnvConfig::default()
    };
    let dt = config.control_dt;
    let mut env = Env::new(config)?;
    env.reset(seed)?;
    let servo = &env.controller().config().servo;
    let mut script = WbcScript::new(env.physics(), options.object, (servo.arrival_position, servo.arrival_angle))?;

    let mut phase_times = [0.0; 4];
    let mut positions = Vec::new();
    let mut phases = Vec::new();
    let mut trajectory = Vec::new();
    let (mut icn_sum, mut icn_min) = (0.0, f64::INFINITY);
    let mut solves = ControllerStats::default();
    let mut collided = false;
    let mut failure = None;
    let mut frames = Vec::new();
    loop {
        if options.frame_every.is_some_and(|every| solves.ticks % every.max(1) == 0) {
            frames.push(env.render()?);
        }
        let goal = script.act(env.physics());
        if script.stage() == Stage::Done {
            break;
        }
        let phase = script.stage().phase();
        if script.stage_elapsed(env.physics().time()) > options.phase_timeout {
            failure = Some(format!(
                "{} did not finish within {} s (stage {:?})",
                phase.label(),
                options.phase_timeout,
                script.stage()
            ));
            break;
        }
        let step = env.step(&Action::EeGoal(goal))?;
        phase_times[phase.index()] += dt;
        let ee = env.physics().ee_pose().pos;
        positions.push(ee);
        phases.push(phase);
        if solves.ticks % options.trajectory_stride.max(1) == 0 {
            trajectory.push(TrajectorySample { time: step.info.time, ee, base: env.physics().base_pose(), phase });
        }
        if let Some(c) = &step.info.controller {
            icn_sum += c.icn;
            icn_min = icn_min.min(c.icn);
            solves.merge(&c.solves);
        }
        collided |= step.info.collision;
        if let Some(reason) = step.info.truncation {
            failure = Some(reason);
            break;
        }
    }
    if failure.is_none() {
        failure = placement_failure(env.physics(), options.object)?;
    }
    let success = failure.is_none();
    let metrics = EpisodeMetrics {
        success,
        failure,
        phase_times,
        total_time: phase_times.iter().sum(),
        motion: MotionAnalysis::of(&positions, &phases, dt),
        icn_mean: icn_sum / solves.ticks.max(1) as f64,
        icn_min: if solves.ticks > 0 { icn_min } else { 0.0 },
        solve_us_mean: solves.solve_us_mean(),
        solve_us_max: solves.solve_us_max(),
        qp_failures: solves.failures,
        acceleration_relaxed: solves.acceleration_relaxed(),
        ticks: solves.ticks,
        collided,
    };
    Ok(WbcEpisode { preset, seed, metrics, trajectory, frames })
}
