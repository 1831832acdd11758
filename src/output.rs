//! Writing results: atomic files, PNG images and contact sheets.

use std::path::{Path, PathBuf};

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
    let file_name = path.file_name().with_context(|| format!("{} has no file name", path.display()))?;
    let temp: PathBuf = path.with_file_name(format!(".{}.tmp{}", file_name.to_string_lossy(), std::process::id()));
    std::fs::write(&temp, bytes).with_context(|| format!("cannot write {}", temp.display()))?;
    std::fs::rename(&temp, path).with_context(|| format!("cannot move {} to {}", temp.display(), path.display()))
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
