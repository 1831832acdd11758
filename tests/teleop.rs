//! `m4d teleop`: a scripted operator's reach recorded, replayed from its script bit for bit by
//! the command line, accepted by `m4d dataset info` and trained on by `m4d train`; the viewer
//! window under Xvfb moved by synthetic key presses; clear refusals of missing devices,
//! displays and bad scripts.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use m4d_agents::teleop::{TeleopCommand, TeleopSession, TeleopSpec};
use m4d_agents::{Agent, ScriptedExpert};
use m4d_controllers::Preset;
use m4d_controllers::servo::ServoConfig;
use m4d_env::observation::Observation;
use m4d_env::{Action, ObjectKind, Placement, TaskId};
use m4d_policy::dataset::{self, EpisodeData};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// `m4d teleop` on reach-easy from `script` at `seed`, recording the wrist camera at 32 px into
/// `record`, with `extra` flags.
fn teleop_script(script: &Path, seed: u64, record: &Path, extra: &[&str]) -> Output {
    let (device, seed) = (format!("script:{}", script.display()), seed.to_string());
    let args = ["teleop", "--task", "reach-easy", "--device", &device, "--seed", &seed, "--cameras", "wrist"];
    m4d(&[&args[..], &["--size", "32", "--record", record.to_str().unwrap()], extra].concat())
}

fn spec(record: &Path, seed: u64) -> TeleopSpec {
    TeleopSpec {
        task: TaskId::ReachEasy,
        controller: Preset::RemQp,
        object: ObjectKind::Banana,
        placement: Placement::Nominal,
        cameras: vec!["wrist".into()],
        size: 32,
        seed,
        record: Some(record.to_owned()),
        resume: false,
        keep_failures: false,
    }
}

/// A scripted operator: the expert's TCP goals followed with the servo law, as base-frame
/// twists of at most the keyboard's speeds.
fn operator_command(expert: &mut ScriptedExpert, session: &mut TeleopSession) -> TeleopCommand {
    let physics = session.env_mut().physics();
    let Action::EeGoal(goal) = expert.act(&Observation::proprioceptive(physics), physics).unwrap() else {
        panic!("the expert sends ee_goal actions")
    };
    let servo = ServoConfig { max_linear: 0.3, max_angular: 0.8, ..ServoConfig::default() };
    let twist = servo.servo(&physics.ee_pose().to_isometry(), &goal.pose.to_isometry()).twist;
    let (s, c) = physics.base_pose()[2].sin_cos();
    let to_base = |x: f64, y: f64| [c * x + s * y, -s * x + c * y];
    let ([vx, vy], [wx, wy]) = (to_base(twist[0], twist[1]), to_base(twist[3], twist[4]));
    let pan = (2.0 * (goal.cam_pan - physics.cam_angle())).clamp(-1.0, 1.0);
    TeleopCommand { twist: [vx, vy, twist[2], wx, wy, twist[5]], gripper: goal.gripper, cam_pan: pan, event: None }
}

