//! `m4d wbc-bench`: the four-phase whole-body control benchmark (the paper's Tables I and II)
//! over several seeds and controllers, in parallel worker threads.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use m4d_agents::wbc::{MOTION_FILTER, Phase, WbcEpisode, WbcOptions, run_with_controller};
use m4d_controllers::{ControllerConfig, Preset};
use m4d_env::{ModelSource, ObjectKind, Physics, SceneId};
use serde::Serialize;

use crate::{output, plots};

/// Arguments of `m4d wbc-bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Controller presets, comma separated (default: the paper's four; diff-ik: HoMeR's
    /// differential IK).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "baseline,elim-slacks,baseline-icn,rem-qp",
        value_parser = super::choices::controllers()
    )]
    pub controllers: Vec<Preset>,
    /// Number of seeds (episodes per controller), seeds 0..N.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Task-weight stiffnesses to sweep, comma separated (e.g. 1,2,3,5,10): every controller
    /// runs at each, and pareto.png plots total time against jerk. Default: each preset's own
    /// (1 for the holistic presets, 10 for the reduced ones).
    #[arg(long, value_delimiter = ',')]
    pub stiffness: Vec<f64>,
    /// Worker threads (default: the number of CPUs).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Object to move.
    #[arg(long, default_value = "banana", value_parser = super::choices::objects())]
    pub object: ObjectKind,
    /// Render the cameras of each controller's seed-0 episode every this many control ticks
    /// (100 Hz) into frames/ and a contact sheet.
    #[arg(long)]
    pub frames_every: Option<usize>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Mean and sample standard deviation.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Spread {
    mean: f64,
    std: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self { mean: f64::NAN, std: f64::NAN };
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var =
            if values.len() > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        Self { mean, std: var.sqrt() }
    }

    fn cell(&self, digits: usize) -> String {
        if self.mean.is_nan() { "n/a".into() } else { format!("{:.*} ± {:.*}", digits, self.mean, digits, self.std) }
    }
}

/// A controller preset at a task-weight stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Variant {
    preset: Preset,
    stiffness: f64,
}

impl Variant {
    /// The row label: the preset's, with the stiffness when a sweep varies it.
    fn label(&self, sweep: bool) -> String {
        if sweep { format!("{} k={}", self.preset.label(), self.stiffness) } else { self.preset.label().to_owned() }
    }
}

/// Aggregates of one controller over its successful episodes.
#[derive(Debug, Clone, Serialize)]
struct Summary {
    preset: &'static str,
    stiffness: f64,
    label: String,
    episodes: usize,
    successes: usize,
    collided: usize,
    acc_rms: Spread,
    jerk_rms: Spread,
    jerk_squared_integral: Spread,
    acc_rms_raw: Spread,
    jerk_rms_raw: Spread,
    phase_jerk_rms: Vec<Spread>,
    total_time: Spread,
    phase_times: Vec<Spread>,
    icn_mean: Spread,
    icn_min: Spread,
    solve_us_mean: Spread,
    solve_us_max: f64,
    qp_failures: usize,
    acceleration_relaxed: usize,
}

fn summarise(variant: Variant, label: String, episodes: &[&WbcEpisode]) -> Summary {
    let ok: Vec<_> = episodes.iter().filter(|e| e.metrics.success).collect();
    let spread = |f: &dyn Fn(&WbcEpisode) -> f64| Spread::of(&ok.iter().map(|e| f(e)).collect::<Vec<_>>());
    Summary {
        preset: variant.preset.name(),
        stiffness: variant.stiffness,
        label,
        episodes: episodes.len(),
        successes: ok.len(),
        collided: episodes.iter().filter(|e| e.metrics.collided).count(),
        acc_rms: spread(&|e| e.metrics.motion.overall.acc_rms),
        jerk_rms: spread(&|e| e.metrics.motion.overall.jerk_rms),
        jerk_squared_integral: spread(&|e| e.metrics.motion.overall.jerk_squared_integral),
        acc_rms_raw: spread(&|e| e.metrics.motion.overall.acc_rms_raw),
        jerk_rms_raw: spread(&|e| e.metrics.motion.overall.jerk_rms_raw),
        phase_jerk_rms: Phase::ALL.iter().map(|p| spread(&|e| e.metrics.motion.phases[p.index()].jerk_rms)).collect(),
        total_time: spread(&|e| e.metrics.total_time),
        phase_times: Phase::ALL.iter().map(|p| spread(&|e| e.metrics.phase_times[p.index()])).collect(),
        icn_mean: spread(&|e| e.metrics.icn_mean),
        icn_min: spread(&|e| e.metrics.icn_min),
        solve_us_mean: Spread::of(&episodes.iter().map(|e| e.metrics.solve_us_mean).collect::<Vec<_>>()),
        solve_us_max: episodes.iter().map(|e| e.metrics.solve_us_max).fold(0.0, f64::max),
        qp_failures: episodes.iter().map(|e| e.metrics.qp_failures).sum(),
        acceleration_relaxed: episodes.iter().map(|e| e.metrics.acceleration_relaxed).sum(),
    }
}

