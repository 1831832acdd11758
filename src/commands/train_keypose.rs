//! `m4d train-keypose`: train HoMeR's keypose policy on datasets recorded with point clouds
//! (`m4d collect --point-clouds`), with a progress bar, periodic atomic checkpoints and
//! `--resume`. Put it beside a dense policy (`m4d train` with `mode_scalar`) as `<dir>/keypose`
//! and `<dir>/dense` and `<dir>` is a HoMeR agent for `m4d eval --agents`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use m4d_policy::dataset::load_episodes;
use m4d_policy::nets::keypose::MODE_NAMES;
use m4d_policy::train::checkpoint;
use m4d_policy::train::keypose::{KeyposeData, KeyposeTrainConfig, KeyposeTrainer};

use super::train::{OutFolder, check_out_folder, clear_run_files};

/// Arguments of `m4d train-keypose`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Network and training config (JSON or TOML); HoMeR's defaults when left out.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Dataset folders recorded with --point-clouds, comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    #[command(flatten)]
    pub run: super::RunFolder,
}

/// The files a keypose run writes into its folder.
const RUN_FILES: [&str; 3] = [checkpoint::CONFIG_FILE, checkpoint::MODEL_FILE, checkpoint::STATE_JSON];

/// Training samples the final check scores.
const SCORED_SAMPLES: usize = 512;

/// Runs `m4d train-keypose`.
pub fn run(args: Args) -> Result<()> {
    let folder = check_out_folder(&args.run.out, args.run.resume, args.run.overwrite)?;
    super::refuse_repeats("--data", &args.data, |d| super::same_folder_key(d), |d| d.display().to_string())?;
    let mut config = match &args.config {
        Some(path) => KeyposeTrainConfig::load(path)?,
        None => KeyposeTrainConfig::default(),
    };
    if let Some(steps) = args.run.train_steps {
        config.train_steps = steps;
    }
    config.validate().context("the keypose config")?;
    let mut episodes = Vec::new();
    for dir in &args.data {
        let (_, data) = load_episodes(dir).with_context(|| format!("cannot read the dataset {}", dir.display()))?;
        episodes.extend(data);
    }
    let data = KeyposeData::new(&config, &episodes).context("the datasets do not suit the keypose policy")?;
    let counts = data.mode_counts();
    let modes: Vec<String> = MODE_NAMES.iter().zip(counts).map(|(name, n)| format!("{name} {n}")).collect();
    println!("{} keypose samples from {} episodes ({})", data.len(), episodes.len(), modes.join(", "));
    let device = Device::Cpu;
    let mut trainer = match folder {
        OutFolder::Resume => KeyposeTrainer::resume(&config, &args.run.out, &device)?,
        OutFolder::Fresh | OutFolder::Overwrite => KeyposeTrainer::new(&config, &device)?,
    };
    let _lock = m4d_policy::folder_lock::FolderLock::acquire(&args.run.out)?;
    if folder == OutFolder::Overwrite {
        clear_run_files(&args.run.out, &RUN_FILES)?;
    }
    let total = config.train_steps as u64;
    let bar = ProgressBar::new(total).with_position(trainer.step().min(total));
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} steps {elapsed} eta {eta} {msg}")?);
    let mut loss = f32::NAN;
    while trainer.step() < total {
        loss = trainer.train_step(&data)?;
        bar.set_position(trainer.step());
        bar.set_message(format!("loss {loss:.4}"));
        if trainer.step().is_multiple_of(args.run.save_every) || trainer.step() == total {
            trainer.save(&args.run.out, loss)?;
        }
    }
    bar.finish();
    if loss.is_finite() {
        println!("{}: keypose policy trained for {total} steps, last loss {loss:.4}", args.run.out.display());
    } else {
        // resumed at the end already: nothing trained now
        println!("{}: already trained for {total} steps", args.run.out.display());
    }
    let scores = trainer.score(&data, SCORED_SAMPLES)?;
    println!(
        "on {} training samples: mode {:.1} % right, gripper {:.1} % right, keypose position error {:.3} m",
        scores.samples,
        100.0 * scores.mode_accuracy,
        100.0 * scores.gripper_accuracy,
        scores.position_error
    );
    Ok(())
}
