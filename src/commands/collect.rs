//! `m4d collect`: record demonstrations of a task, one safetensors file per episode plus a
//! dataset index, resumable.

use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use m4d_controllers::ControllerConfig;
use m4d_env::episode::run_perturbed_episode;
use m4d_env::goal_noise::GoalNoise;
use m4d_env::{ActionMode, Env, EnvConfig, TaskId};
use m4d_policy::dataset::{DatasetSpec, DatasetWriter, EpisodeData};

use crate::agents;

/// Arguments of `m4d collect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Task to demonstrate.
    #[arg(long)]
    pub task: String,
    /// Number of episodes (seeds `--seed` .. `--seed + episodes`).
    #[arg(long)]
    pub episodes: u64,
    /// First episode seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The demonstrating agent.
    #[arg(long, default_value = "expert")]
    pub agent: String,
    #[command(flatten)]
    pub variant: super::EpisodeVariant,
    /// Image size of the recorded camera images (square, px).
    #[arg(long, default_value_t = 96)]
    pub size: usize,
    /// Cameras to record, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "wrist,front,rear")]
    pub cameras: Vec<String>,
    /// Standard deviation (m) of a slowly varying offset added to the demonstrator's TCP goal
    /// before it is executed, while the recorded `ee_goal` label stays the demonstrator's own
    /// (noise injection, as in DART): the demonstrations then show it recovering from
    /// deviations. 0 records clean demonstrations.
    #[arg(long, default_value_t = 0.0)]
    pub goal_noise: f64,
    /// Keep failed episodes too (by default only successful ones are written).
    #[arg(long)]
    pub keep_failures: bool,
    /// Output folder (empty or new, or an earlier collection with --resume).
    #[arg(long)]
    pub out: PathBuf,
    /// Carry on the collection in --out: finished episodes are kept and not redone.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `m4d collect`.
pub fn run(args: Args) -> Result<()> {
    let task = TaskId::parse(&args.task)?;
    let (preset, object, placement) = args.variant.parse()?;
    agents::check(&args.agent, &[task])?;
    if args.episodes == 0 {
        anyhow::bail!("--episodes must be at least 1");
    }
    GoalNoise::new(args.goal_noise, 0).context("--goal-noise")?;
    let config = EnvConfig {
        task: Some(task),
        object,
        placement,
        action_mode: ActionMode::EeGoal,
        controller: ControllerConfig::preset(preset),
        cameras: args.cameras.clone(),
        image_width: args.size,
        image_height: args.size,
        ..EnvConfig::default()
    };
    let spec = DatasetSpec {
        task: task.name().into(),
        object: object.name().into(),
        placement: placement.name().into(),
        agent: args.agent.clone(),
        controller: preset.name().into(),
        cameras: args.cameras.clone(),
        image_size: [args.size, args.size],
        env_dt: config.env_dt,
        goal_noise: args.goal_noise,
    };
    let mut env = Env::new(config).context("cannot build the collection env")?;
    let mut writer = DatasetWriter::open(&args.out, spec, args.resume)?;
    let seeds: Vec<u64> = (args.seed..args.seed + args.episodes).filter(|s| !writer.has(*s)).collect();
    let done = args.episodes - seeds.len() as u64;
    let bar = ProgressBar::new(args.episodes).with_position(done);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} eta {eta} {msg}")?);
    let (mut written, mut failed) = (0, 0);
    for seed in seeds {
        let mut agent = agents::make(&args.agent, task, object)?;
        let mut data = EpisodeData::new(writer.index().spec.episode_meta(seed));
        let cameras = &args.cameras;
        let mut noise = GoalNoise::new(args.goal_noise, seed)?;
        let outcome = run_perturbed_episode(
            &mut env,
            agent.as_mut(),
            seed,
            |a| noise.perturb(a),
            |t| {
                let joint = m4d_env::Action::JointVelocity(t.env.last_joint_command()).to_flat();
                let rgb = cameras
                    .iter()
                    .map(|c| t.obs.image(c).map(|i| i.rgb.as_slice()))
                    .collect::<Option<Vec<&[u8]>>>()
                    .ok_or_else(|| {
                        m4d_env::EnvError::InvalidState("a camera image is missing from the observation".into())
                    })?;
                data.push(&rgb, &t.obs.proprio(), &t.action.to_flat(), &joint, t.phase)
                    .map_err(|e| m4d_env::EnvError::InvalidState(e.to_string()))
            },
        )
        .with_context(|| format!("episode seed {seed}"))?;
        data.meta.success = outcome.success;
        data.meta.collided = outcome.collided;
        if outcome.success || args.keep_failures {
            writer.add(&data)?;
            written += 1;
        } else {
            failed += 1;
        }
        bar.set_message(format!("seed {seed}: {}", if outcome.success { "success" } else { "failure" }));
        bar.inc(1);
    }
    bar.finish();
    let index = writer.index();
    println!(
        "{}: {} episodes in the dataset ({written} written now, {failed} failed and skipped, {done} kept from before)",
        args.out.display(),
        index.episodes.len()
    );
    Ok(())
}
