//! HoMeR end to end on a tiny budget: demonstrations recorded with point clouds, the dense
//! policy (with the mode scalar) and the keypose policy trained by the command line and put
//! side by side, and the folder evaluated as an agent by `m4d eval`.

use std::path::Path;
use std::process::{Command, Output};

use m4d_controllers::{ControllerConfig, Preset};
use m4d_policy::dataset::{self, POINT_LEN};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_owned()
}

#[test]
fn collect_with_point_clouds_train_both_policies_and_evaluate_homer() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let collect = m4d(&[
        "collect",
        "--task",
        "reach-easy",
        "--episodes",
        "1",
        "--size",
        "32",
        "--point-clouds",
        "128",
        "--out",
        &path(root, "data"),
    ]);
    assert!(collect.status.success(), "{}", text(&collect));
    let info = m4d(&["dataset", "info", &path(root, "data")]);
    assert!(text(&info).contains("point clouds:") && text(&info).contains("of 128 points each"), "{}", text(&info));
    // point clouds need the front and rear cameras
    let wrist_only = m4d(&[
        "collect",
        "--task",
        "reach-easy",
        "--episodes",
        "1",
        "--cameras",
        "wrist",
        "--point-clouds",
        "128",
        "--out",
        &path(root, "wrist"),
    ]);
    assert!(!wrist_only.status.success() && text(&wrist_only).contains("'front' camera"), "{}", text(&wrist_only));
    assert!(!root.join("wrist").exists(), "a refused collection writes nothing");
    let (spec, episodes) = dataset::load_episodes(&root.join("data")).unwrap();
    assert_eq!(spec.cloud_points, 128);
    let episode = &episodes[0];
    let steps = episode.meta.steps as u32;
    assert_eq!(episode.cloud_steps.first(), Some(&0));
    assert_eq!(episode.cloud_steps.last(), Some(&(steps - 1)));
    // every 5th step, and both sides of each phase change
    assert!(episode.cloud_steps.len() as u32 >= steps / 5, "{:?} of {steps}", episode.cloud_steps);
    for t in 1..episode.meta.steps {
        if episode.phase[t] != episode.phase[t - 1] {
            assert!(episode.cloud_steps.contains(&(t as u32)) && episode.cloud_steps.contains(&(t as u32 - 1)));
        }
    }
    // the floor is cropped away; the clouds hold the tables and the object
    let heights: Vec<f32> = episode.clouds.chunks_exact(POINT_LEN).map(|p| p[2]).collect();
    assert!(heights.iter().all(|&z| (0.02..=2.0).contains(&z)), "heights outside the workspace");
    assert!(heights.iter().any(|&z| z > 0.5), "no table top in view");

    let dense = root.join("dense.json");
    std::fs::write(
        &dense,
        r#"{"network": "unet", "action_space": "ee_goal", "mode_scalar": true, "views": ["wrist"], "image_size": 32,
        "crop_size": 28, "horizon": 8, "obs_steps": 2, "action_steps": 4, "width": 32, "denoiser_layers": 2,
        "heads": 4, "encoder_channels": [8, 16], "groups": 4, "diffusion_steps": 20, "inference_steps": 5,
        "train_steps": 4, "warmup_steps": 1, "batch_size": 8}"#,
    )
    .unwrap();
    let data = path(root, "data");
    let trained =
        m4d(&["train", "--config", dense.to_str().unwrap(), "--data", &data, "--out", &path(root, "homer/dense")]);
    assert!(trained.status.success(), "{}", text(&trained));

    let keypose = root.join("keypose.json");
    std::fs::write(
        &keypose,
        r#"{"width": 32, "layers": 1, "heads": 4, "points": 128, "train_steps": 6, "warmup_steps": 1, "batch_size": 4}"#,
    )
    .unwrap();
    let out = path(root, "homer/keypose");
    let config = keypose.to_str().unwrap();
    let first = m4d(&["train-keypose", "--config", config, "--data", &data, "--out", &out, "--train-steps", "4"]);
    assert!(first.status.success(), "{}", text(&first));
    assert!(text(&first).contains("keypose samples"), "{}", text(&first));
    // a second run refuses the folder, --resume carries it on to the config's steps
    let refused = m4d(&["train-keypose", "--config", config, "--data", &data, "--out", &out]);
    assert!(!refused.status.success() && text(&refused).contains("--resume"), "{}", text(&refused));
    // another learning rate or point count is another run, refused before anything is written
    let other = root.join("other.json");
    std::fs::write(&other, std::fs::read_to_string(&keypose).unwrap().replace(r#""points": 128"#, r#""points": 64"#))
        .unwrap();
    let config_before = std::fs::read(root.join("homer/keypose/config.json")).unwrap();
    let mismatched =
        m4d(&["train-keypose", "--config", other.to_str().unwrap(), "--data", &data, "--out", &out, "--resume"]);
    assert!(!mismatched.status.success() && text(&mismatched).contains("points: 128 -> 64"), "{}", text(&mismatched));
    assert_eq!(std::fs::read(root.join("homer/keypose/config.json")).unwrap(), config_before);
    let resumed = m4d(&["train-keypose", "--config", config, "--data", &data, "--out", &out, "--resume"]);
    assert!(resumed.status.success(), "{}", text(&resumed));
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("homer/keypose/train_state.json")).unwrap()).unwrap();
    assert_eq!(state["step"], 6);

    let eval = m4d(&[
        "eval",
        "--agents",
        &path(root, "homer"),
        "--tasks",
        "reach-easy",
        "--trials",
        "1",
        "--out",
        &path(root, "eval"),
    ]);
    assert!(eval.status.success(), "{}", text(&eval));
    let results = std::fs::read_to_string(root.join("eval/results.jsonl")).unwrap();
    let record: serde_json::Value = serde_json::from_str(results.lines().next().unwrap()).unwrap();
    assert_eq!(record["task"], "reach-easy");
    println!("homer on reach-easy: {record}");
    assert!(record["steps"].as_u64().unwrap() > 0, "{record}");

    // a dense policy without the mode scalar is refused, naming what is missing
    std::fs::write(&dense, std::fs::read_to_string(&dense).unwrap().replace(r#""mode_scalar": true, "#, "")).unwrap();
    let plain =
        m4d(&["train", "--config", dense.to_str().unwrap(), "--data", &data, "--out", &path(root, "plain/dense")]);
    assert!(plain.status.success(), "{}", text(&plain));
    std::fs::create_dir_all(root.join("plain")).unwrap();
    let copied = m4d(&["train-keypose", "--config", config, "--data", &data, "--out", &path(root, "plain/keypose")]);
    assert!(copied.status.success(), "{}", text(&copied));
    let refused = m4d(&[
        "eval",
        "--agents",
        &path(root, "plain"),
        "--tasks",
        "reach-easy",
        "--trials",
        "1",
        "--out",
        &path(root, "e2"),
    ]);
    assert!(!refused.status.success() && text(&refused).contains("mode_scalar"), "{}", text(&refused));
}

#[test]
fn the_shipped_homer_agent_acts_under_its_own_controller() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "rollout");
    let rollout = m4d(&[
        "rollout",
        "--task",
        "reach-easy",
        "--agent",
        "homer",
        "--seed",
        "100000",
        "--steps",
        "40",
        "--out",
        &out,
    ]);
    assert!(rollout.status.success(), "{}", text(&rollout));
    let episode: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("rollout/episode.json")).unwrap()).unwrap();
    let diff_ik = serde_json::to_value(ControllerConfig::preset(Preset::DiffIk)).unwrap();
    assert_eq!(episode["config"]["controller"], diff_ik, "HoMeR runs under its differential IK");
    assert_eq!(episode["config"]["depth"], true);
    assert_eq!(episode["steps"].as_array().unwrap().len(), 40);
}
