//! `m4d train`: train a diffusion policy on recorded datasets, with a progress bar, periodic
//! atomic checkpoints, periodic evaluation rollouts through the sweep machinery and `--resume`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use m4d_policy::DiffusionConfig;
use m4d_policy::dataset::DatasetSpec;
use m4d_policy::dataset::load_episodes;
use m4d_policy::train::{Checkpoint, Normalizers, Trainer, TrainingData, checkpoint};

use crate::sweep_progress::SweepProgress;
use m4d_agents::sweep::{Sweep, SweepSpec};

/// Arguments of `m4d train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Policy and training config (JSON or TOML; see configs/).
    #[arg(long)]
    pub config: PathBuf,
    /// Dataset folders written by `m4d collect`, comma separated: one policy learns them all
    /// (the shipped agents learn every task they are scored on).
    #[arg(long, value_delimiter = ',', required = true)]
    pub data: Vec<PathBuf>,
    #[command(flatten)]
    pub run: super::RunFolder,
    /// Start from the weights and normalisers of this checkpoint (fine-tuning, on new data say)
    /// rather than from the seed's: a new schedule from step 0. Its config must match --config
    /// in everything but the training schedule (learning rate, weight decay, warm-up, steps,
    /// batch size, EMA, seed).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// End this invocation once the run reaches this step (checkpoint written, replay error and
    /// evaluations reported as at the end); `--resume` carries the run on along the same
    /// schedule. Trains a checkpoint part-way through a longer schedule, or in sessions.
    #[arg(long)]
    pub stop_at: Option<u64>,
    /// Every this many steps (and at the end), roll the checkpoint out in the task of every
    /// dataset (0: never). Results go to `<out>/evals/step-<N>-<task>/` and one line per
    /// evaluation to `<out>/evals.jsonl`.
    #[arg(long, default_value_t = 0)]
    pub eval_every: u64,
    /// Episodes per evaluation (seeds 100000.., away from the collection seeds); at least 1.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    pub eval_trials: u64,
    /// Worker threads of the evaluation rollouts (1 to 256).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub eval_jobs: u64,
}

/// Training windows the final open-loop replay check samples.
const REPLAY_WINDOWS: usize = 256;

/// One line of `evals.jsonl`.
#[derive(serde::Serialize)]
struct EvalLine {
    step: u64,
    task: String,
    trials: usize,
    success_percent: f64,
    collision_percent: f64,
    /// Mean open-loop replay error of the step's checkpoint on the training windows
    /// (normalised units, as `m4d dataset replay` reports it).
    replay_error: f64,
}

/// Rolls the checkpoint in `run` out `trials` times in the dataset's task and variant.
fn evaluate(
    run: &std::path::Path,
    spec: &DatasetSpec,
    step: u64,
    trials: u64,
    jobs: usize,
    replay_error: f64,
) -> Result<EvalLine> {
    let task = m4d_env::TaskId::parse(&spec.task)?;
    let agent = run.display().to_string();
    let sweep = Sweep {
        spec: SweepSpec {
            controller: m4d_controllers::Preset::parse(&spec.controller)?,
            object: m4d_env::ObjectKind::parse(&spec.object)?,
            placement: m4d_env::Placement::parse(&spec.placement)?,
            seed_base: 100_000,
            render: true,
            image_size: spec.image_size[0],
        },
        tasks: vec![task],
        agents: vec![agent.clone()],
        trials,
        jobs,
        envs_per_job: m4d_agents::sweep::DEFAULT_ENVS_PER_JOB,
        video: false,
        video_height: 0,
    };
    let out = run.join("evals").join(format!("step-{step}-{}", spec.task));
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("cannot clear {}", out.display()))?;
    }
    let progress = SweepProgress::new(&out, false)?;
    let records = sweep.run(&out, false, &progress)?;
    progress.finish();
    crate::output::write_atomic(
        &out.join("table.md"),
        m4d_report::table(&records, &[task], &[agent.as_str()]).as_bytes(),
    )?;
    let share = |f: fn(&m4d_agents::EpisodeRecord) -> bool| {
        100.0 * records.iter().filter(|r| f(r)).count() as f64 / records.len().max(1) as f64
    };
    Ok(EvalLine {
        step,
        task: spec.task.clone(),
        trials: records.len(),
        success_percent: share(|r| r.outcome.success),
        collision_percent: share(|r| r.outcome.collided),
        replay_error,
    })
}

