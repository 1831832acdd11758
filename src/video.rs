//! MP4 videos of episodes: the scene's third-person view with the robot's cameras stacked
//! beside it, and the episode, phase and outcome written on every frame. H.264 from OpenH264
//! (Cisco's BSD-2-Clause encoder, built from source by the `openh264` crate) in an MP4 written
//! by `muxide` (pure Rust); the file is written beside its path and renamed when complete.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::{RgbImage, imageops};
use m4d_env::CameraImage;
use muxide::api::{Muxer, MuxerBuilder, VideoCodec};
use openh264::encoder::{Encoder, EncoderConfig, FrameRate, FrameType, QpRange, RateControlMode};
use openh264::formats::{RgbSliceU8, YUVBuffer};
use plotters::prelude::*;

use crate::output::{side_by_side, to_rgb_image};

/// The default height of the third-person view in videos (px; its width is 4/3 of it).
pub const DEFAULT_VIEW_HEIGHT: usize = 480;

/// The line a video's last frame says of the episode.
pub fn outcome_line(success: bool, collided: bool) -> String {
    let outcome = if success { "SUCCESS" } else { "FAILURE" };
    if collided { format!("{outcome} (collision)") } else { outcome.to_owned() }
}

/// One moment of a video: the third-person view (if rendered), the robot's cameras, and the
/// lines written on it.
pub struct Moment<'a> {
    /// The scene's third-person view.
    pub view: Option<&'a CameraImage>,
    /// The robot's cameras.
    pub cameras: &'a [CameraImage],
    /// Text for the top left corner, a line each.
    pub caption: Vec<String>,
}

/// The frame of `moment`: the view on the left, the robot's cameras scaled into a column of
/// its height on the right (or in a row when there is no view), the caption on top; both
/// sides even, as H.264 needs.
pub fn compose(moment: &Moment) -> Result<RgbImage> {
    let mut frame = match moment.view {
        Some(view) => {
            let cameras = moment.cameras.iter().map(to_rgb_image).collect::<Result<Vec<_>>>()?;
            let view = to_rgb_image(view)?;
            let side = if cameras.is_empty() { 0 } else { view.height() / cameras.len() as u32 };
            let mut frame = RgbImage::new(view.width() + side, view.height());
            imageops::replace(&mut frame, &view, 0, 0);
            for (k, camera) in cameras.iter().enumerate() {
                let scaled = imageops::resize(camera, side, side, imageops::FilterType::Triangle);
                imageops::replace(&mut frame, &scaled, view.width() as i64, (k as u32 * side) as i64);
            }
            frame
        }
        None => side_by_side(moment.cameras)?,
    };
    let (width, height) = (frame.width() & !1, frame.height() & !1);
    if (width, height) != frame.dimensions() {
        frame = imageops::crop_imm(&frame, 0, 0, width, height).to_image();
    }
    write_caption(&mut frame, &moment.caption)?;
    Ok(frame)
}

/// Writes `lines` on a translucent band at the top left of `frame`.
fn write_caption(frame: &mut RgbImage, lines: &[String]) -> Result<()> {
    if lines.is_empty() {
        return Ok(());
    }
    let (width, height) = frame.dimensions();
    let size = (height / 28).clamp(10, 20) as i32;
    let root = BitMapBackend::with_buffer(frame.as_mut(), (width, height)).into_drawing_area();
    let band = (lines.len() as i32 * (size + 4) + 6).min(height as i32);
    let longest = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as i32;
    let band_width = (longest * size * 6 / 10 + 12).min(width as i32);
    root.draw(&Rectangle::new([(0, 0), (band_width, band)], BLACK.mix(0.55).filled()))
        .map_err(|e| anyhow::anyhow!("caption: {e}"))?;
    for (k, line) in lines.iter().enumerate() {
        let style = ("sans-serif", size).into_font().color(&WHITE);
        root.draw(&Text::new(line.as_str(), (6, 4 + k as i32 * (size + 4)), style))
            .map_err(|e| anyhow::anyhow!("caption: {e}"))?;
    }
    root.present().map_err(|e| anyhow::anyhow!("caption: {e}"))
}

