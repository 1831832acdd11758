//! The bar plot of a sweep's success and collision rates.

use image::RgbImage;
use m4d_agents::sweep::EpisodeRecord;
use m4d_env::TaskId;
use plotters::prelude::*;

use crate::canvas::{PALETTE, render};
use crate::error::Result;
use crate::rates::{Rates, rates};

/// Grouped bars of success rate per task, one colour per agent, with the collision rate as a
/// hatched lower part.
pub fn bar_plot(records: &[EpisodeRecord], tasks: &[TaskId], agents: &[&str]) -> Result<RgbImage> {
    let (width, height) = (220 * tasks.len().max(1) as u32 + 120, 480u32);
    render(width, height, |root| {
        let groups = tasks.len() as f64;
        let mut chart = ChartBuilder::on(root)
            .caption("Success (solid) and collision (light) rate per task", ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..groups, 0.0..100.0)?;
        let labels: Vec<&str> = tasks.iter().map(|t| t.label()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(tasks.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 1e-6 {
                    labels.get(k).map_or(String::new(), |l| l.to_string())
                } else {
                    String::new()
                }
            })
            .y_desc("%")
            .draw()?;
        let slot = 0.8 / agents.len().max(1) as f64;
        for (a, agent) in agents.iter().enumerate() {
            let colour = PALETTE[a % PALETTE.len()];
            let bars: Vec<(f64, Rates)> = tasks
                .iter()
                .enumerate()
                .filter_map(|(k, &t)| rates(records, t, agent).map(|r| (k as f64, r)))
                .collect();
            chart
                .draw_series(bars.iter().map(|&(k, r)| {
                    let x0 = k + 0.1 + a as f64 * slot;
                    Rectangle::new([(x0, 0.0), (x0 + slot * 0.9, r.success)], colour.filled())
                }))?
                .label(agent.to_string())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
            chart.draw_series(bars.iter().map(|&(k, r)| {
                let x0 = k + 0.1 + a as f64 * slot + slot * 0.2;
                Rectangle::new([(x0, 0.0), (x0 + slot * 0.5, r.collision)], colour.mix(0.35).filled())
            }))?;
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        Ok(())
    })
}
