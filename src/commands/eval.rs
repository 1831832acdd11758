//! `m4d eval`: success and collision sweeps over tasks x agents x seeds, resumable, with
//! `results.json`, `table.md` (Table III's layout), a bar plot and optional videos.

use std::path::PathBuf;

use anyhow::Result;
use m4d_env::TaskId;

use crate::sweep_progress::SweepProgress;
use m4d_agents::registry as agents;
use m4d_agents::sweep::{Sweep, SweepSpec};

/// Arguments of `m4d eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Tasks, comma separated (default: the five tasks of Table III).
    #[arg(long, value_delimiter = ',', value_parser = super::choices::tasks())]
    pub tasks: Vec<TaskId>,
    /// Agents, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "expert")]
    pub agents: Vec<String>,
    /// Trials per task and agent.
    #[arg(long, default_value_t = 50)]
    pub trials: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Envs each worker steps in lockstep, the trained policies' action chunks sampled in one
    /// batch (the records are those of one env at a time, bit for bit).
    #[arg(long, default_value_t = m4d_agents::sweep::DEFAULT_ENVS_PER_JOB)]
    pub envs_per_job: usize,
    #[command(flatten)]
    pub variant: super::EpisodeVariant,
    /// Seed of trial 0 (trial k uses seed + k); away from the collection seeds by default.
    #[arg(long, default_value_t = 100_000)]
    pub seed: u64,
    /// Render the cameras every step (image-based agents need it).
    #[arg(long)]
    pub render: bool,
    /// Image size (px).
    #[arg(long, default_value_t = 96)]
    pub size: usize,
    /// Write an MP4 (the scene's third-person view beside the robot cameras, phase and outcome
    /// on the frames) and an animated GIF (the robot cameras) of every episode under videos/.
    #[arg(long)]
    pub video: bool,
    /// Height of the third-person view in the videos (px; 4:3, at most the scene's 960).
    #[arg(long, default_value_t = crate::video::DEFAULT_VIEW_HEIGHT)]
    pub video_size: usize,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Carry on the sweep in --out without redoing finished episodes.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `m4d eval`.
pub fn run(args: Args) -> Result<()> {
    let tasks = if args.tasks.is_empty() { TaskId::table_iii().collect() } else { args.tasks.clone() };
    for agent in &args.agents {
        agents::check(agent, &tasks)?;
    }
    let agent_names: Vec<&str> = args.agents.iter().map(String::as_str).collect();
    let sweep = Sweep {
        spec: SweepSpec {
            controller: args.variant.controller,
            object: args.variant.object,
            placement: args.variant.placement,
            seed_base: args.seed,
            render: args.render,
            image_size: args.size,
        },
        tasks: tasks.clone(),
        agents: args.agents.clone(),
        trials: args.trials,
        jobs: args.jobs,
        envs_per_job: args.envs_per_job,
        video: args.video,
        video_height: args.video_size,
    };
    sweep.validate()?;
    let progress = SweepProgress::new(&args.out, args.video)?;
    let started = std::time::Instant::now();
    let records = sweep.run(&args.out, args.resume, &progress)?;
    progress.finish();
    let wall = started.elapsed().as_secs_f64();
    let table = m4d_report::write_sweep_report(&args.out, &records, &tasks, &agent_names)?;
    println!("{table}");
    let episode_seconds: f64 = records.iter().map(|r| r.wall_s).sum();
    println!(
        "{} episodes in {}; this run {:.1} s wall on {} jobs; {:.1} episode-seconds of work ({:.1} episodes/min per job)",
        records.len(),
        args.out.display(),
        wall,
        args.jobs,
        episode_seconds,
        60.0 * records.len() as f64 / episode_seconds.max(1e-9)
    );
    Ok(())
}