/// An H.264 MP4 being written, a frame at a time at a constant rate.
pub struct Mp4Writer {
    encoder: Encoder,
    /// The container; taken by [`Mp4Writer::finish`].
    muxer: Option<Muxer<BufWriter<std::fs::File>>>,
    size: (u32, u32),
    fps: f64,
    frames: u64,
    partial: PathBuf,
    path: PathBuf,
}

impl Mp4Writer {
    /// Starts `path` for frames of `width` x `height` (even) at `fps` frames a second.
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self> {
        let name = path.file_name().context("a video path needs a file name")?.to_string_lossy();
        let partial = path.with_file_name(format!(".{name}.partial"));
        let file = std::fs::File::create(&partial).with_context(|| format!("cannot create {}", partial.display()))?;
        let muxer = MuxerBuilder::new(BufWriter::new(file))
            .video(VideoCodec::H264, width, height, fps)
            .build()
            .with_context(|| format!("cannot start the MP4 {}", path.display()))?;
        // every frame kept (no rate control, which would skip frames), at a fixed quantiser
        // range that keeps small text legible
        let config = EncoderConfig::new()
            .max_frame_rate(FrameRate::from_hz(fps as f32))
            .rate_control_mode(RateControlMode::Off)
            .skip_frames(false)
            .qp(QpRange::new(18, 30));
        let encoder = Encoder::with_api_config(openh264::OpenH264API::from_source(), config)
            .context("cannot start the H.264 encoder")?;
        Ok(Self { encoder, muxer: Some(muxer), size: (width, height), fps, frames: 0, partial, path: path.to_owned() })
    }

    /// Appends a frame of the writer's size.
    pub fn push(&mut self, frame: &RgbImage) -> Result<()> {
        if frame.dimensions() != self.size {
            anyhow::bail!(
                "{}: frame {} is {}x{}, the video {}x{}",
                self.path.display(),
                self.frames,
                frame.width(),
                frame.height(),
                self.size.0,
                self.size.1
            );
        }
        let yuv = YUVBuffer::from_rgb_source(RgbSliceU8::new(
            frame.as_raw(),
            (frame.width() as usize, frame.height() as usize),
        ));
        let bitstream = self.encoder.encode(&yuv).context("H.264 encoding")?;
        let keyframe = matches!(bitstream.frame_type(), FrameType::IDR | FrameType::I);
        let data = bitstream.to_vec();
        if !data.is_empty() {
            self.muxer
                .as_mut()
                .expect("open until finished")
                .write_video(self.frames as f64 / self.fps, &data, keyframe)
                .with_context(|| format!("{}: frame {}", self.path.display(), self.frames))?;
        }
        self.frames += 1;
        Ok(())
    }

    /// Finishes the file and moves it to its path.
    pub fn finish(mut self) -> Result<()> {
        let muxer = self.muxer.take().expect("open until finished");
        muxer.finish().with_context(|| format!("cannot finish {}", self.path.display()))?;
        std::fs::rename(&self.partial, &self.path).with_context(|| format!("cannot write {}", self.path.display()))
    }
}

impl Drop for Mp4Writer {
    /// A video that was not finished (an error on the way) leaves no partial file behind.
    fn drop(&mut self) {
        if self.muxer.is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// Writes `frames` (composed frames of one size) as an MP4 at `fps`.
pub fn write_mp4(path: &Path, frames: &[RgbImage], fps: f64) -> Result<()> {
    let first = frames.first().with_context(|| format!("{}: a video needs at least one frame", path.display()))?;
    let mut writer = Mp4Writer::create(path, first.width(), first.height(), fps)?;
    for frame in frames {
        writer.push(frame)?;
    }
    writer.finish()
}