#[test]
fn a_scripted_reach_is_recorded_replayed_bit_for_bit_and_trained_on() {
    let dir = tempfile::tempdir().unwrap();
    let (live, replayed) = (dir.path().join("live"), dir.path().join("replayed"));
    let seed = 2;
    let mut session = TeleopSession::new(spec(&live, seed)).unwrap();
    let mut expert = ScriptedExpert::labeller(TaskId::parse("reach-easy").unwrap(), ObjectKind::Banana);
    expert.reset(seed);
    let end = loop {
        let command = operator_command(&mut expert, &mut session);
        if let Some(end) = session.tick(&command).unwrap() {
            break end;
        }
    };
    assert!(end.success && end.reason == "success", "{end:?}");
    assert_eq!(session.seed(), seed + 1, "the next episode started");
    let script = live.join("teleop/episode_000002.txt");
    assert_eq!(std::fs::read_to_string(&script).unwrap().lines().count(), end.steps);

    // the labels: the pose reached `label_lookahead` steps later, the gripper of the step
    let data = EpisodeData::read(&live.join(dataset::episode_file_name(seed))).unwrap();
    let lookahead = 7;
    assert_eq!(data.meta.agent, "teleop");
    for t in [0, end.steps / 2] {
        let later = &data.proprio[(t + lookahead) * 19..(t + lookahead) * 19 + 7];
        assert_eq!(&data.ee_goal[t * 9..t * 9 + 7], later, "step {t}");
    }

    // the command line replays the script into the same episode file, byte for byte
    let replay = teleop_script(&script, seed, &replayed, &[]);
    assert!(replay.status.success(), "{}", text(&replay));
    assert!(text(&replay).contains("episode 2: success"), "{}", text(&replay));
    let name = dataset::episode_file_name(seed);
    assert_eq!(std::fs::read(live.join(&name)).unwrap(), std::fs::read(replayed.join(&name)).unwrap());

    let info = m4d(&["dataset", "info", replayed.to_str().unwrap()]);
    assert!(info.status.success() && text(&info).contains("teleop"), "{}", text(&info));
    let config = dir.path().join("tiny.json");
    std::fs::write(
        &config,
        r#"{"network": "unet", "action_space": "ee_goal", "views": ["wrist"], "image_size": 32, "crop_size": 28,
        "horizon": 8, "obs_steps": 2, "action_steps": 4, "width": 32, "denoiser_layers": 2, "heads": 4,
        "encoder_channels": [8, 16], "groups": 4, "diffusion_steps": 20, "inference_steps": 5, "train_steps": 4,
        "warmup_steps": 1, "batch_size": 8}"#,
    )
    .unwrap();
    let out = dir.path().join("run");
    let train = m4d(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--data",
        replayed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(train.status.success(), "{}", text(&train));
    assert!(out.join("model.safetensors").is_file());

    // resuming skips the seed the dataset holds; a script ending mid-episode keeps nothing
    let partial = dir.path().join("partial.txt");
    std::fs::write(&partial, "0.1 0 0 0 0 0 1 0\n# half an episode\n0.1 0 0 0 0 0 1 0\n").unwrap();
    let resumed = teleop_script(&partial, seed, &replayed, &["--resume"]);
    assert!(resumed.status.success(), "{}", text(&resumed));
    assert!(text(&resumed).contains("during episode 3"), "{}", text(&resumed));
    assert_eq!(dataset::index(&replayed).unwrap().episodes.len(), 1);
}

#[test]
fn missing_devices_displays_and_bad_scripts_are_clear_errors_that_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("data");
    let run = |device: &str, extra: &[&str]| {
        let args =
            [&["teleop", "--task", "reach-easy", "--device", device, "--record", record.to_str().unwrap()][..], extra]
                .concat();
        Command::new(env!("CARGO_BIN_EXE_m4d"))
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap()
    };
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "0 0 0 0 0 0 1 0\n0 0 0 0 0 0 2 0\n").unwrap();
    let cases: [(String, &[&str], &str); 8] = [
        ("keyboard".into(), &[], "neither DISPLAY nor WAYLAND_DISPLAY is set"),
        ("spacemouse".into(), &[], "SpaceMouse"),
        ("gamepad".into(), &[], "gamepad"),
        ("joystick".into(), &[], "expected keyboard, spacemouse, gamepad or script:FILE"),
        ("script:/no/such/file.txt".into(), &[], "/no/such/file.txt"),
        (format!("script:{}", bad.display()), &[], "line 2: gripper is 2"),
        ("script:/dev/zero".into(), &[], "a script of at most 64 MiB"),
        ("keyboard".into(), &["--linear-speed", "0"], "--linear-speed 0"),
    ];
    for (device, extra, message) in cases {
        let output = run(&device, extra);
        assert!(!output.status.success(), "{device}: {}", text(&output));
        assert!(text(&output).contains(message), "{device}: {}", text(&output));
        assert!(!text(&output).contains("panicked"), "{device}: {}", text(&output));
        assert!(!record.exists(), "{device}: nothing is written");
    }
}

#[test]
fn a_display_that_cannot_be_reached_is_named_and_the_recording_folder_is_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    for record in [dir.path().join("new"), empty.clone()] {
        let output = Command::new(env!("CARGO_BIN_EXE_m4d"))
            .args(["teleop", "--task", "reach-easy", "--size", "32", "--record", record.to_str().unwrap()])
            // a display number no X server serves (its socket is absent)
            .env("DISPLAY", ":54321")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        let message = text(&output);
        assert!(!output.status.success() && output.status.code() == Some(1), "{message}");
        assert!(message.contains("did not open on the display DISPLAY=':54321'"), "{message}");
        assert!(!message.contains("panicked") && !message.contains(".cargo"), "{message}");
    }
    assert!(!dir.path().join("new").exists(), "a folder the session made is taken away");
    assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 0, "an empty folder stays empty");
}

/// A started X server on a free display, stopped when dropped.
struct VirtualDisplay {
    server: std::process::Child,
    display: String,
}

