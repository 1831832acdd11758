//! `m4d info`: what the shipped scenes contain and how the robot is driven.

use anyhow::Result;
use m4d_env::summary::SceneSummary;
use m4d_env::{ActionMode, ObjectKind, SceneId, TaskId, VisualProfile};
use serde::Serialize;

/// Arguments of `m4d info`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Mode {
    name: &'static str,
    layout: &'static str,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// A registered task.
#[derive(Serialize)]
struct TaskEntry {
    name: &'static str,
    label: &'static str,
    scene: &'static str,
    time_limit_s: f64,
    table_iii: bool,
}

#[derive(Serialize)]
struct Report {
    version: &'static str,
    /// [`m4d_policy::INFERENCE_VERSION`]: sweeps of a checkpoint agree within it.
    policy_inference: u32,
    scenes: Vec<SceneSummary>,
    tasks: Vec<TaskEntry>,
    action_modes: Vec<Mode>,
    objects: Vec<&'static str>,
    visual_profiles: Vec<&'static str>,
    gl_backends: Vec<&'static str>,
}

/// Runs `m4d info`.
pub fn run(args: Args) -> Result<()> {
    let scenes = SceneId::ALL.iter().map(|s| SceneSummary::of(*s)).collect::<Result<Vec<_>, _>>()?;
    let action_modes = ActionMode::ALL
        .iter()
        .map(|mode| {
            let (lower, upper) = mode.bounds();
            Mode { name: mode.name(), layout: mode.layout(), lower, upper }
        })
        .collect();
    let tasks = TaskId::ALL
        .iter()
        .map(|task| TaskEntry {
            name: task.name(),
            label: task.label(),
            scene: task.scene().name(),
            time_limit_s: task.time_limit(),
            table_iii: task.rules().in_table_iii(),
        })
        .collect();
    let report = Report {
        version: env!("CARGO_PKG_VERSION"),
        policy_inference: m4d_policy::INFERENCE_VERSION,
        scenes,
        tasks,
        action_modes,
        objects: ObjectKind::ALL.iter().map(|o| o.name()).collect(),
        visual_profiles: VisualProfile::ALL.iter().map(|p| p.name()).collect(),
        gl_backends: vec!["egl", "osmesa"],
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!("m4diffuser {} (policy inference version {})", report.version, report.policy_inference);
    for scene in &report.scenes {
        println!(
            "\nscene {} ({}): {} bodies, {} geoms, offscreen buffer {}x{}",
            scene.name, scene.file, scene.bodies, scene.geoms, scene.offscreen_buffer[0], scene.offscreen_buffer[1]
        );
        let cams: Vec<String> = scene.cameras.iter().map(|c| format!("{} ({:.0} deg)", c.name, c.fovy_deg)).collect();
        println!("  cameras: {}", cams.join(", "));
        println!("  joints:");
        for j in &scene.joints {
            match j.range {
                Some([lo, hi]) => println!("    {:<14} {:<6} [{lo:.4}, {hi:.4}]", j.name, j.kind),
                None => println!("    {:<14} {:<6}", j.name, j.kind),
            }
        }
        println!("  actuators:");
        for a in &scene.actuators {
            println!("    {:<14} ctrl [{:.4}, {:.4}]", a.name, a.ctrl_range[0], a.ctrl_range[1]);
        }
    }
    println!("\ntasks:");
    for t in &report.tasks {
        let row = if t.table_iii { ", a row of Table III" } else { "" };
        println!("  {:<20} {} ({}, {:.0} s{row})", t.name, t.label, t.scene, t.time_limit_s);
    }
    println!("\naction modes:");
    for m in &report.action_modes {
        println!("  {}: {}", m.name, m.layout);
        println!("    lower {:?}\n    upper {:?}", m.lower, m.upper);
    }
    println!("\nobjects: {}", report.objects.join(", "));
    println!("visual profiles: {}", report.visual_profiles.join(", "));
    println!("GL backends (MUJOCO_GL): {}", report.gl_backends.join(", "));
    Ok(())
}
