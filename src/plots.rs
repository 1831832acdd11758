//! Plots of results: top-down trajectories of the TCP and the base.

use anyhow::Result;
use image::RgbImage;
use m4d_agents::FloorPlan;
use m4d_agents::wbc::{Phase, TrajectorySample};
use m4d_report::canvas::{PALETTE, render};
use plotters::prelude::*;

/// The series legend every plot draws: upper right, on a translucent white box.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
) -> m4d_report::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| m4d_report::ReportError::Plot(format!("plot legend: {e}")))
}

/// Axis-aligned rectangles to draw as furniture: (x0, y0, x1, y1) and a label.
pub type Furniture = [([f64; 4], String)];

/// Colour of each phase.
fn phase_colour(phase: Phase) -> RGBColor {
    match phase {
        Phase::NavA => RGBColor(31, 119, 180),
        Phase::DeskA => RGBColor(255, 127, 14),
        Phase::NavB => RGBColor(44, 160, 44),
        Phase::DeskB => RGBColor(214, 39, 40),
    }
}

/// One panel per (title, trajectory): the TCP path coloured by phase, the base path in grey
/// with heading ticks, the furniture as outlines.
pub fn trajectories(panels: &[(String, Vec<TrajectorySample>)], furniture: &Furniture) -> Result<RgbImage> {
    let columns = panels.len().clamp(1, 2) as u32;
    let rows = panels.len().div_ceil(columns as usize).max(1) as u32;
    let (width, height) = (560 * columns, 540 * rows);
    Ok(render(width, height, |root| {
        let areas = root.split_evenly((rows as usize, columns as usize));
        for ((title, samples), area) in panels.iter().zip(areas) {
            let mut chart = ChartBuilder::on(&area)
                .caption(title, ("sans-serif", 22))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d(-0.8f64..3.8f64, -0.9f64..3.7f64)?;
            chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").light_line_style(WHITE.mix(0.0)).draw()?;
            for ([x0, y0, x1, y1], label) in furniture {
                let (x0, y0, x1, y1) = (*x0, *y0, *x1, *y1);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, y0), (x1, y1)],
                    RGBColor(140, 100, 60).stroke_width(2),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (x0 + 0.03, y1 + 0.12),
                    ("sans-serif", 14),
                )))?;
            }
            chart.draw_series(LineSeries::new(
                samples.iter().map(|s| (s.base[0], s.base[1])),
                RGBColor(120, 120, 120).stroke_width(2),
            ))?;
            for s in samples.iter().step_by(15) {
                let (x, y, yaw) = (s.base[0], s.base[1], s.base[2]);
                let tip = (x + 0.18 * yaw.cos(), y + 0.18 * yaw.sin());
                chart.draw_series(std::iter::once(PathElement::new(vec![(x, y), tip], RGBColor(90, 90, 90))))?;
            }
            for phase in Phase::ALL {
                let colour = phase_colour(phase);
                let points: Vec<(f64, f64)> =
                    samples.iter().filter(|s| s.phase == phase).map(|s| (s.ee[0], s.ee[1])).collect();
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(3)))?
                    .label(phase.label())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3)));
            }
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0)], RGBColor(120, 120, 120))))?
                .label("base (heading ticks)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(120, 120, 120).stroke_width(2)));
            draw_legend(&mut chart)?;
        }
        Ok(())
    })?)
}

/// One step of an episode for [`paths`]: base pose, TCP position and task phase.
#[derive(Debug, Clone)]
pub struct PathSample {
    /// Base x, y, yaw.
    pub base: [f64; 3],
    /// TCP position.
    pub tcp: [f64; 3],
    /// Task phase, if the env has a task.
    pub phase: Option<String>,
}

impl PathSample {
    /// The sample of an observation.
    pub fn of(obs: &m4d_env::Observation, phase: Option<String>) -> Self {
        Self { base: obs.base_pose, tcp: obs.ee_pose.pos, phase }
    }
}