/// The folder under a run where each evaluated step's checkpoint is kept (`step-<N>/`), so that
/// any point of a learning curve can be rolled out again.
const SNAPSHOTS_DIR: &str = "snapshots";

/// The files a run writes into its folder (the checkpoint, the training state, evaluations).
const RUN_FILES: [&str; 8] = [
    checkpoint::MODEL_FILE,
    checkpoint::CONFIG_FILE,
    checkpoint::NORMALIZER_FILE,
    checkpoint::STATE_FILE,
    checkpoint::STATE_JSON,
    "evals.jsonl",
    "evals",
    SNAPSHOTS_DIR,
];

/// What a run does with its `--out` folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum OutFolder {
    /// Carry on the run there.
    Resume,
    /// Start a run in an empty or missing folder.
    Fresh,
    /// Replace the run files there (`--overwrite`), once training is ready to start.
    Overwrite,
}

/// Decides what `--out` may hold: a run to resume (its training state is present), nothing,
/// or with `--overwrite` a run or checkpoint to replace. Anything else is refused, so that no
/// checkpoint is overwritten by accident.
pub(crate) fn check_out_folder(out: &Path, resume: bool, overwrite: bool) -> Result<OutFolder> {
    let contents: Vec<String> = match std::fs::read_dir(out) {
        Ok(entries) => entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name != m4d_policy::folder_lock::LOCK_FILE)
            .collect(),
        Err(_) => Vec::new(),
    };
    if out.join(m4d_policy::dataset::INDEX_FILE).is_file() {
        bail!(
            "{} is a dataset (it holds {}): a run written there would mix its files with the episodes; choose another --out",
            out.display(),
            m4d_policy::dataset::INDEX_FILE
        );
    }
    let has_state = out.join(checkpoint::STATE_JSON).exists();
    if resume {
        if has_state {
            return Ok(OutFolder::Resume);
        }
        if !contents.is_empty() {
            bail!(
                "--resume: {} has no {} to carry the run on from (it holds {}); a run started \
                 there anew would overwrite them",
                out.display(),
                checkpoint::STATE_JSON,
                contents.join(", ")
            );
        }
        return Ok(OutFolder::Fresh);
    }
    if contents.is_empty() {
        return Ok(OutFolder::Fresh);
    }
    if !overwrite {
        let what = if has_state {
            "a training run; pass --resume to carry it on"
        } else if out.join(checkpoint::MODEL_FILE).exists() {
            "a checkpoint"
        } else {
            "other files"
        };
        bail!(
            "{} holds {what} ({}); pass --overwrite to replace it with a new run, or choose another folder",
            out.display(),
            contents.join(", ")
        );
    }
    Ok(OutFolder::Overwrite)
}

/// Removes the files `names` an earlier run left in `out` (for `--overwrite`).
pub(crate) fn clear_run_files(out: &Path, names: &[&str]) -> Result<()> {
    for name in names {
        let path = out.join(name);
        let removed = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
        if let Err(e) = removed
            && e.kind() != std::io::ErrorKind::NotFound
        {
            return Err(e).with_context(|| format!("--overwrite: cannot remove {}", path.display()));
        }
    }
    Ok(())
}

