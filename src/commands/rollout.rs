//! `m4d rollout`: one episode, recorded as `episode.json` (per-step states and observation
//! digests, and the outcome), `trajectory.png` (top-down TCP and base paths over the scene),
//! with `--render` PNG frames and a contact sheet, and with `--video` an MP4 of the episode.
//! The agent is a simple one (zero, random) or, in a task, any agent of `m4d eval` (expert,
//! planner, a trained policy), whose action mode and camera images the env then takes.

use std::path::PathBuf;

use anyhow::{Result, bail};
use m4d_agents::sweep::view_width;
use m4d_agents::{Agent, RandomAgent, ZeroAgent, registry, run_episode};
use m4d_env::{Env, EnvConfig, Observation, THIRD_PERSON_CAMERA};
use serde::Serialize;

use super::SceneArgs;
use crate::video::Mp4Writer;
use crate::{output, plots};

/// Simple agents `m4d rollout` runs in any scene.
const SIMPLE_AGENTS: [&str; 2] = ["zero", "random"];

/// Steps of a rollout in a bare scene unless `--steps` says otherwise.
const BARE_SCENE_STEPS: usize = 50;

/// Arguments of `m4d rollout`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Agent: zero or random; with --task also expert, planner, a trained policy name or a
    /// checkpoint folder.
    #[arg(long, default_value = "random")]
    pub agent: String,
    /// Episode seed (reset randomisation and the random agent).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maximum number of env steps (10 Hz); default 50 in a bare scene, the whole episode in a
    /// task.
    #[arg(long)]
    pub steps: Option<usize>,
    /// Render the cameras and write PNG frames and a contact sheet.
    #[arg(long)]
    pub render: bool,
    /// With --render, keep the frames of every this many steps.
    #[arg(long, default_value_t = 1)]
    pub frames_every: usize,
    /// Write video.mp4: the scene's third-person view (with --render, the robot cameras beside
    /// it), the step, phase and outcome on the frames, every step at the env's rate.
    #[arg(long)]
    pub video: bool,
    /// Height of the third-person view in the video (px; 4:3, at most the scene's 960).
    #[arg(long, default_value_t = crate::video::DEFAULT_VIEW_HEIGHT)]
    pub video_size: usize,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// The state recorded at each step.
#[derive(Serialize)]
struct StepRecord {
    step: usize,
    time: f64,
    action: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    truncation: Option<String>,
    collision: bool,
    collision_pairs: Vec<m4d_env::ContactPair>,
    action_clipped: Vec<&'static str>,
    #[serde(flatten)]
    state: StateRecord,
}

#[derive(Serialize)]
struct StateRecord {
    base_pose: [f64; 3],
    ee_pose: [f64; 7],
    arm_qpos: [f64; 7],
    gripper: f64,
    cam_angle: f64,
    obs_digest: String,
}

impl StateRecord {
    fn of(obs: &Observation) -> Self {
        Self {
            base_pose: obs.base_pose,
            ee_pose: obs.ee_pose.to_array(),
            arm_qpos: obs.arm_qpos,
            gripper: obs.gripper,
            cam_angle: obs.cam_angle,
            obs_digest: obs.digest(),
        }
    }
}

#[derive(Serialize)]
struct EpisodeRecord {
    scene: String,
    agent: String,
    seed: u64,
    config: EnvConfig,
    initial: StateRecord,
    steps: Vec<StepRecord>,
    collided: bool,
    success: bool,
    final_phase: Option<String>,
}

/// The agent and the env config it acts in: a task agent sets the action mode, and a policy
/// the rendering at its image size.
fn agent_and_config(name: &str, config: EnvConfig) -> Result<(Box<dyn Agent>, EnvConfig)> {
    Ok(match (name, config.task) {
        ("zero", _) => (Box::new(ZeroAgent::new(config.action_mode)), config),
        ("random", _) => (Box::new(RandomAgent::new(config.action_mode, 0.5)?), config),
        (other, Some(task)) => {
            let agent = registry::make(other, task, config.object)?;
            let config = registry::config_for(config, registry::EnvNeeds::of(agent.as_ref()));
            (agent, config)
        }
        (other, None) => bail!(
            "unknown agent '{other}' without --task; valid: {} (task agents need --task)",
            SIMPLE_AGENTS.join(", ")
        ),
    })
}