impl VirtualDisplay {
    fn start() -> Self {
        let mut server = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb is installed by scripts/setup.sh");
        let mut number = String::new();
        let mut stdout = server.stdout.take().unwrap();
        let mut byte = [0u8; 1];
        while std::io::Read::read(&mut stdout, &mut byte).unwrap() == 1 && byte[0] != b'\n' {
            number.push(byte[0] as char);
        }
        Self { server, display: format!(":{}", number.trim()) }
    }

    /// Runs xdotool on the display, for at most a minute.
    fn xdotool(&self, args: &[&str]) -> Output {
        Command::new("timeout")
            .arg("60")
            .arg("xdotool")
            .args(args)
            .env("DISPLAY", &self.display)
            .output()
            .expect("xdotool")
    }
}

impl Drop for VirtualDisplay {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

#[test]
fn the_window_opens_under_xvfb_and_keys_move_the_tcp() {
    let display = VirtualDisplay::start();
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("data");
    let mut teleop = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args(["teleop", "--task", "reach-easy", "--cameras", "wrist", "--size", "32", "--record"])
        .arg(&record)
        .env("DISPLAY", &display.display)
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let found = display.xdotool(&["search", "--sync", "--name", "m4d teleop"]);
    if !found.status.success() {
        let _ = teleop.kill();
        panic!("no window appeared: {}", text(&teleop.wait_with_output().unwrap()));
    }
    let window = String::from_utf8_lossy(&found.stdout).lines().next().expect("the window").to_owned();
    let xdotool = |args: &[&str]| {
        let output = display.xdotool(args);
        assert!(output.status.success(), "xdotool {args:?}: {}", text(&output));
    };
    xdotool(&["windowfocus", "--sync", &window]);
    std::thread::sleep(Duration::from_millis(500));
    for (key, hold) in [("w", 1500), ("r", 1000)] {
        xdotool(&["keydown", key]);
        std::thread::sleep(Duration::from_millis(hold));
        xdotool(&["keyup", key]);
        std::thread::sleep(Duration::from_millis(300));
    }
    xdotool(&["key", "Return"]);
    std::thread::sleep(Duration::from_millis(500));
    xdotool(&["key", "ctrl+q"]);
    let started = Instant::now();
    while teleop.try_wait().unwrap().is_none() {
        assert!(started.elapsed() < Duration::from_secs(60), "the window did not close on Ctrl+Q");
        std::thread::sleep(Duration::from_millis(100));
    }
    let output = teleop.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", text(&output));
    assert!(text(&output).contains("episode 0: saved"), "{}", text(&output));

    // the recorded commands say which steps had which key; the TCP moved that way
    let script = std::fs::read_to_string(record.join("teleop/episode_000000.txt")).unwrap();
    let commands = m4d_agents::teleop::script::parse(&script).unwrap();
    let data = EpisodeData::read(&record.join(dataset::episode_file_name(0))).unwrap();
    let proprio = |t: usize| &data.proprio[t * 19..(t + 1) * 19];
    let moved = |axis: usize| -> (f64, [f64; 3]) {
        let steps: Vec<usize> = (0..commands.len()).filter(|&t| commands[t].twist[axis] > 0.0).collect();
        assert!(steps.len() >= 5, "axis {axis}: {} steps with the key down", steps.len());
        let (first, last) = (steps[0], *steps.last().unwrap() + 1);
        let yaw = f64::from(proprio(first)[10]);
        let d: Vec<f64> =
            (0..3).map(|k| f64::from(proprio(last.min(data.meta.steps - 1))[k] - proprio(first)[k])).collect();
        let (s, c) = yaw.sin_cos();
        (steps.len() as f64 * 0.1, [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    };
    let (seconds, forward) = moved(0);
    assert!(forward[0] > 0.5 * 0.15 * seconds, "W moves forward: {forward:?} over {seconds} s");
    assert!(forward[1].abs() < 0.3 * forward[0] && forward[2].abs() < 0.3 * forward[0], "{forward:?}");
    let (seconds, up) = moved(2);
    assert!(up[2] > 0.5 * 0.15 * seconds, "R moves up: {up:?} over {seconds} s");
    assert!(up[0].abs() < 0.3 * up[2] && up[1].abs() < 0.3 * up[2], "{up:?}");

    // the window's episode replays from its script without a window, bit for bit
    let replayed = dir.path().join("replayed");
    let script = record.join("teleop/episode_000000.txt");
    let replay = teleop_script(&script, 0, &replayed, &[]);
    assert!(replay.status.success(), "{}", text(&replay));
    let name = dataset::episode_file_name(0);
    assert_eq!(std::fs::read(record.join(&name)).unwrap(), std::fs::read(replayed.join(&name)).unwrap());
}
