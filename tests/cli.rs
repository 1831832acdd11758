//! End-to-end tests of the `m4d` command line.

use std::path::Path;
use std::process::{Command, Output};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn png_size(path: &Path) -> (u32, u32) {
    image::image_dimensions(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn info_json_lists_scenes_cameras_joints_tasks_and_action_modes() {
    let output = m4d(&["info", "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let scenes = report["scenes"].as_array().unwrap();
    assert_eq!(scenes.len(), 2);
    for scene in scenes {
        let cameras: Vec<&str> =
            scene["cameras"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
        for camera in ["wrist", "front", "rear"] {
            assert!(cameras.contains(&camera), "{cameras:?}");
        }
        let joints = scene["joints"].as_array().unwrap();
        assert!(joints.iter().any(|j| j["name"] == "cam_pan" && j["kind"] == "hinge"));
    }
    assert_eq!(report["action_modes"][0]["name"], "joint_velocity");
    assert_eq!(report["action_modes"][0]["upper"].as_array().unwrap().len(), 12);
    let tasks = report["tasks"].as_array().unwrap();
    let rows: Vec<&str> =
        tasks.iter().filter(|t| t["table_iii"] == true).map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(rows, ["reach-easy", "reach-kitchen", "pick-place-easy", "pick-place-kitchen", "open-door-kitchen"]);
    let benchmark = tasks.iter().find(|t| t["name"] == "wbc-two-table").unwrap();
    assert_eq!((benchmark["scene"].as_str(), benchmark["time_limit_s"].as_f64()), (Some("two_table"), Some(180.0)));
}

#[test]
fn render_writes_one_png_per_camera() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let output = m4d(&["render", "--scene", "kitchen", "--size", "96", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    for camera in ["wrist", "front", "rear"] {
        assert_eq!(png_size(&out.join(format!("{camera}.png"))), (96, 96));
    }
}

#[test]
fn rollout_records_states_digests_frames_and_a_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        let output = m4d(&[
            "rollout",
            "--agent",
            "random",
            "--seed",
            "4",
            "--steps",
            "6",
            "--size",
            "64",
            "--render",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        out
    };
    let (a, b) = (run("a"), run("b"));
    let episode: serde_json::Value = serde_json::from_slice(&std::fs::read(a.join("episode.json")).unwrap()).unwrap();
    let steps = episode["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 6);
    assert_eq!(steps[0]["action"].as_array().unwrap().len(), 12);
    assert_eq!(steps[5]["obs_digest"].as_str().unwrap().len(), 64);
    assert_eq!(png_size(&a.join("frames/0006_rear.png")), (64, 64));
    let (w, h) = png_size(&a.join("contact_sheet.png"));
    assert!(w > 3 * 64 && h > 64);
    assert_eq!(
        std::fs::read(a.join("episode.json")).unwrap(),
        std::fs::read(b.join("episode.json")).unwrap(),
        "same seed, same episode"
    );
}

#[test]
fn rollout_runs_task_agents_and_plots_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("expert");
    let output =
        m4d(&["rollout", "--task", "reach-easy", "--agent", "expert", "--seed", "3", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let episode: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("episode.json")).unwrap()).unwrap();
    assert_eq!(episode["success"], true, "the expert solves reach-easy seed 3");
    assert!(episode["final_phase"].is_string());
    assert_eq!(png_size(&out.join("trajectory.png")), (640, 600));

    // the shipped policy renders its own cameras at its image size
    let out = dir.path().join("policy");
    let output = m4d(&[
        "rollout",
        "--task",
        "pick-place-easy",
        "--agent",
        "m4diffuser",
        "--steps",
        "10",
        "--render",
        "--frames-every",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let config: serde_json::Value =
        serde_json::from_slice(&std::fs::read("checkpoints/m4diffuser/pick-place-easy/config.json").unwrap()).unwrap();
    let size = config["image_size"].as_u64().unwrap() as u32;
    assert_eq!(png_size(&out.join("frames/0010_front.png")), (size, size));
    assert!(!out.join("frames/0007_front.png").exists());
    let episode: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("episode.json")).unwrap()).unwrap();
    assert_eq!(episode["steps"].as_array().unwrap().len(), 10);
    assert_eq!(episode["steps"][0]["action"].as_array().unwrap().len(), 9, "ee_goal actions");
}

#[test]
fn bad_names_and_backends_are_reported_with_the_valid_choices() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let output = m4d(&["render", "--scene", "garage", "--out", out]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("possible values: two_table, kitchen"), "{}", stderr(&output));
    let output = m4d(&["rollout", "--agent", "teleport", "--out", out]);
    assert!(stderr(&output).contains("valid: zero, random"), "{}", stderr(&output));
    let output = m4d(&["rollout", "--task", "reach-easy", "--agent", "teleport", "--out", out]);
    assert!(stderr(&output).contains("valid: expert, planner, m4diffuser"), "{}", stderr(&output));
    let output = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args(["render", "--out", out])
        .env("MUJOCO_GL", "vulkan")
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(stderr(&output).contains("MUJOCO_GL='vulkan' is not supported; valid: egl, osmesa"), "{}", stderr(&output));
    let output = m4d(&["render", "--size", "2000", "--out", out]);
    assert!(stderr(&output).contains("is out of range: expected 1x1 to 1280x960"), "{}", stderr(&output));
}

#[test]
fn osmesa_rendering_works_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args(["render", "--size", "64", "--out", dir.path().to_str().unwrap()])
        .env("MUJOCO_GL", "osmesa")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(png_size(&dir.path().join("wrist.png")), (64, 64));
}

#[test]
fn bench_train_prints_the_throughput_of_a_config_at_a_batch_size() {
    let output = m4d(&["bench-train", "--config", "configs/dp-single.json", "--batch", "4", "--steps", "1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let line: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!((line["config"].as_str(), line["batch"].as_u64()), (Some("dp-single.json"), Some(4)));
    assert!(line["samples_per_second"].as_f64().is_some_and(|r| r.is_finite() && r > 0.0), "{line}");
    let refused = m4d(&["bench-train", "--config", "configs/dp-single.json", "--batch", "0"]);
    assert!(!refused.status.success() && stderr(&refused).contains("--batch"), "{}", stderr(&refused));
}

#[test]
fn bench_quick_writes_a_report_with_ratios() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench.json");
    let output = m4d(&["bench", "--quick", "--sizes", "64", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    // Structure and internal consistency only: speed is what the report measures, not what a
    // test may assert (a loaded machine moves every figure).
    let step = &report["env_step"];
    let ratio = step["overhead_ratio_median"].as_f64().unwrap();
    assert!(ratio.is_finite() && ratio > 0.0, "ratio {ratio}");
    let percent = step["overhead_percent"].as_f64().unwrap();
    assert!((percent - (ratio - 1.0) * 100.0).abs() < 1e-9, "{percent} vs {ratio}");
    for field in ["env_step_us_median", "bare_mj_steps_us_median"] {
        let us = step[field].as_f64().unwrap();
        assert!(us.is_finite() && us > 0.0, "{field} {us}");
    }
    let render = report["render"].as_array().unwrap();
    assert_eq!(render.len(), 2);
    for row in render {
        assert_eq!(row["size"], 64);
        assert!(row["sets_per_second"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn wbc_bench_writes_tables_that_match_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let output = m4d(&[
        "wbc-bench",
        "--controllers",
        "baseline,rem-qp",
        "--seeds",
        "1",
        "--frames-every",
        "400",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let table1 = std::fs::read_to_string(out.join("table1.md")).unwrap();
    let table2 = std::fs::read_to_string(out.join("table2.md")).unwrap();
    for summary in results["summaries"].as_array().unwrap() {
        let label = summary["label"].as_str().unwrap();
        let time = summary["total_time"]["mean"].as_f64().unwrap();
        let row = table1
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("{label} in table1"));
        assert!(row.contains(&format!("{time:.2} ±")), "{row} should hold {time:.2}");
        assert!(table2.contains(&format!("{time:.2} ±")));
        assert_eq!(summary["successes"], 1, "{label} moved the object");
    }
    assert_eq!(results["episodes"].as_array().unwrap().len(), 2);
    assert!(png_size(&out.join("trajectories.png")).0 >= 1000);
    assert!(png_size(&out.join("frames/rem-qp/contact_sheet.png")).1 > 128);
    let output = m4d(&["wbc-bench", "--controllers", "fastest", "--out", out.to_str().unwrap()]);
    assert!(
        stderr(&output).contains("possible values: baseline, elim-slacks, baseline-icn, rem-qp"),
        "{}",
        stderr(&output)
    );
}
