//! `m4d train`: train a diffusion policy on a recorded dataset, with a progress bar, periodic
//! atomic checkpoints and `--resume`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use m4d_policy::DiffusionConfig;
use m4d_policy::dataset::load_episodes;
use m4d_policy::train::{Normalizers, Trainer, TrainingData, checkpoint};

/// Arguments of `m4d train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Policy and training config (JSON or TOML; see configs/).
    #[arg(long)]
    pub config: PathBuf,
    /// Dataset folder written by `m4d collect`.
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder: checkpoints go here.
    #[arg(long)]
    pub out: PathBuf,
    /// Carry on the run in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Write a checkpoint every this many steps (and at the end).
    #[arg(long, default_value_t = 250)]
    pub save_every: u64,
}

/// Runs `m4d train`.
pub fn run(args: Args) -> Result<()> {
    let config = DiffusionConfig::load(&args.config)?;
    let (spec, episodes) = load_episodes(&args.data)?;
    let data = TrainingData::new(&config, &spec, &episodes)
        .with_context(|| format!("{} does not fit {}", args.data.display(), args.config.display()))?;
    let normalizers = Normalizers { proprio: data.proprio_normalizer.clone(), action: data.action_normalizer.clone() };
    let device = Device::Cpu;
    let has_run = args.out.join(checkpoint::STATE_JSON).exists();
    let mut trainer = match (args.resume, has_run) {
        (true, true) => {
            let saved = DiffusionConfig::load(&args.out.join(checkpoint::CONFIG_FILE))?;
            if saved != config {
                bail!("{} was trained with another config than {}", args.out.display(), args.config.display());
            }
            Trainer::resume(&config, &args.out, &device)?
        }
        (false, true) => bail!("{} holds a training run; pass --resume to carry it on", args.out.display()),
        (_, false) => Trainer::new(&config, &device)?,
    };
    println!(
        "training {:?} ({:?} actions, views {}) on {} windows of {} episodes",
        config.network,
        config.action_space,
        config.views.join(", "),
        data.len(),
        episodes.len()
    );
    let total = config.train_steps as u64;
    let bar = ProgressBar::new(total).with_position(trainer.step());
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} steps {elapsed} eta {eta} {msg}")?);
    let started = std::time::Instant::now();
    let first = trainer.step();
    let mut loss = f32::NAN;
    let mut average = None::<f32>;
    while trainer.step() < total {
        loss = trainer.train_step(&data)?;
        average = Some(average.map_or(loss, |a| 0.98 * a + 0.02 * loss));
        bar.set_message(format!("loss {:.4}", average.unwrap_or(loss)));
        bar.inc(1);
        if trainer.step() % args.save_every == 0 {
            trainer.save(&args.out, &normalizers, loss)?;
        }
    }
    trainer.save(&args.out, &normalizers, loss)?;
    bar.finish();
    let steps = trainer.step() - first;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "{} steps in {seconds:.1} s ({:.1} samples/s at batch {}); final loss {loss:.4}; checkpoint in {}",
        steps,
        steps as f64 * config.batch_size as f64 / seconds.max(1e-9),
        config.batch_size,
        args.out.display()
    );
    Ok(())
}