/// Runs `m4d rollout`.
pub fn run(args: Args) -> Result<()> {
    if args.frames_every == 0 {
        bail!("--frames-every must be at least 1");
    }
    if args.steps == Some(0) {
        bail!("--steps 0: expected at least one step");
    }
    if args.video && !m4d_agents::sweep::VIDEO_HEIGHTS.contains(&args.video_size) {
        bail!("--video-size {}: {}", args.video_size, m4d_agents::sweep::video_heights_expected());
    }
    let requested = EnvConfig { render: args.render, ..args.scene.config() };
    let (mut agent, mut config) = agent_and_config(&args.agent, requested)?;
    if let Some(steps) = args.steps.or(config.task.is_none().then_some(BARE_SCENE_STEPS)) {
        config.max_episode_steps = steps;
    }
    let mut env = Env::new(config.clone())?;
    output::ensure_dir(&args.out)?;
    let frames_dir = args.out.join("frames");
    if args.render {
        output::ensure_dir(&frames_dir)?;
    }

    let mut sheet_frames = Vec::new();
    let mut save_frames = |obs: &Observation, step: usize| -> Result<()> {
        let images = obs.images.iter().map(output::to_rgb_image).collect::<Result<Vec<_>>>()?;
        for (image, camera) in images.iter().zip(&obs.images) {
            output::write_png(&frames_dir.join(format!("{step:04}_{}.png", camera.camera)), image)?;
        }
        sheet_frames.push(images);
        Ok(())
    };
    let place = config.task.map_or(config.scene.name(), |t| t.name());
    let video_path = args.out.join("video.mp4");
    let title = format!("{place} | {} | seed {}", args.agent, args.seed);
    let (mut video, mut collided) = (None, false);
    let mut film = |env: &mut Env, step: &m4d_env::Step, collided: bool| -> Result<()> {
        let height = args.video_size;
        let view = env.render_view(THIRD_PERSON_CAMERA, view_width(height), height)?;
        let mut caption =
            vec![title.clone(), format!("step {} | {}", step.info.step, step.info.phase.as_deref().unwrap_or("-"))];
        if step.terminated || step.truncated {
            caption.push(crate::video::outcome_line(step.info.success, collided));
        }
        let frame =
            crate::video::compose(&crate::video::Moment { view: Some(&view), cameras: &step.obs.images, caption })?;
        let writer = match &mut video {
            Some(writer) => writer,
            None => {
                video.insert(Mp4Writer::create(&video_path, frame.width(), frame.height(), 1.0 / env.config().env_dt)?)
            }
        };
        writer.push(&frame)
    };
    let mut floor_plan = None;
    let mut initial = None;
    let mut steps = Vec::with_capacity(config.episode_steps().min(10_000));
    let mut trajectory = Vec::new();
    let outcome = run_episode(&mut env, agent.as_mut(), args.seed, |t| -> Result<()> {
        if initial.is_none() {
            let goal = t.env.config().task.and_then(|task| task.goal_site());
            floor_plan = Some(m4d_agents::FloorPlan::of(t.env.physics(), t.env.config().object, goal));
            initial = Some(StateRecord::of(t.obs));
            trajectory.push(plots::PathSample::of(t.obs, None));
            if args.render {
                save_frames(t.obs, 0)?;
            }
        }
        let step = t.step;
        trajectory.push(plots::PathSample::of(&step.obs, step.info.phase.clone()));
        let ended = step.terminated || step.truncated;
        if args.render && (step.info.step % args.frames_every == 0 || ended) {
            save_frames(&step.obs, step.info.step)?;
        }
        collided |= step.info.collision;
        if args.video {
            film(t.env, step, collided)?;
        }
        steps.push(StepRecord {
            step: step.info.step,
            time: step.info.time,
            action: t.action.to_flat(),
            reward: step.reward,
            terminated: step.terminated,
            truncated: step.truncated,
            truncation: step.info.truncation.clone(),
            collision: step.info.collision,
            collision_pairs: step.info.collision_pairs.clone(),
            action_clipped: step.info.action_clipped.clone(),
            state: StateRecord::of(&step.obs),
        });
        Ok(())
    })?;
    if let Some(writer) = video {
        writer.finish()?;
        println!("{}", video_path.display());
    }
    let floor_plan = floor_plan.unwrap_or_default();
    let plot = plots::paths(&format!("{} in {place}, seed {}", args.agent, args.seed), &trajectory, &floor_plan)?;
    output::write_png(&args.out.join("trajectory.png"), &plot)?;

    let record = EpisodeRecord {
        scene: config.scene.name().into(),
        agent: args.agent.clone(),
        seed: args.seed,
        config,
        initial: initial.expect("an episode takes at least one step"),
        steps,
        collided: outcome.collided,
        success: outcome.success,
        final_phase: outcome.final_phase,
    };
    let episode_path = args.out.join("episode.json");
    output::write_json(&episode_path, &record)?;
    println!(
        "{} ({} steps, success: {}, collided: {}, final phase: {})",
        episode_path.display(),
        record.steps.len(),
        record.success,
        record.collided,
        record.final_phase.as_deref().unwrap_or("-")
    );
    println!("{}", args.out.join("trajectory.png").display());
    if let Some(sheet) = output::contact_sheet(&sheet_frames, 8) {
        let path = args.out.join("contact_sheet.png");
        output::write_png(&path, &sheet)?;
        println!("{}", path.display());
    }
    Ok(())
}
