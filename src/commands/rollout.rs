//! `m4d rollout`: one episode with a simple agent, recorded as `episode.json` (per-step states
//! and observation digests) and, with `--render`, PNG frames and a contact sheet.

use std::path::PathBuf;

use anyhow::{Result, bail};
use m4d_env::{Agent, Env, EnvConfig, Observation, RandomAgent, ZeroAgent};
use serde::Serialize;

use super::SceneArgs;
use crate::output;

/// Agents `m4d rollout` can run.
const AGENTS: [&str; 2] = ["zero", "random"];

/// Arguments of `m4d rollout`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Agent: zero or random.
    #[arg(long, default_value = "random")]
    pub agent: String,
    /// Episode seed (reset randomisation and the random agent).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of env steps (10 Hz).
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Render the cameras and write PNG frames and a contact sheet.
    #[arg(long)]
    pub render: bool,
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
}

fn make_agent(name: &str, config: &EnvConfig) -> Result<Box<dyn Agent>> {
    Ok(match name {
        "zero" => Box::new(ZeroAgent::new(config.action_mode)),
        "random" => Box::new(RandomAgent::new(config.action_mode, 0.5)?),
        other => bail!("unknown agent '{other}'; valid: {}", AGENTS.join(", ")),
    })
}

/// Runs `m4d rollout`.
pub fn run(args: Args) -> Result<()> {
    let config = EnvConfig { render: args.render, ..args.scene.config()? };
    let mut agent = make_agent(&args.agent, &config)?;
    let mut env = Env::new(config.clone())?;
    output::ensure_dir(&args.out)?;
    let frames_dir = args.out.join("frames");
    if args.render {
        output::ensure_dir(&frames_dir)?;
    }

    let (mut obs, _) = env.reset(args.seed)?;
    agent.reset(args.seed);
    let initial = StateRecord::of(&obs);
    let mut sheet_frames = Vec::new();
    let mut save_frames = |obs: &Observation, step: usize| -> Result<()> {
        let images = obs.images.iter().map(output::to_rgb_image).collect::<Result<Vec<_>>>()?;
        for (image, camera) in images.iter().zip(&obs.images) {
            output::write_png(&frames_dir.join(format!("{step:04}_{}.png", camera.camera)), image)?;
        }
        sheet_frames.push(images);
        Ok(())
    };
    if args.render {
        save_frames(&obs, 0)?;
    }

    let mut steps = Vec::with_capacity(args.steps);
    let mut collided = false;
    for _ in 0..args.steps {
        let action = agent.act(&obs, env.physics())?;
        let step = env.step(&action)?;
        collided = step.info.collided;
        if args.render {
            save_frames(&step.obs, step.info.step)?;
        }
        let ended = step.terminated || step.truncated;
        steps.push(StepRecord {
            step: step.info.step,
            time: step.info.time,
            action: action.to_flat(),
            reward: step.reward,
            terminated: step.terminated,
            truncated: step.truncated,
            truncation: step.info.truncation.clone(),
            collision: step.info.collision,
            collision_pairs: step.info.collision_pairs.clone(),
            action_clipped: step.info.action_clipped.clone(),
            state: StateRecord::of(&step.obs),
        });
        obs = step.obs;
        if ended {
            break;
        }
    }

    let record = EpisodeRecord {
        scene: config.scene.name().into(),
        agent: args.agent.clone(),
        seed: args.seed,
        config,
        initial,
        steps,
        collided,
    };
    let episode_path = args.out.join("episode.json");
    output::write_json(&episode_path, &record)?;
    println!("{} ({} steps, collided: {})", episode_path.display(), record.steps.len(), record.collided);
    if let Some(sheet) = output::contact_sheet(&sheet_frames, 8) {
        let path = args.out.join("contact_sheet.png");
        output::write_png(&path, &sheet)?;
        println!("{}", path.display());
    }
    Ok(())
}
