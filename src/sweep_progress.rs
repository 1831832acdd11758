//! How `m4d eval` and `m4d train` show a running sweep: a progress bar with the last
//! episode's outcome, and with `--video` an animated GIF of every episode under `videos/`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use m4d_agents::AgentError;
use m4d_agents::sweep::{EpisodeRecord, SweepObserver};
use m4d_env::CameraImage;

use crate::output;

/// The progress bar, and the folder videos go to (if any).
pub struct SweepProgress {
    bar: ProgressBar,
    videos: Option<PathBuf>,
}

impl SweepProgress {
    /// A progress display; with `video`, GIFs are written to `<out>/videos/`.
    pub fn new(out: &Path, video: bool) -> Result<Self> {
        let videos = video.then(|| out.join("videos"));
        if let Some(dir) = &videos {
            output::ensure_dir(dir)?;
        }
        let bar = ProgressBar::new(0);
        bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} eta {eta} {msg}")?);
        Ok(Self { bar, videos })
    }

    /// Ends the bar.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl SweepObserver for SweepProgress {
    fn started(&self, finished: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(finished);
    }

    fn finished(&self, record: &EpisodeRecord, frames: &[Vec<CameraImage>]) -> m4d_agents::Result<()> {
        if let Some(dir) = &self.videos {
            let agent = record.agent.replace(['/', '\\'], "_");
            let path = dir.join(format!("{}_{agent}_{:03}.gif", record.task, record.trial));
            output::write_gif(&path, frames)
                .map_err(|e| AgentError::SweepFolder { path: path.clone(), problem: format!("{e:#}") })?;
        }
        let outcome = if record.outcome.success { "success" } else { "failure" };
        self.bar.set_message(format!("{} {} #{}: {outcome}", record.task, record.agent, record.trial));
        self.bar.inc(1);
        Ok(())
    }
}
