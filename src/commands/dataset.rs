//! `m4d dataset info`: summarise a recorded dataset and validate every file; `m4d dataset
//! replay`: how closely a checkpoint reproduces a dataset's actions open loop; `m4d dataset
//! export`: the datasets in another format (LeRobotDataset v3.0), through the Python package.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Dataset subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Summarise a dataset and validate every episode file.
    Info {
        /// The dataset folder.
        dir: PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Open-loop replay: sample a checkpoint's action chunks from the dataset's observations
    /// and print the error against the recorded actions, per action dimension.
    Replay {
        /// The dataset folder.
        dir: PathBuf,
        /// The checkpoint folder (written by `m4d train`).
        #[arg(long)]
        checkpoint: PathBuf,
        /// Windows to sample, spread evenly through the dataset.
        #[arg(long, default_value_t = 256)]
        windows: usize,
    },
    /// Export datasets to another format, into a new folder. `lerobot`: a LeRobotDataset v3.0
    /// (AV1 videos, parquet tables), several datasets (one per task) into one. The export is
    /// the Python package's (`python -m m4diffuser.lerobot export`), run with the interpreter in
    /// `M4D_PYTHON`, else `.venv/bin/python`, else `python3`; it needs `m4diffuser[lerobot]`.
    Export {
        /// The dataset folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The format to write.
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// The new dataset folder.
        #[arg(long)]
        out: PathBuf,
        /// Video codec: libsvtav1 (LeRobot's default), libaom-av1 or h264.
        #[arg(long, default_value = "libsvtav1")]
        codec: String,
        /// Constant rate factor of the videos (lower is closer to the source).
        #[arg(long, default_value_t = 30)]
        crf: u32,
        /// A keyframe every this many frames.
        #[arg(long, default_value_t = 2)]
        g: u32,
    },
}

/// Formats `m4d dataset export` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ExportFormat {
    /// LeRobotDataset v3.0.
    Lerobot,
}

/// The Python interpreter that runs the package's exporters: `M4D_PYTHON`, else the checkout's
/// `.venv/bin/python` (in the working folder, or above this executable, so that the export runs
/// from any folder), else `python3`.
fn python() -> PathBuf {
    if let Some(python) = std::env::var_os("M4D_PYTHON") {
        return python.into();
    }
    let venv = Path::new(".venv/bin/python");
    if venv.is_file() {
        return venv.to_owned();
    }
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.ancestors().skip(1).map(|dir| dir.join(venv)).find(|candidate| candidate.is_file()))
        .unwrap_or_else(|| PathBuf::from("python3"))
}

/// Checks that `python` can import the exporter, naming the interpreter and what to do.
fn check_exporter(python: &Path) -> Result<()> {
    let hint = "set M4D_PYTHON to a Python with m4diffuser[lerobot] installed";
    let probe = std::process::Command::new(python)
        .args(["-c", "import m4diffuser.lerobot"])
        .output()
        .with_context(|| format!("cannot run {} ({hint})", python.display()))?;
    if !probe.status.success() {
        let stderr = String::from_utf8_lossy(&probe.stderr);
        let reason = stderr.lines().rev().find(|line| !line.trim().is_empty()).unwrap_or("no message");
        bail!("{} cannot import the exporter m4diffuser.lerobot ({reason}); {hint}", python.display());
    }
    Ok(())
}

/// Starts `command` as a child that is sent SIGTERM if this process dies first (killed, say),
/// so that an export is never left running orphaned; the exporter cleans up on SIGTERM.
fn spawn_bound_to_parent(command: &mut std::process::Command) -> std::io::Result<std::process::Child> {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id();
    // SAFETY: the closure runs in the forked child before exec and calls only prctl and getppid,
    // which are async-signal-safe; it touches no memory shared with other threads.
    unsafe {
        command.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // the parent may have died between fork and prctl
            if libc::getppid() as u32 != parent {
                libc::raise(libc::SIGTERM);
            }
            Ok(())
        });
    }
    command.spawn()
}

/// Names of the action dimensions of a policy, in its layout (HoMeR's mode scalar last).
fn dimension_names(config: &m4d_policy::DiffusionConfig) -> Vec<&'static str> {
    let space: &[&str] = match config.action_space {
        m4d_policy::ActionSpace::EeGoal => &["x", "y", "z", "r1", "r2", "r3", "r4", "r5", "r6", "gripper", "cam_pan"],
        m4d_policy::ActionSpace::JointVelocity => {
            &["vx", "vy", "wz", "q1", "q2", "q3", "q4", "q5", "q6", "q7", "gripper", "cam_pan"]
        }
    };
    space.iter().copied().chain(config.mode_scalar.then_some("mode")).collect()
}