/// The paper's Table I and II values (their simulator), for side-by-side reading.
const PAPER_TABLE1: [(&str, f64, f64, f64); 4] = [
    ("Baseline", 0.151, 4.61, 146.67),
    ("Elim. Slacks", 0.184, 9.47, 83.86),
    ("Baseline+ICN", 0.055, 1.58, 128.57),
    ("Ours (ReM-QP)", 0.087, 2.98, 105.87),
];
const PAPER_TABLE2: [[f64; 4]; 4] = [
    [58.59, 23.06, 36.21, 30.15],
    [9.15, 6.60, 8.65, 7.33],
    [59.06, 41.85, 67.64, 47.00],
    [19.87, 12.17, 16.07, 21.40],
];

/// How the motion metrics were measured, for the tables' readers.
fn metric_note() -> String {
    let (order, cutoff) = MOTION_FILTER;
    format!(
        "EE acceleration and jerk: the TCP position sampled at every control tick (100 Hz), low-passed by a \
         zero-phase (forward-backward) {order}th-order Butterworth filter at {cutoff} Hz, then second and third \
         backward differences; RMS of their norms over the episode, and the integral of the squared jerk. \
         The raw columns are the same from the unfiltered samples.\n"
    )
}

fn table1(summaries: &[Summary], seeds: u64) -> String {
    let mut md = format!(
        "# Table I: overall performance across controllers ({seeds} seeds, mean ± std over successful episodes)\n\n"
    );
    md += &metric_note();
    md += "\n| Method | EE Acc. RMS (m/s²) ↓ | EE Jerk RMS (m/s³) ↓ | Total Time (s) ↓ | Success | Mean ICN ↑ | ∫ jerk² dt (m²/s⁵) | raw Acc. RMS | raw Jerk RMS | QP solve (µs) | accel. bounds relaxed |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for s in summaries {
        md += &format!(
            "| {} | {} | {} | {} | {}/{} | {} | {} | {} | {} | {:.1} (max {:.0}) | {} |\n",
            s.label,
            s.acc_rms.cell(3),
            s.jerk_rms.cell(2),
            s.total_time.cell(2),
            s.successes,
            s.episodes,
            s.icn_mean.cell(3),
            s.jerk_squared_integral.cell(0),
            s.acc_rms_raw.cell(3),
            s.jerk_rms_raw.cell(2),
            s.solve_us_mean.mean,
            s.solve_us_max,
            s.acceleration_relaxed,
        );
    }
    md += "\nThe paper's Table I, for comparison (their simulator and robot, not this one):\n\n| Method | EE Acc. RMS (m/s²) | EE Jerk RMS (m/s³) | Total Time (s) |\n|---|---|---|---|\n";
    for (label, acc, jerk, time) in PAPER_TABLE1 {
        md += &format!("| {label} | {acc:.3} | {jerk:.2} | {time:.2} |\n");
    }
    md
}

/// A markdown table with a row per phase and a column per controller of `value`.
fn phase_table(summaries: &[Summary], value: impl Fn(&Summary, usize) -> String) -> String {
    let mut md = "| Phase |".to_owned();
    for s in summaries {
        md += &format!(" {} |", s.label);
    }
    md += "\n|---|";
    md += &"---|".repeat(summaries.len());
    md += "\n";
    for phase in Phase::ALL {
        md += &format!("| {} |", phase.label());
        for s in summaries {
            md += &format!(" {} |", value(s, phase.index()));
        }
        md += "\n";
    }
    md
}