/// Runs `m4d train`.
pub fn run(args: Args) -> Result<()> {
    let mut config = DiffusionConfig::load(&args.config)?;
    if let Some(steps) = args.run.train_steps {
        config.train_steps = steps;
        config.validate().with_context(|| format!("--train-steps {steps} does not fit {}", args.config.display()))?;
    }
    let total = config.train_steps as u64;
    let end = match args.stop_at {
        Some(stop) if stop == 0 || stop > total => {
            bail!("--stop-at {stop} is outside the run's schedule: expected 1 to train_steps ({total})")
        }
        Some(stop) => stop,
        None => total,
    };
    let folder = check_out_folder(&args.run.out, args.run.resume, args.run.overwrite)?;
    super::refuse_repeats("--data", &args.data, |d| super::same_folder_key(d), |d| d.display().to_string())?;
    let datasets = args
        .data
        .iter()
        .map(|dir| load_episodes(dir).with_context(|| format!("cannot read the dataset {}", dir.display())))
        .collect::<Result<Vec<_>>>()?;
    let folders: Vec<String> = args.data.iter().map(|d| d.display().to_string()).collect();
    let device = Device::Cpu;
    let resuming = folder == OutFolder::Resume;
    // a run keeps the normalisers its weights were trained with: its own when resumed, the
    // initial checkpoint's when fine-tuned, else fitted on the data
    let start = match (&args.init, resuming) {
        (_, true) => {
            let (saved, normalizers) = checkpoint::load_meta(&args.run.out)?;
            if saved != config {
                bail!(
                    "{} was trained with another config than {} ({}); --train-steps sets the schedule's length too",
                    args.run.out.display(),
                    args.config.display(),
                    m4d_policy::differences::describe_differences(&saved, &config)
                );
            }
            Some(normalizers)
        }
        (Some(init), false) => Some(initial_normalizers(init, &config, &args.config)?),
        (None, false) => None,
    };
    let data = TrainingData::from_datasets(&config, &datasets, start.as_ref())
        .with_context(|| format!("{} does not fit {}", folders.join(", "), args.config.display()))?;
    let specs: Vec<&DatasetSpec> = datasets.iter().map(|(spec, _)| spec).collect();
    let episodes: usize = datasets.iter().map(|(_, e)| e.len()).sum();
    let normalizers = Normalizers { proprio: data.proprio_normalizer.clone(), action: data.action_normalizer.clone() };
    let mut trainer = match (&args.init, resuming) {
        (_, true) => Trainer::resume(&config, &args.run.out, &device)?,
        (Some(init), false) => {
            Trainer::from_checkpoint(&config, init, &device).with_context(|| format!("--init {}", init.display()))?
        }
        (None, false) => Trainer::new(&config, &device)?,
    };
    if trainer.step() > end {
        bail!(
            "--stop-at {end}: {} is already at step {} (of train_steps {total}); expected a step after it",
            args.run.out.display(),
            trainer.step()
        );
    }
    if trainer.step() == end {
        // a finished run resumed: nothing to train, and nothing is rewritten
        println!(
            "{}: already at step {end} of {total}; nothing to train, the checkpoint is unchanged",
            args.run.out.display()
        );
        return Ok(());
    }
    // taken once every check has passed, so that a refused run leaves no folder behind
    let _lock = m4d_policy::folder_lock::FolderLock::acquire(&args.run.out)?;
    if folder == OutFolder::Overwrite {
        clear_run_files(&args.run.out, &RUN_FILES)?;
    }
    println!(
        "training {:?} ({:?} actions, views {}) on {} windows of {} episodes",
        config.network,
        config.action_space,
        config.views.join(", "),
        data.len(),
        episodes
    );
    let bar = ProgressBar::new(total).with_position(trainer.step());
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} steps {elapsed} eta {eta} {msg}")?);
    let mut training = std::time::Duration::ZERO;
    let first = trainer.step();
    let mut loss = f32::NAN;
    let mut average = None::<f32>;
    while trainer.step() < end {
        let started = std::time::Instant::now();
        loss = trainer.train_step(&data)?;
        training += started.elapsed();
        average = Some(average.map_or(loss, |a| 0.98 * a + 0.02 * loss));
        bar.set_message(format!("loss {:.4}", average.unwrap_or(loss)));
        bar.inc(1);
        let step = trainer.step();
        let eval_now = args.eval_every > 0 && step % args.eval_every == 0 && step < end;
        if step % args.run.save_every == 0 || eval_now {
            trainer.save(&args.run.out, &normalizers, loss)?;
            if bar.is_hidden() {
                // no terminal (a log file): a line per checkpoint instead of the bar
                println!(
                    "step {step}/{total}: loss {:.4} (smoothed), {:.0} s of training",
                    average.unwrap_or(loss),
                    training.as_secs_f64()
                );
            }
        }
        if eval_now {
            bar.suspend(|| report_evals(&args, &specs, &data, step))?;
        }
    }
    trainer.save(&args.run.out, &normalizers, loss)?;
    bar.finish();
    let steps = trainer.step() - first;
    let seconds = training.as_secs_f64();
    println!(
        "{steps} steps in {seconds:.1} s of training ({:.1} samples/s at batch {}); final loss {loss:.4}; checkpoint in {}",
        steps as f64 * config.batch_size as f64 / seconds.max(1e-9),
        config.batch_size,
        args.run.out.display()
    );
    super::dataset::print_replay(&Checkpoint::load(&args.run.out, &device)?, &data, REPLAY_WINDOWS)?;
    if args.eval_every > 0 {
        report_evals(&args, &specs, &data, trainer.step())?;
    }
    Ok(())
}

