//! `m4d collect`: record demonstrations of a task, one safetensors file per episode plus a
//! dataset index, resumable.

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use m4d_agents::{CollectionSpec, Collector, RecordedEpisode};
use m4d_env::TaskId;
use m4d_policy::dataset::DatasetWriter;

/// Arguments of `m4d collect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Task to demonstrate.
    #[arg(long, value_parser = super::choices::tasks())]
    pub task: TaskId,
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
    /// Record HoMeR's point clouds of this many points (1024 is HoMeR's; 0: none): the front
    /// and rear cameras' depth fused around the robot, at the first and last step of every
    /// phase and every 5th step, for `m4d train-keypose`. Needs the front and rear cameras.
    #[arg(long, default_value_t = 0)]
    pub point_clouds: usize,
    /// Output folder (empty or new, or an earlier collection with --resume).
    #[arg(long)]
    pub out: PathBuf,
    /// Carry on the collection in --out: finished episodes are kept and not redone.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads, each recording episodes in an env of its own (default: one per core).
    /// The episode files and the index are the same whatever the number: an episode depends
    /// only on its seed, and one writer adds them.
    #[arg(long)]
    pub jobs: Option<NonZeroUsize>,
}

impl Args {
    /// The collection's settings.
    pub fn spec(&self) -> CollectionSpec {
        CollectionSpec {
            task: self.task,
            agent: self.agent.clone(),
            controller: self.variant.controller,
            object: self.variant.object,
            placement: self.variant.placement,
            size: self.size,
            cameras: self.cameras.clone(),
            goal_noise: self.goal_noise,
            driver: self.driver.clone(),
            keep_failures: self.keep_failures,
            point_clouds: self.point_clouds,
        }
    }
}

/// Runs `m4d collect`.
pub fn run(args: Args) -> Result<()> {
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
    let spec = args.spec();
    // the first worker's collector is built here, so that a bad option fails before --out is made
    let first = Collector::new(spec.clone()).context("cannot set up the collection")?;
    let mut writer = DatasetWriter::open(&args.out, first.dataset_spec().clone(), args.resume)?;
    let seeds: Vec<u64> = (args.seed..=last_seed).filter(|s| !writer.has(*s)).collect();
    let done = args.episodes - seeds.len() as u64;
    let bar = ProgressBar::new(args.episodes).with_position(done);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} eta {eta} {msg}")?);
    let jobs = args.jobs.map_or_else(default_jobs, NonZeroUsize::get).min(seeds.len().max(1));
    let (mut written, mut failed) = (0, 0);
    record_in_parallel(first, &seeds, jobs, |seed, episode| {
        if episode.keep {
            writer.add(&episode.data)?;
            written += 1;
        } else {
            failed += 1;
        }
        bar.set_message(format!("seed {seed}: {}", if episode.outcome.success { "success" } else { "failure" }));
        bar.inc(1);
        Ok(())
    })?;
    bar.finish();
    let index = writer.index();
    println!(
        "{}: {} episodes in the dataset ({written} written now, {failed} failed and skipped, {done} kept from before)",
        args.out.display(),
        index.episodes.len()
    );
    Ok(())
}

/// One worker per core, as far as the process may use them.
fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, NonZeroUsize::get)
}

/// Records `seeds` with `jobs` collectors, each with an env of its own: `first` on the calling
/// thread and one built from its spec on each of `jobs - 1` worker threads (an env's GL
/// context stays on the thread that made it). Every episode is handed to `keep` on the calling
/// thread as it finishes. The first error, from a worker or from `keep`, stops every collector
/// from starting new episodes and is returned.
fn record_in_parallel(
    mut first: Collector,
    seeds: &[u64],
    jobs: usize,
    mut keep: impl FnMut(u64, RecordedEpisode) -> Result<()>,
) -> Result<()> {
    let spec: CollectionSpec = first.spec().clone();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let claim =
        || if stop.load(Ordering::Relaxed) { None } else { seeds.get(next.fetch_add(1, Ordering::Relaxed)).copied() };
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel::<Result<(u64, RecordedEpisode)>>();
        for _ in 1..jobs {
            let (sender, spec, claim) = (sender.clone(), &spec, &claim);
            scope.spawn(move || {
                let mut collector = match Collector::new(spec.clone()).context("cannot set up the collection") {
                    Ok(collector) => collector,
                    Err(error) => return drop(sender.send(Err(error))),
                };
                while let Some(seed) = claim() {
                    let episode = collector.record(seed).with_context(|| format!("episode seed {seed}"));
                    if sender.send(episode.map(|e| (seed, e))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        let mut outcome = Ok(());
        let mut take = |message: Result<(u64, RecordedEpisode)>| {
            if outcome.is_ok() {
                outcome = message.and_then(|(seed, episode)| keep(seed, episode));
                if outcome.is_err() {
                    stop.store(true, Ordering::Relaxed);
                }
            }
        };
        while let Some(seed) = claim() {
            take(first.record(seed).with_context(|| format!("episode seed {seed}")).map(|e| (seed, e)));
            receiver.try_iter().for_each(&mut take);
        }
        receiver.into_iter().for_each(&mut take);
        outcome
    })
}