fn table2(summaries: &[Summary], seeds: u64) -> String {
    let mut md =
        format!("# Table II: per-phase execution time (s), {seeds} seeds, mean ± std over successful episodes\n\n");
    md += &phase_table(summaries, |s, k| s.phase_times[k].cell(2));
    md += "| Total |";
    for s in summaries {
        md += &format!(" {} |", s.total_time.cell(2));
    }
    md += "\n\nFiltered EE jerk RMS per phase (m/s³):\n\n";
    md += &phase_table(summaries, |s, k| s.phase_jerk_rms[k].cell(2));
    md += "\n";
    md += &metric_note();
    md += "\nThe paper's Table II (Baseline, Elim. Slacks, Baseline+ICN, Ours):\n\n| Phase | Baseline | Elim. Slacks | Baseline+ICN | Ours (ReM-QP) |\n|---|---|---|---|---|\n";
    for (phase, row) in Phase::ALL.iter().zip(PAPER_TABLE2) {
        md += &format!("| {} | {:.2} | {:.2} | {:.2} | {:.2} |\n", phase.label(), row[0], row[1], row[2], row[3]);
    }
    md
}

/// The two-table scene's furniture for the plots, read from its model: the table tops
/// (`table_a_surface` is labelled "Table A") and the container where the model stands it.
fn two_table_furniture() -> Result<Vec<([f64; 4], String)>> {
    let source = ModelSource::Embedded(SceneId::TwoTable);
    let physics = Physics::new(source.load()?, &source.display_name())?;
    let mut furniture: Vec<_> = physics
        .scene()
        .surfaces
        .iter()
        .map(|s| {
            let table = s.name.trim_end_matches("_surface").trim_start_matches("table_").to_uppercase();
            (s.extent, format!("Table {table}"))
        })
        .collect();
    let container = physics.scene().site("container_inside")?;
    let ([x, y, _], [hx, hy, _]) = (physics.data().site_xpos()[container], physics.model().site_size()[container]);
    furniture.push(([x - hx, y - hy, x + hx, y + hy], String::new()));
    Ok(furniture)
}

#[derive(Serialize)]
struct Results<'a> {
    seeds: u64,
    options: &'a WbcOptions,
    summaries: &'a [Summary],
    episodes: Vec<EpisodeRecord<'a>>,
}

#[derive(Serialize)]
struct EpisodeRecord<'a> {
    preset: &'static str,
    stiffness: f64,
    seed: u64,
    metrics: &'a m4d_agents::wbc::EpisodeMetrics,
}

/// Writes camera frames as PNG files and a contact sheet into `dir`.
fn write_frames(dir: &std::path::Path, frames: &[Vec<m4d_env::CameraImage>]) -> Result<()> {
    output::ensure_dir(dir)?;
    let mut sheet = Vec::with_capacity(frames.len());
    for (k, set) in frames.iter().enumerate() {
        let images = set.iter().map(output::to_rgb_image).collect::<Result<Vec<_>>>()?;
        for (image, camera) in images.iter().zip(set) {
            output::write_png(&dir.join(format!("{k:04}_{}.png", camera.camera)), image)?;
        }
        sheet.push(images);
    }
    if let Some(image) = output::contact_sheet(&sheet, 8) {
        output::write_png(&dir.join("contact_sheet.png"), &image)?;
    }
    Ok(())
}

/// Runs every (variant, seed) pair on `jobs` worker threads; seed 0 runs with `framed`
/// options. Results come back in the order of `variants`, then seeds.
fn run_all(
    variants: &[Variant],
    seeds: u64,
    jobs: usize,
    options: &WbcOptions,
    framed: &WbcOptions,
    progress: &ProgressBar,
) -> Result<Vec<(Variant, WbcEpisode)>> {
    let work: Vec<(Variant, u64)> = variants.iter().flat_map(|v| (0..seeds).map(move |s| (*v, s))).collect();
    let results = Mutex::new((0..work.len()).map(|_| None).collect::<Vec<Option<Result<WbcEpisode>>>>());
    m4d_agents::workers::run_jobs(
        work.len(),
        jobs,
        "wbc-bench",
        || Ok(()),
        |(), index| {
            let (variant, seed) = work[index];
            let chosen = if seed == 0 { framed } else { options };
            let Variant { preset, stiffness } = variant;
            let config = ControllerConfig::preset_with_stiffness(preset, stiffness);
            let outcome = run_with_controller(preset, config, seed, chosen)
                .with_context(|| format!("{} k={stiffness} seed {seed}", preset.name()));
            // a failed episode is kept as its outcome, for the caller to report
            results.lock().expect("no worker panics while holding the lock")[index] = Some(outcome);
            progress.inc(1);
            Ok(())
        },
    )?;
    let episodes = results.into_inner().expect("workers finished");
    work.iter().zip(episodes).map(|(&(variant, _), r)| r.expect("every item ran").map(|e| (variant, e))).collect()
}