/// The normalisers of the checkpoint in `dir` that a run of `config` (read from `config_file`)
/// starts from, refused unless the two configs differ in their training schedule only (the
/// weights are checked as they are loaded).
fn initial_normalizers(dir: &Path, config: &DiffusionConfig, config_file: &Path) -> Result<Normalizers> {
    let (init, normalizers) = checkpoint::load_meta(dir).with_context(|| format!("--init {}", dir.display()))?;
    let with_schedule = DiffusionConfig {
        learning_rate: config.learning_rate,
        weight_decay: config.weight_decay,
        warmup_steps: config.warmup_steps,
        train_steps: config.train_steps,
        batch_size: config.batch_size,
        ema: config.ema,
        seed: config.seed,
        ..init
    };
    if with_schedule != *config {
        bail!(
            "--init {} has another model or data layout than {}: only the training schedule may differ",
            dir.display(),
            config_file.display()
        );
    }
    Ok(normalizers)
}

/// Evaluates the run at `step` in the task (and variant) of every dataset, once each, prints
/// the rates and appends them with the checkpoint's replay error to `evals.jsonl`; the step's
/// checkpoint is kept under `snapshots/step-<N>/`.
fn report_evals(args: &Args, specs: &[&DatasetSpec], data: &TrainingData, step: u64) -> Result<()> {
    use std::io::Write;
    let checkpoint = Checkpoint::load(&args.run.out, &Device::Cpu)?;
    let errors = m4d_policy::train::replay_errors(&checkpoint.model, data, REPLAY_WINDOWS, checkpoint.config.seed)?;
    let replay_error = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    keep_snapshot(&args.run.out, step)?;
    let mut evaluated: Vec<(&str, &str, &str, &str)> = Vec::new();
    for spec in specs {
        let variant = (spec.task.as_str(), spec.controller.as_str(), spec.object.as_str(), spec.placement.as_str());
        if evaluated.contains(&variant) {
            continue;
        }
        evaluated.push(variant);
        let line = evaluate(&args.run.out, spec, step, args.eval_trials, args.eval_jobs as usize, replay_error)?;
        println!(
            "step {step}: {} success {:.0} %, collisions {:.0} % over {} episodes; replay error {replay_error:.4}",
            line.task, line.success_percent, line.collision_percent, line.trials
        );
        let mut file = std::fs::OpenOptions::new().create(true).append(true).open(args.run.out.join("evals.jsonl"))?;
        writeln!(file, "{}", serde_json::to_string(&line)?)?;
    }
    Ok(())
}

/// Copies the checkpoint files of the run in `out` to `out/snapshots/step-<step>/`.
fn keep_snapshot(out: &Path, step: u64) -> Result<()> {
    let dir = out.join(SNAPSHOTS_DIR).join(format!("step-{step}"));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for name in [checkpoint::MODEL_FILE, checkpoint::CONFIG_FILE, checkpoint::NORMALIZER_FILE] {
        let bytes =
            std::fs::read(out.join(name)).with_context(|| format!("cannot read {}", out.join(name).display()))?;
        crate::output::write_atomic(&dir.join(name), &bytes)?;
    }
    Ok(())
}
