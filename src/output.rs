//! Writing results: atomic files, PNG images and contact sheets.

use std::path::Path;

use anyhow::{Context, Result};
use image::{RgbImage, imageops};
use m4d_env::CameraImage;

/// Creates `dir` (and parents) if needed.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder {}", dir.display()))
}

/// Writes `bytes` to `path` through a temporary file and a rename, so that a reader never sees
/// a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(m4d_policy::atomic::write_atomic(path, bytes)?)
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    write_atomic(path, text.as_bytes())
}

/// The image as an `image` buffer.
pub fn to_rgb_image(image: &CameraImage) -> Result<RgbImage> {
    RgbImage::from_raw(image.width as u32, image.height as u32, image.rgb.clone()).with_context(|| {
        format!(
            "camera '{}' image has {} bytes, expected {}",
            image.camera,
            image.rgb.len(),
            image.width * image.height * 3
        )
    })
}

/// Encodes an image as PNG and writes it atomically.
pub fn write_png(path: &Path, image: &RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .with_context(|| format!("cannot encode {}", path.display()))?;
    write_atomic(path, &bytes)
}

/// A grid of frames: one row per frame, one column per camera, at most `max_rows` rows
/// sampled evenly from the sequence.
pub fn contact_sheet(frames: &[Vec<RgbImage>], max_rows: usize) -> Option<RgbImage> {
    let first = frames.first()?.first()?;
    let (w, h) = first.dimensions();
    let columns = frames[0].len() as u32;
    let rows = frames.len().min(max_rows.max(1));
    let gap = 2;
    let mut sheet =
        RgbImage::from_pixel(columns * (w + gap) - gap, rows as u32 * (h + gap) - gap, image::Rgb([255, 255, 255]));
    for row in 0..rows {
        let index = if rows > 1 { row * (frames.len() - 1) / (rows - 1) } else { 0 };
        for (column, image) in frames[index].iter().enumerate() {
            imageops::replace(&mut sheet, image, (column as u32 * (w + gap)) as i64, (row as u32 * (h + gap)) as i64);
        }
    }
    Some(sheet)
}

/// The cameras of one moment side by side.
pub fn side_by_side(images: &[CameraImage]) -> Result<RgbImage> {
    let width: u32 = images.iter().map(|i| i.width as u32).sum();
    let height = images.iter().map(|i| i.height as u32).max().unwrap_or(0);
    let mut canvas = RgbImage::new(width.max(1), height.max(1));
    let mut x = 0;
    for image in images {
        imageops::replace(&mut canvas, &to_rgb_image(image)?, x, 0);
        x += image.width as i64;
    }
    Ok(canvas)
}

/// Writes the frames (each the cameras of one moment, side by side) as an animated GIF at
/// two frames a second, atomically.
pub fn write_gif(path: &Path, frames: &[Vec<CameraImage>]) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let mut bytes = Vec::new();
    {
        let mut encoder = GifEncoder::new_with_speed(&mut bytes, 10);
        encoder.set_repeat(Repeat::Infinite)?;
        for frame in frames {
            let rgba = image::DynamicImage::ImageRgb8(side_by_side(frame)?).into_rgba8();
            encoder.encode_frame(image::Frame::from_parts(rgba, 0, 0, image::Delay::from_numer_denom_ms(500, 1)))?;
        }
    }
    write_atomic(path, &bytes)
}