/// Total time against filtered jerk, one curve per preset through its stiffnesses.
fn pareto_plot(presets: &[Preset], summaries: &[Summary]) -> Result<image::RgbImage> {
    let curves: Vec<plots::ParetoCurve> = presets
        .iter()
        .map(|p| {
            let points = summaries
                .iter()
                .filter(|s| s.preset == p.name())
                .map(|s| (s.total_time.mean, s.jerk_rms.mean, format!(" k={}", s.stiffness)))
                .collect();
            (p.label().to_owned(), points)
        })
        .collect();
    plots::pareto(
        "Task time against smoothness, by task-weight stiffness k",
        "total time (s)",
        "filtered EE jerk RMS (m/s³)",
        &curves,
    )
}

/// Runs `m4d wbc-bench`.
pub fn run(args: Args) -> Result<()> {
    let presets = &args.controllers;
    if presets.is_empty() || args.seeds == 0 {
        bail!("--controllers and --seeds must name at least one controller and one seed");
    }
    if let Some(k) = args.stiffness.iter().find(|k| !(**k > 0.0 && k.is_finite())) {
        bail!("--stiffness {k}: expected positive, finite stiffnesses");
    }
    let sweep = !args.stiffness.is_empty();
    let variants: Vec<Variant> = presets
        .iter()
        .flat_map(|&preset| {
            let ks = if sweep { args.stiffness.clone() } else { vec![preset.default_stiffness()] };
            ks.into_iter().map(move |stiffness| Variant { preset, stiffness })
        })
        .collect();
    let options = WbcOptions { object: args.object, ..WbcOptions::default() };
    let framed = WbcOptions { frame_every: args.frames_every, ..options.clone() };
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    output::ensure_dir(&args.out)?;
    let total = variants.len() as u64 * args.seeds;
    let progress = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes  {elapsed_precise} (eta {eta})")
            .expect("valid template"),
    );
    let episodes = run_all(&variants, args.seeds, jobs, &options, &framed, &progress)?;
    progress.finish_and_clear();
    for (variant, episode) in episodes.iter().filter(|(_, e)| !e.frames.is_empty()) {
        let name = if sweep {
            format!("{}-k{}", variant.preset.name(), variant.stiffness)
        } else {
            variant.preset.name().into()
        };
        write_frames(&args.out.join("frames").join(name), &episode.frames)?;
    }

    let summaries: Vec<Summary> = variants
        .iter()
        .map(|v| {
            let own: Vec<_> = episodes.iter().filter(|(w, _)| w == v).map(|(_, e)| e).collect();
            summarise(*v, v.label(sweep), &own)
        })
        .collect();
    let records = episodes
        .iter()
        .map(|(v, e)| EpisodeRecord {
            preset: e.preset.name(),
            stiffness: v.stiffness,
            seed: e.seed,
            metrics: &e.metrics,
        })
        .collect();
    output::write_json(
        &args.out.join("results.json"),
        &Results { seeds: args.seeds, options: &options, summaries: &summaries, episodes: records },
    )?;
    let (t1, t2) = (table1(&summaries, args.seeds), table2(&summaries, args.seeds));
    output::write_atomic(&args.out.join("table1.md"), t1.as_bytes())?;
    output::write_atomic(&args.out.join("table2.md"), t2.as_bytes())?;
    let panels: Vec<(String, Vec<_>)> = episodes
        .iter()
        .filter(|(v, e)| {
            e.seed == 0 && (!sweep || v.stiffness == v.preset.default_stiffness() || args.stiffness.len() == 1)
        })
        .map(|(v, e)| (format!("{} (seed 0)", v.label(sweep)), e.trajectory.clone()))
        .collect();
    output::write_png(&args.out.join("trajectories.png"), &plots::trajectories(&panels, &two_table_furniture()?)?)?;
    let mut written = "results.json, table1.md, table2.md, trajectories.png".to_owned();
    if sweep {
        output::write_png(&args.out.join("pareto.png"), &pareto_plot(presets, &summaries)?)?;
        written += ", pareto.png";
    }
    for (v, e) in episodes.iter().filter(|(_, e)| !e.metrics.success) {
        eprintln!(
            "{} k={} seed {} failed: {}",
            v.preset.name(),
            v.stiffness,
            e.seed,
            e.metrics.failure.as_deref().unwrap_or("?")
        );
    }
    println!("{t1}\n{t2}");
    println!("wrote {}/{{{written}}}", args.out.display());
    Ok(())
}