/// Prints the open-loop replay errors of `checkpoint` on `windows` windows of `data`: per
/// dimension in normalised units, and for relative `ee_goal` positions also in metres.
pub fn print_replay(
    checkpoint: &m4d_policy::train::Checkpoint,
    data: &m4d_policy::train::TrainingData,
    windows: usize,
) -> Result<()> {
    let config = &checkpoint.config;
    let errors = m4d_policy::train::replay_errors(&checkpoint.model, data, windows, config.seed)?;
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    if !mean.is_finite() {
        anyhow::bail!(
            "the checkpoint's actions on the replayed windows are not finite (replay error {mean}): its weights are corrupt"
        );
    }
    let names = dimension_names(config);
    let per_dim: Vec<String> = names.iter().zip(&errors).map(|(n, e)| format!("{n} {e:.3}")).collect();
    println!("open-loop replay error on {windows} windows: {mean:.4} (normalised units; {})", per_dim.join(", "));
    if config.action_space == m4d_policy::ActionSpace::EeGoal {
        let range = &checkpoint.normalizers.action;
        let metres: Vec<String> =
            (0..3).map(|d| format!("{} {:.3} m", names[d], errors[d] * (range.max[d] - range.min[d]) / 2.0)).collect();
        println!("  position error {} (relative to the TCP)", metres.join(", "));
    }
    Ok(())
}

/// Runs a dataset subcommand.
pub fn run(command: Command) -> Result<()> {
    match command {
        Command::Info { dir, json } => {
            let summary = m4d_policy::dataset::validate(&dir)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                let s = &summary.spec;
                println!("dataset {}", dir.display());
                println!("  task {} ({}, {}), agent {} via {}", s.task, s.object, s.placement, s.agent, s.controller);
                println!(
                    "  cameras {} at {}x{} px, env step {} s",
                    s.cameras.join(", "),
                    s.image_size[0],
                    s.image_size[1],
                    s.env_dt
                );
                println!(
                    "  episodes {} ({} successful, {} with a collision), {} steps, {:.1} MiB",
                    summary.episodes,
                    summary.successes,
                    summary.collisions,
                    summary.steps,
                    summary.bytes as f64 / (1024.0 * 1024.0)
                );
                let phases: Vec<String> = summary.phase_steps.iter().map(|(p, n)| format!("{p} {n}")).collect();
                println!("  steps per phase: {}", phases.join(", "));
                if s.cloud_points > 0 {
                    println!("  point clouds: {} of {} points each", summary.clouds, s.cloud_points);
                }
                for (file, reason) in &summary.invalid {
                    println!("  INVALID {file}: {reason}");
                }
            }
            if !summary.invalid.is_empty() {
                bail!("{} of {} episode files are invalid", summary.invalid.len(), summary.episodes);
            }
            Ok(())
        }
        Command::Replay { dir, checkpoint, windows } => {
            let checkpoint = m4d_policy::train::Checkpoint::load(&checkpoint, &candle_core::Device::Cpu)?;
            let (spec, episodes) = m4d_policy::dataset::load_episodes(&dir)?;
            let data = m4d_policy::train::TrainingData::with_normalizers(
                &checkpoint.config,
                &spec,
                &episodes,
                &checkpoint.normalizers,
            )?;
            print_replay(&checkpoint, &data, windows)
        }
        Command::Export { dirs, format: ExportFormat::Lerobot, out, codec, crf, g } => {
            super::refuse_repeats("datasets", &dirs, |d| super::same_folder_key(d), |d| d.display().to_string())?;
            let python = python();
            check_exporter(&python)?;
            let mut export = std::process::Command::new(&python);
            export.args(["-m", "m4diffuser.lerobot", "export"]).args(&dirs).arg("--out").arg(&out).args([
                "--codec",
                &codec,
                "--crf",
                &crf.to_string(),
                "--g",
                &g.to_string(),
            ]);
            let status = spawn_bound_to_parent(&mut export)
                .and_then(|mut child| child.wait())
                .with_context(|| format!("cannot run the export with {}", python.display()))?;
            if !status.success() {
                bail!("the LeRobot export by {} failed ({status})", python.display());
            }
            Ok(())
        }
    }
}
