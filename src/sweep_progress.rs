//! How `m4d eval` and `m4d train` show a running sweep: a progress bar with the last
//! episode's outcome, and with `--video` an MP4 (third-person view, robot cameras, phase and
//! outcome), an animated GIF (robot cameras) and a top-down plot of every episode under
//! `videos/`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use m4d_agents::AgentError;
use m4d_agents::sweep::{EpisodeRecord, EpisodeVideo, SweepObserver, VIDEO_STRIDE, VideoFrame};

use crate::output;

/// The progress bar, and the folder videos go to (if any).
pub struct SweepProgress {
    bar: ProgressBar,
    videos: Option<PathBuf>,
}

impl SweepProgress {
    /// A progress display; with `video`, videos are written to `<out>/videos/`.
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

    fn complete(&self, record: &EpisodeRecord) -> bool {
        match &self.videos {
            Some(dir) => VIDEO_FILES.iter().all(|extension| video_file(dir, record, extension).is_file()),
            None => true,
        }
    }

    fn finished(&self, record: &EpisodeRecord, video: &EpisodeVideo) -> m4d_agents::Result<()> {
        if let Some(dir) = &self.videos {
            let file = |extension: &str| video_file(dir, record, extension);
            let failed = |path: PathBuf, e: anyhow::Error| AgentError::SweepFolder { path, problem: format!("{e:#}") };
            let gif = file("gif");
            let cameras: Vec<_> = video.frames.iter().map(|f| f.cameras.clone()).collect();
            output::write_gif(&gif, &cameras).map_err(|e| failed(gif.clone(), e))?;
            let mp4 = file("mp4");
            write_episode_mp4(&mp4, record, &video.frames).map_err(|e| failed(mp4.clone(), e))?;
            let png = file("png");
            write_episode_plot(&png, record, video).map_err(|e| failed(png.clone(), e))?;
        }
        let outcome = if record.outcome.success { "success" } else { "failure" };
        self.bar.set_message(format!("{} {} #{}: {outcome}", record.task, record.agent, record.trial));
        self.bar.inc(1);
        Ok(())
    }
}

/// The files written under `videos/` for each episode, by extension (each written atomically).
const VIDEO_FILES: [&str; 3] = ["gif", "mp4", "png"];

/// The path of `record`'s video file of `extension` under `dir`.
fn video_file(dir: &Path, record: &EpisodeRecord, extension: &str) -> PathBuf {
    let agent = record.agent.replace(['/', '\\'], "_");
    // names joined by hand: an agent path may hold dots that `with_extension` would cut
    dir.join(format!("{}_{agent}_{:03}.{extension}", record.task, record.trial))
}

/// The top-down plot of a sweep's episode, as `m4d rollout` draws it.
fn write_episode_plot(path: &Path, record: &EpisodeRecord, video: &EpisodeVideo) -> Result<()> {
    let samples: Vec<_> = video
        .path
        .iter()
        .map(|(base, tcp, phase)| crate::plots::PathSample { base: *base, tcp: *tcp, phase: phase.clone() })
        .collect();
    let title = format!("{} in {}, seed {}", record.agent, record.task, record.outcome.seed);
    output::write_png(path, &crate::plots::paths(&title, &samples, &video.floor_plan)?)
}

/// The MP4 of a sweep's episode at [`VIDEO_STRIDE`] steps a frame, played in real time.
fn write_episode_mp4(path: &Path, record: &EpisodeRecord, frames: &[VideoFrame]) -> Result<()> {
    let outcome = crate::video::outcome_line(record.outcome.success, record.outcome.collided);
    let title = format!("{} | {} | seed {}", record.task, record.agent, record.outcome.seed);
    let composed = frames
        .iter()
        .enumerate()
        .map(|(k, frame)| {
            let mut caption =
                vec![title.clone(), format!("step {} | {}", frame.step, frame.phase.as_deref().unwrap_or("-"))];
            if k + 1 == frames.len() {
                caption.push(outcome.clone());
            }
            crate::video::compose(&crate::video::Moment { view: frame.view.as_ref(), cameras: &frame.cameras, caption })
        })
        .collect::<Result<Vec<_>>>()?;
    crate::video::write_mp4(path, &composed, 10.0 / VIDEO_STRIDE as f64)
}
