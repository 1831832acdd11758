//! `m4d`: the command line of m4diffuser.

mod commands;
mod malloc;
mod output;
mod plots;
mod sweep_progress;
mod teleop_window;
mod video;

use clap::{Parser, Subcommand};

/// Whole-body mobile manipulation with the simulated DARKO robot.
#[derive(Parser)]
#[command(name = "m4d", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Scenes, cameras, joints, actuators and action modes.
    Info(commands::info::Args),
    /// Render every robot camera of a scene to PNG files.
    Render(commands::render::Args),
    /// Run one episode with a simple agent and record it.
    Rollout(commands::rollout::Args),
    /// Measure stepping, rendering and controller speed and write a JSON report.
    Bench(commands::bench::Args),
    /// Training throughput of one policy config at a batch size, as a JSON line.
    BenchTrain(commands::bench_policy::TrainArgs),
    /// The four-phase whole-body control benchmark (Tables I and II).
    WbcBench(commands::wbc_bench::Args),
    /// Record demonstrations of a task (one file per episode, resumable).
    Collect(commands::collect::Args),
    /// Inspect recorded datasets.
    #[command(subcommand)]
    Dataset(commands::dataset::Command),
    /// Success and collision sweeps over tasks x agents x seeds (Table III).
    Eval(commands::eval::Args),
    /// Train a diffusion policy on a recorded dataset.
    Train(commands::train::Args),
    /// Train HoMeR's keypose policy on datasets recorded with point clouds.
    TrainKeypose(commands::train_keypose::Args),
    /// Drive the robot from a keyboard, SpaceMouse, gamepad or script and record demonstrations.
    Teleop(commands::teleop::Args),
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_env("M4D_LOG").unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    if matches!(cli.command, Command::Train(_) | Command::TrainKeypose(_) | Command::BenchTrain(_) | Command::Bench(_))
    {
        malloc::keep_freed_memory();
    }
    let result = match cli.command {
        Command::Info(args) => commands::info::run(args),
        Command::Render(args) => commands::render::run(args),
        Command::Rollout(args) => commands::rollout::run(args),
        Command::Bench(args) => commands::bench::run(args),
        Command::BenchTrain(args) => commands::bench_policy::run_train(args),
        Command::WbcBench(args) => commands::wbc_bench::run(args),
        Command::Collect(args) => commands::collect::run(args),
        Command::Dataset(command) => commands::dataset::run(command),
        Command::Eval(args) => commands::eval::run(args),
        Command::Train(args) => commands::train::run(args),
        Command::TrainKeypose(args) => commands::train_keypose::run(args),
        Command::Teleop(args) => commands::teleop::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
