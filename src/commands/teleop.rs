//! `m4d teleop`: drive DARKO through the whole-body controller from a keyboard, a SpaceMouse, a
//! gamepad or a script, and record the episodes as a dataset.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use m4d_agents::teleop::gamepad::Gamepad;
use m4d_agents::teleop::spacemouse::SpaceMouse;
use m4d_agents::teleop::{ScriptDevice, TeleopScale, TeleopSession, TeleopSpec};
use m4d_env::TaskId;

use crate::teleop_window::{self, HandDevice};

/// The keys, as `m4d teleop --help` lists them.
fn key_help() -> String {
    format!(
        "Keys (in the viewer window; with a SpaceMouse or gamepad too, added to its input; \
         twists are in the robot's base frame):\n{}\n\n\
         SpaceMouse: push/tilt to move/turn the TCP, left button toggles the gripper, right \
         button discards the episode.\n\
         Gamepad: left stick moves forward/back and left/right, triggers up/down, right stick \
         rolls and pitches, shoulder buttons yaw; A/cross toggles the gripper, Start keeps the \
         episode, Select discards it.\n\
         An episode ends when the task succeeds (kept), at the time limit (kept with \
         --keep-failures), or on a save/discard key; the next starts from the next seed.",
        m4d_agents::teleop::bindings_help()
    )
}

/// Arguments of `m4d teleop`.
#[derive(clap::Args, Debug)]
#[command(after_help = key_help())]
pub struct Args {
    /// Task to demonstrate.
    #[arg(long, value_parser = super::choices::tasks())]
    pub task: TaskId,
    /// Input device: keyboard, spacemouse, gamepad (each in a viewer window), or script:FILE
    /// (no window: one line per env step, `vx vy vz wx wy wz gripper cam_pan` in the base
    /// frame, or `save` / `discard`; a recording writes each kept episode's script under
    /// teleop/ for replay).
    #[arg(long, default_value = "keyboard")]
    pub device: String,
    /// Record the kept episodes into this dataset folder (empty or new, or with --resume).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Carry on the dataset in --record (its seeds are skipped).
    #[arg(long)]
    pub resume: bool,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub variant: super::EpisodeVariant,
    /// Image size of the recorded camera images (square, px).
    #[arg(long, default_value_t = 96)]
    pub size: usize,
    /// Cameras to record, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "wrist,front,rear")]
    pub cameras: Vec<String>,
    /// Keep episodes that reach the time limit too.
    #[arg(long)]
    pub keep_failures: bool,
    /// TCP speed of a held key or a full deflection (m/s).
    #[arg(long, default_value_t = TeleopScale::default().linear)]
    pub linear_speed: f64,
    /// TCP angular speed of a held key or a full deflection (rad/s).
    #[arg(long, default_value_t = TeleopScale::default().angular)]
    pub angular_speed: f64,
    /// Rear camera pan rate of a held key (rad/s).
    #[arg(long, default_value_t = TeleopScale::default().pan)]
    pub pan_speed: f64,
    /// Dead zone of the SpaceMouse's and gamepad's axes (fraction of full deflection).
    #[arg(long, default_value_t = TeleopScale::default().dead_zone)]
    pub dead_zone: f64,
}

/// Where the commands come from.
enum Device {
    Window(Option<Box<HandDevice>>),
    Script(ScriptDevice),
}

impl Args {
    fn spec(&self) -> TeleopSpec {
        TeleopSpec {
            task: self.task,
            controller: self.variant.controller,
            object: self.variant.object,
            placement: self.variant.placement,
            cameras: self.cameras.clone(),
            size: self.size,
            seed: self.seed,
            record: self.record.clone(),
            resume: self.resume,
            keep_failures: self.keep_failures,
        }
    }

    /// Opens the device (a missing one is an error here, before anything is written).
    fn device(&self) -> Result<Device> {
        Ok(match self.device.as_str() {
            "keyboard" => Device::Window(None),
            "spacemouse" => Device::Window(Some(Box::new(HandDevice::SpaceMouse(SpaceMouse::open()?)))),
            "gamepad" => Device::Window(Some(Box::new(HandDevice::Gamepad(Gamepad::open()?)))),
            other => match other.strip_prefix("script:") {
                Some(path) if !path.is_empty() => Device::Script(ScriptDevice::open(path.as_ref())?),
                _ => bail!("--device {other}: expected keyboard, spacemouse, gamepad or script:FILE"),
            },
        })
    }
}

/// Runs `m4d teleop`.
pub fn run(args: Args) -> Result<()> {
    let scale = TeleopScale {
        linear: args.linear_speed,
        angular: args.angular_speed,
        pan: args.pan_speed,
        dead_zone: args.dead_zone,
    };
    scale.validate()?;
    let device = args.device()?;
    if let Device::Window(_) = device {
        teleop_window::check_display()?;
    }
    let mut session = TeleopSession::new(args.spec()).context("starting the teleoperation session")?;
    match device {
        Device::Script(script) => run_script(&mut session, script)?,
        Device::Window(hand) => teleop_window::run(&mut session, scale, hand, args.task.name())?,
    }
    if let Some(dir) = &args.record {
        println!("kept {} episodes in {}", session.kept(), dir.display());
    }
    Ok(())
}

/// Drives the session from a script, as fast as it runs, until the script ends.
fn run_script(session: &mut TeleopSession, script: ScriptDevice) -> Result<()> {
    for command in script {
        if let Some(end) = session.tick(&command)? {
            println!("{end}");
        }
    }
    if session.steps() > 0 {
        println!("the script ended during episode {} ({}); it is not kept", session.seed(), session.hud());
    }
    Ok(())
}