/// A top-down plot of one episode: its floor plan (tables, obstacles, the object's start, the
/// goal), the base path in grey with heading ticks and the TCP path coloured by task phase,
/// framed around them.
pub fn paths(title: &str, samples: &[PathSample], floor_plan: &FloorPlan) -> Result<RgbImage> {
    let (width, height) = (640u32, 600u32);
    let xs = samples.iter().flat_map(|s| [s.base[0], s.tcp[0]]).chain(floor_plan.points().map(|p| p.0));
    let ys = samples.iter().flat_map(|s| [s.base[1], s.tcp[1]]).chain(floor_plan.points().map(|p| p.1));
    let bounds = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) }
    };
    let ((x0, x1), (y0, y1)) = (bounds(&mut xs.into_iter()), bounds(&mut ys.into_iter()));
    // a square view with a margin, so that distances read the same both ways
    let half = 0.5 * (x1 - x0).max(y1 - y0) + 0.3;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut phases: Vec<&str> = Vec::new();
    for s in samples {
        if let Some(p) = s.phase.as_deref().filter(|p| !phases.contains(p)) {
            phases.push(p);
        }
    }
    Ok(render(width, height, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)?;
        chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").light_line_style(WHITE.mix(0.0)).draw()?;
        let wood = RGBColor(140, 100, 60);
        for ([x0, y0, x1, y1], label) in &floor_plan.furniture {
            chart.draw_series(std::iter::once(Rectangle::new([(*x0, *y0), (*x1, *y1)], wood.stroke_width(2))))?;
            chart.draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x0 + 0.03, *y1 + 0.1),
                ("sans-serif", 13),
            )))?;
        }
        let red = RGBColor(200, 60, 50);
        if !floor_plan.obstacles.is_empty() {
            chart
                .draw_series(
                    floor_plan
                        .obstacles
                        .iter()
                        .map(|r| Rectangle::new([(r[0], r[1]), (r[2], r[3])], red.mix(0.5).filled())),
                )?
                .label("obstacles")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], red.mix(0.5).filled()));
        }
        let green = RGBColor(30, 150, 70);
        if let Some(r) = floor_plan.goal {
            chart
                .draw_series(std::iter::once(Rectangle::new([(r[0], r[1]), (r[2], r[3])], green.stroke_width(3))))?
                .label("goal")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], green.stroke_width(2)));
        }
        let gold = RGBColor(220, 170, 20);
        if let Some([x, y]) = floor_plan.object {
            chart
                .draw_series(std::iter::once(TriangleMarker::new((x, y), 8, gold.filled())))?
                .label("object (start)")
                .legend(move |(x, y)| TriangleMarker::new((x + 6, y), 6, gold.filled()));
        }
        chart
            .draw_series(LineSeries::new(
                samples.iter().map(|s| (s.base[0], s.base[1])),
                RGBColor(120, 120, 120).stroke_width(2),
            ))?
            .label("base (heading ticks)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RGBColor(120, 120, 120).stroke_width(2)));
        for s in samples.iter().step_by(15) {
            let (x, y, yaw) = (s.base[0], s.base[1], s.base[2]);
            let tip = (x + 0.18 * yaw.cos(), y + 0.18 * yaw.sin());
            chart.draw_series(std::iter::once(PathElement::new(vec![(x, y), tip], RGBColor(90, 90, 90))))?;
        }
        let tcp_points = |phase: Option<&str>| -> Vec<(f64, f64)> {
            samples.iter().filter(|s| s.phase.as_deref() == phase).map(|s| (s.tcp[0], s.tcp[1])).collect()
        };
        let groups: Vec<(String, Vec<(f64, f64)>)> = if phases.is_empty() {
            vec![("TCP".into(), tcp_points(None))]
        } else {
            phases.iter().map(|p| (format!("TCP, {p}"), tcp_points(Some(p)))).collect()
        };
        for (k, (label, points)) in groups.into_iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(points.into_iter().map(|p| Circle::new(p, 2, colour.filled())))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3)));
        }
        draw_legend(&mut chart)?;
        Ok(())
    })?)
}

/// One controller's points of a trade-off plot: (x, y, the label of the point).
pub type ParetoCurve = (String, Vec<(f64, f64, String)>);

/// A trade-off plot: one curve per controller through its points in the given order (e.g. by
/// rising stiffness), each point labelled, `x_desc` against `y_desc`.
pub fn pareto(title: &str, x_desc: &str, y_desc: &str, curves: &[ParetoCurve]) -> Result<RgbImage> {
    let points = curves.iter().flat_map(|(_, p)| p.iter().map(|&(x, y, _)| (x, y)));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let (mx, my) = (0.08 * (x1 - x0).max(1e-3), 0.08 * (y1 - y0).max(1e-3));
    Ok(render(900, 640, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x0 - mx..x1 + mx, y0 - my..y1 + my)?;
        chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).draw()?;
        for (k, (name, points)) in curves.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let finite: Vec<_> = points.iter().filter(|(x, y, _)| x.is_finite() && y.is_finite()).collect();
            chart
                .draw_series(LineSeries::new(finite.iter().map(|&&(x, y, _)| (x, y)), colour.stroke_width(2)))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3)));
            chart.draw_series(finite.iter().map(|&&(x, y, _)| Circle::new((x, y), 4, colour.filled())))?;
            chart.draw_series(
                finite.iter().map(|(x, y, label)| Text::new(label.clone(), (*x, *y), ("sans-serif", 13).into_font())),
            )?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    })?)
}
