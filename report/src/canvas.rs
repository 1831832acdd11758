//! The drawing surface every plot of the project uses, and its colours.

use image::RgbImage;
use plotters::prelude::*;

use crate::error::{ReportError, Result};

/// The colours of the plots' series, in order (the first six of matplotlib's tab10).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A drawing area on the pixels of a plot.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// A white `width x height` image with what `draw` puts on it.
pub fn render(width: u32, height: u32, draw: impl for<'a> FnOnce(&Area<'a>) -> Result<()>) -> Result<RgbImage> {
    let mut pixels = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    RgbImage::from_raw(width, height, pixels)
        .ok_or_else(|| ReportError::Plot(format!("plot buffer of {width}x{height}")))
}
