//! `m4d bench`: stepping overhead against bare `mj_step`, rendering throughput, controller
//! timings against the ReM-QP solve, policy chunk latency and training throughput (see
//! `bench_policy`) and policy sweeps in lockstep against one env at a time (`bench_sweep`),
//! written as a JSON report.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use m4d_controllers::benchmark::{reference_case, tick_cases};
use m4d_controllers::constraints;
use m4d_controllers::formulation::Formulation;
use m4d_controllers::kinematics::Kinematics;
use m4d_controllers::solvers::{ActiveSetSolver, ClarabelSolver};
use m4d_controllers::{Preset, QpSolver, WholeBodyController};
use m4d_env::{Action, Env, EnvConfig, JointVelocityAction, Physics, VisualProfile};
use serde::Serialize;

use crate::output;

/// Arguments of `m4d bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write the JSON report.
    #[arg(long, default_value = "out/bench.json")]
    pub out: PathBuf,
    /// Fewer repetitions (for smoke tests; the numbers are noisier).
    #[arg(long)]
    pub quick: bool,
    /// Image sizes of the rendering benchmark.
    #[arg(long, value_delimiter = ',', default_value = "96,128,224")]
    pub sizes: Vec<usize>,
    /// Folder of policy configs whose chunk latency and training throughput are measured.
    #[arg(long, default_value = "configs")]
    pub policy_configs: PathBuf,
}

#[derive(Serialize)]
struct StepReport {
    rounds: usize,
    env_steps_per_round: usize,
    physics_steps_per_env_step: usize,
    env_step_us_median: f64,
    bare_mj_steps_us_median: f64,
    overhead_ratio_median: f64,
    overhead_percent: f64,
}

#[derive(Serialize)]
struct RenderReport {
    profile: &'static str,
    size: usize,
    cameras: usize,
    sets: usize,
    sets_per_second: f64,
    ms_per_set: f64,
}

#[derive(Serialize)]
struct TimingReport {
    name: String,
    median_us: f64,
    ratio_to_rem_qp_solve: f64,
}

#[derive(Serialize)]
struct Report {
    cpus: usize,
    gl_backend: String,
    env_step: StepReport,
    render: Vec<RenderReport>,
    controller: Vec<TimingReport>,
    policy: Vec<super::bench_policy::PolicyReport>,
    sweeps: Vec<super::bench_sweep::SweepReport>,
}

/// Median time of `f` in microseconds over `n` calls (after a warm-up).
fn median_us(n: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..n / 10 + 1 {
        f();
    }
    let mut times: Vec<f64> = (0..n)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    median(&mut times)
}

