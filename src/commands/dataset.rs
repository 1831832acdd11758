//! `m4d dataset info`: summarise a recorded dataset and validate every file.

use std::path::PathBuf;

use anyhow::{Result, bail};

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
                for (file, reason) in &summary.invalid {
                    println!("  INVALID {file}: {reason}");
                }
            }
            if !summary.invalid.is_empty() {
                bail!("{} of {} episode files are invalid", summary.invalid.len(), summary.episodes);
            }
            Ok(())
        }
    }
}
