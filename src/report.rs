//! Sweep reports: the success and collision table in the layout of the paper's Table III and
//! a bar plot of it.

use anyhow::Result;
use image::RgbImage;
use m4d_env::TaskId;
use plotters::prelude::*;

use m4d_agents::sweep::EpisodeRecord;

/// Success and collision rates of one agent on one task.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Rates {
    /// Episodes counted.
    pub episodes: usize,
    /// Success rate (%).
    pub success: f64,
    /// Collision rate (%).
    pub collision: f64,
}

/// The rates of `agent` on `task` among `records` (None when it has no episodes there).
pub fn rates(records: &[EpisodeRecord], task: TaskId, agent: &str) -> Option<Rates> {
    let of: Vec<&EpisodeRecord> = records.iter().filter(|r| r.task == task.name() && r.agent == agent).collect();
    if of.is_empty() {
        return None;
    }
    let percent = |n: usize| 100.0 * n as f64 / of.len() as f64;
    Some(Rates {
        episodes: of.len(),
        success: percent(of.iter().filter(|r| r.outcome.success).count()),
        collision: percent(of.iter().filter(|r| r.outcome.collided).count()),
    })
}

/// The mean rates of `agent` over the tasks it has episodes on (Table III's Average row).
pub fn average(records: &[EpisodeRecord], tasks: &[TaskId], agent: &str) -> Option<Rates> {
    let all: Vec<Rates> = tasks.iter().filter_map(|&t| rates(records, t, agent)).collect();
    if all.is_empty() {
        return None;
    }
    let n = all.len() as f64;
    Some(Rates {
        episodes: all.iter().map(|r| r.episodes).sum(),
        success: all.iter().map(|r| r.success).sum::<f64>() / n,
        collision: all.iter().map(|r| r.collision).sum::<f64>() / n,
    })
}

/// The markdown table: one row per task and the average, a success and a collision column
/// per agent.
pub fn table(records: &[EpisodeRecord], tasks: &[TaskId], agents: &[&str]) -> String {
    let mut out = String::from("| Task |");
    for agent in agents {
        out += &format!(" {agent} Success (%) | {agent} Coll. (%) |");
    }
    out += "\n|---|";
    out += &"---:|---:|".repeat(agents.len());
    out += "\n";
    let cell = |r: Option<Rates>| match r {
        Some(r) => format!(" {:.1} | {:.1} |", r.success, r.collision),
        None => " - | - |".to_owned(),
    };
    for &task in tasks {
        out += &format!("| {} |", task.label());
        for agent in agents {
            out += &cell(rates(records, task, agent));
        }
        out += "\n";
    }
    out += "| **Average** |";
    for agent in agents {
        out += &cell(average(records, tasks, agent));
    }
    out += "\n";
    out
}

/// Grouped bars of success rate per task, one colour per agent, with the collision rate as a
/// hatched lower part.
pub fn bar_plot(records: &[EpisodeRecord], tasks: &[TaskId], agents: &[&str]) -> Result<RgbImage> {
    let (width, height) = (220 * tasks.len().max(1) as u32 + 120, 480u32);
    crate::plots::render(width, height, |root| {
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
            let colour = crate::plots::PALETTE[a % crate::plots::PALETTE.len()];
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