/// Build + solve of the reduced (ReM-QP) and slack problems with both solvers, and full control
/// ticks, on the reference case, each as a ratio to the ReM-QP build + solve.
fn bench_controller(quick: bool) -> Vec<TimingReport> {
    let n = if quick { 200 } else { 5000 };
    let (q, goal) = reference_case();
    let controller = WholeBodyController::from_preset(Preset::RemQp);
    let state = controller.kinematics().state(&q);
    let servo = controller.config().servo.servo(&state.ee, &goal);
    let cost = controller.cost_terms(&q, &state, servo.spatial_error);
    let limits = constraints::build(&controller.config().constraints, &q, &[]);
    let mut rows: Vec<(String, f64)> = Vec::new();
    for (name, formulation) in
        [("reduced", Formulation::Reduced), ("slack", Formulation::Holistic { slack_bound: Some(10.0) })]
    {
        let mut active_set = ActiveSetSolver::default();
        rows.push((
            format!("{name} QP build + solve, active set"),
            median_us(n, || {
                std::hint::black_box(active_set.solve(&formulation.build(
                    &state.jacobian,
                    &servo.twist,
                    &cost,
                    &limits,
                )));
            }),
        ));
        let mut clarabel = ClarabelSolver::default();
        rows.push((
            format!("{name} QP build + solve, Clarabel"),
            median_us(n / 10 + 1, || {
                std::hint::black_box(clarabel.solve(&formulation.build(&state.jacobian, &servo.twist, &cost, &limits)));
            }),
        ));
    }
    let ticks: Vec<(String, WholeBodyController)> = tick_cases()
        .into_iter()
        .map(|(name, config)| {
            (format!("control tick, {name}"), WholeBodyController::new(config).expect("benchmark configs are valid"))
        })
        .collect();
    for (name, mut controller) in ticks {
        rows.push((
            name,
            median_us(n, || {
                std::hint::black_box(controller.tick_to_goal(&q, &goal, &[]));
            }),
        ));
    }
    let reference = rows[0].1;
    rows.into_iter()
        .map(|(name, median_us)| TimingReport { ratio_to_rem_qp_solve: median_us / reference, name, median_us })
        .collect()
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// `Env::step` without rendering against the `mj_step` calls it makes, alternating rounds on
/// two copies of the same scene started from the same state.
fn bench_step(quick: bool) -> Result<StepReport> {
    let config = EnvConfig { render: false, ..EnvConfig::default() };
    let mut env = Env::new(config.clone())?;
    let source = config.model_source();
    let mut bare = Physics::new(source.load()?, &source.display_name())?;
    let (rounds, per_round) = if quick { (3, 20) } else { (15, 100) };
    let substeps = env.physics_steps_per_env_step();
    let action = Action::JointVelocity(JointVelocityAction { gripper: 1.0, ..Default::default() });
    let (mut env_times, mut bare_times, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..=rounds {
        env.reset(round as u64)?;
        bare.restore(&env.physics().snapshot())?;
        let start = Instant::now();
        for _ in 0..per_round {
            env.step(&action)?;
        }
        let env_time = start.elapsed().as_secs_f64();
        let start = Instant::now();
        bare.step(per_round * substeps);
        let bare_time = start.elapsed().as_secs_f64();
        if round > 0 {
            env_times.push(env_time / per_round as f64 * 1e6);
            bare_times.push(bare_time / per_round as f64 * 1e6);
            ratios.push(env_time / bare_time);
        }
    }
    let ratio = median(&mut ratios);
    Ok(StepReport {
        rounds,
        env_steps_per_round: per_round,
        physics_steps_per_env_step: substeps,
        env_step_us_median: median(&mut env_times),
        bare_mj_steps_us_median: median(&mut bare_times),
        overhead_ratio_median: ratio,
        overhead_percent: (ratio - 1.0) * 100.0,
    })
}

/// Three-camera sets per second at one size and profile.
fn bench_render(profile: VisualProfile, size: usize, quick: bool) -> Result<(RenderReport, String)> {
    let config = EnvConfig { image_width: size, image_height: size, profile, ..EnvConfig::default() };
    let cameras = config.cameras.len();
    let mut env = Env::new(config)?;
    env.reset(0)?;
    for _ in 0..3 {
        env.render()?;
    }
    let budget = if quick { 0.3 } else { 2.0 };
    let start = Instant::now();
    let mut sets = 0;
    while start.elapsed().as_secs_f64() < budget || sets < 5 {
        env.render()?;
        sets += 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    let backend = env.gl_backend().map(|b| b.name().to_owned()).unwrap_or_default();
    Ok((
        RenderReport {
            profile: profile.name(),
            size,
            cameras,
            sets,
            sets_per_second: sets as f64 / seconds,
            ms_per_set: seconds * 1e3 / sets as f64,
        },
        backend,
    ))
}

/// Runs `m4d bench`.
pub fn run(args: Args) -> Result<()> {
    // every argument is checked before the measurements start
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        output::ensure_dir(parent)?;
    }
    if args.out.is_dir() {
        anyhow::bail!("--out {} is a folder; expected the path of the JSON report", args.out.display());
    }
    let mut configs: Vec<PathBuf> = std::fs::read_dir(&args.policy_configs)
        .map_err(|e| anyhow::anyhow!("--policy-configs: cannot list {}: {e}", args.policy_configs.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json" || e == "toml"))
        .collect();
    configs.sort();
    for path in &configs {
        m4d_policy::DiffusionConfig::load(path).map_err(|e| anyhow::anyhow!("--policy-configs: {e}"))?;
    }
    if let Some(size) = args.sizes.iter().find(|s| **s == 0) {
        anyhow::bail!("--sizes {size}: expected positive image sizes");
    }
    let env_step = bench_step(args.quick)?;
    println!(
        "Env::step (no rendering): {:.1} us vs {} bare mj_step calls {:.1} us: ratio {:.3} ({:+.1} %)",
        env_step.env_step_us_median,
        env_step.physics_steps_per_env_step,
        env_step.bare_mj_steps_us_median,
        env_step.overhead_ratio_median,
        env_step.overhead_percent
    );
    let mut render = Vec::new();
    let mut gl_backend = String::new();
    for profile in VisualProfile::ALL {
        for &size in &args.sizes {
            let (report, backend) = bench_render(profile, size, args.quick)?;
            println!(
                "render {:>7} {:>3} px: {:>6.1} three-camera sets/s ({:.1} ms/set)",
                report.profile, size, report.sets_per_second, report.ms_per_set
            );
            render.push(report);
            gl_backend = backend;
        }
    }
    let controller = bench_controller(args.quick);
    for row in &controller {
        println!("{:<55} {:>8.2} us  ({:.2}x the ReM-QP solve)", row.name, row.median_us, row.ratio_to_rem_qp_solve);
    }
    let mut policy = Vec::new();
    for path in configs {
        let row = super::bench_policy::bench_config(&path, args.quick)?;
        println!(
            "policy {:<22} chunk (DDIM {}, {} views) {:>6.1} ms ({:.2}x the {:.0} ms target), training {:>6.1} samples/s on {} threads",
            row.config,
            row.inference_steps,
            row.views,
            row.chunk_ms_median,
            row.ratio_to_target,
            super::bench_policy::CHUNK_TARGET_MS,
            row.train_samples_per_second,
            row.threads
        );
        policy.push(row);
    }
    let sweeps = super::bench_sweep::bench_sweeps(args.quick)?;
    for row in &sweeps {
        println!(
            "sweep {:<15} pick-place-easy, {:>2} envs in lockstep: {:>5.1} episodes/min on one thread ({:.2}x one env at a time{})",
            row.agent,
            row.envs_per_job,
            row.episodes_per_minute,
            row.ratio_to_one_env,
            if row.same_records { ", the same records" } else { ", RECORDS DIFFER" }
        );
    }
    let report = Report {
        cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        gl_backend,
        env_step,
        render,
        controller,
        policy,
        sweeps,
    };
    output::write_json(&args.out, &report)?;
    println!("{}", args.out.display());
    Ok(())
}
