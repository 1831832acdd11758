//! `m4d collect`: record demonstrations of a task, one safetensors file per episode plus a
//! dataset index, resumable.

use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use m4d_agents::ScriptedExpert;
use m4d_agents::goal_noise::GoalNoise;
use m4d_agents::run_relabelled_episode;
use m4d_controllers::ControllerConfig;
use m4d_env::{ActionMode, Env, EnvConfig, TaskId};
use m4d_policy::dataset::{DatasetSpec, DatasetWriter, EpisodeData};

use m4d_agents::registry as agents;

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
    /// The agent that drives the robot, while `--agent` labels every state it visits (DAgger:
    /// the states a trained policy strays into, with the expert's goals there). Every episode
    /// is written, whether the driver succeeds or not. It must send `ee_goal` actions. The
    /// expert as labeller waits for the driver to finish each step (no step timeouts), plans
    /// the base's path anew when the driver strays from it, and keeps its goals within 0.85 m
    /// of the TCP.
    #[arg(long)]
    pub driver: Option<String>,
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
    if let Some(driver) = &args.driver {
        agents::check(driver, &[task])?;
        if args.goal_noise > 0.0 {
            anyhow::bail!("--goal-noise and --driver are exclusive: the driver's actions are executed as they are");
        }
    }
    if args.episodes == 0 {
        anyhow::bail!("--episodes must be at least 1");
    }
    let last_seed = args.seed.checked_add(args.episodes - 1).with_context(|| {
        format!(
            "--seed {} with --episodes {}: episode seeds would pass {}; expected --seed + --episodes - 1 <= {}",
            args.seed,
            args.episodes,
            u64::MAX,
            u64::MAX
        )
    })?;
    GoalNoise::new(args.goal_noise, 0)?;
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
        driver: args.driver.clone(),
    };
    let mut driver = args.driver.as_deref().map(|name| agents::make(name, task, object)).transpose()?;
    if let Some(driver) = driver.as_ref().filter(|d| d.action_mode() != ActionMode::EeGoal) {
        anyhow::bail!(
            "--driver '{}' sends '{}' actions; a driver must send ee_goal actions",
            driver.name(),
            driver.action_mode().name()
        );
    }
    let mut env = Env::new(config).context("cannot build the collection env")?;
    let mut writer = DatasetWriter::open(&args.out, spec, args.resume)?;
    let seeds: Vec<u64> = (args.seed..=last_seed).filter(|s| !writer.has(*s)).collect();
    let done = args.episodes - seeds.len() as u64;
    let bar = ProgressBar::new(args.episodes).with_position(done);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} eta {eta} {msg}")?);
    let (mut written, mut failed) = (0, 0);
    for seed in seeds {
        let mut agent = match (&args.driver, args.agent.as_str()) {
            (Some(_), "expert") => Box::new(ScriptedExpert::labeller(task, object)),
            _ => agents::make(&args.agent, task, object)?,
        };
        let mut data = EpisodeData::new(writer.index().spec.episode_meta(seed));
        let cameras = &args.cameras;
        let mut noise = GoalNoise::new(args.goal_noise, seed)?;
        if let Some(driver) = &mut driver {
            driver.reset(seed);
        }
        let outcome = run_relabelled_episode(
            &mut env,
            agent.as_mut(),
            seed,
            |label, obs, physics| -> Result<_> {
                Ok(match &mut driver {
                    Some(driver) => driver.act(obs, physics)?,
                    None => noise.perturb(label),
                })
            },
            |t| -> Result<()> {
                let joint = m4d_env::Action::JointVelocity(t.env.last_joint_command()).to_flat();
                let rgb = cameras
                    .iter()
                    .map(|c| t.obs.image(c).map(|i| i.rgb.as_slice()))
                    .collect::<Option<Vec<&[u8]>>>()
                    .with_context(|| format!("a camera of {cameras:?} is missing from the observation"))?;
                Ok(data.push(&rgb, &t.obs.proprio(), &t.action.to_flat(), &joint, t.phase)?)
            },
        )
        .with_context(|| format!("episode seed {seed}"))?;
        data.meta.success = outcome.success;
        data.meta.collided = outcome.collided;
        if outcome.success || args.keep_failures || args.driver.is_some() {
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
