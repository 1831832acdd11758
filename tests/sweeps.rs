//! `m4d collect`, `m4d dataset info` and `m4d eval` end to end: a killed collection resumes
//! into a valid dataset without duplicates, a sweep's table matches its results, and bad
//! input is named.

use std::path::Path;
use std::process::{Command, Output, Stdio};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

fn episode_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".safetensors"))
        .collect();
    names.sort();
    names
}

#[test]
fn a_killed_collection_resumes_into_a_valid_dataset_without_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("data");
    let out_s = out.to_str().unwrap();
    let args = ["collect", "--task", "reach-easy", "--episodes", "4", "--size", "32", "--out", out_s];
    // start a collection and kill it once the first episode is on disk
    let mut child = Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).stderr(Stdio::null()).spawn().unwrap();
    let started = std::time::Instant::now();
    while (!out.exists() || episode_files(&out).is_empty()) && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = episode_files(&out);
    assert!(!before.is_empty() && before.len() < 4, "killed after {before:?}");
    // a second plain run refuses the folder
    let refused = m4d(&args);
    assert!(!refused.status.success() && text(&refused).contains("--resume"), "{}", text(&refused));
    // resume finishes the rest
    let resumed = m4d(&[&args[..], &["--resume"]].concat());
    assert!(resumed.status.success(), "{}", text(&resumed));
    let after = episode_files(&out);
    assert_eq!(after, (0..4).map(|s| format!("episode_{s:06}.safetensors")).collect::<Vec<_>>());
    let info = m4d(&["dataset", "info", out_s, "--json"]);
    assert!(info.status.success(), "{}", text(&info));
    let summary: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(summary["episodes"], 4);
    assert_eq!(summary["successes"], 4);
    assert!(summary["invalid"].as_array().unwrap().is_empty());
    let index: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("index.json")).unwrap()).unwrap();
    let seeds: Vec<u64> = index["episodes"].as_array().unwrap().iter().map(|e| e["seed"].as_u64().unwrap()).collect();
    assert_eq!(seeds, [0, 1, 2, 3]);
    // a corrupted file is named by dataset info
    let victim = out.join("episode_000002.safetensors");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() - 100]).unwrap();
    let info = m4d(&["dataset", "info", out_s]);
    assert!(!info.status.success());
    assert!(text(&info).contains("INVALID episode_000002.safetensors"), "{}", text(&info));
}

#[test]
fn a_sweep_writes_a_table_that_matches_its_results_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let out_s = out.to_str().unwrap();
    let run = |trials: &str, extra: &[&str]| {
        let args = [
            &["eval", "--tasks", "reach-easy,open-door-kitchen", "--trials", trials, "--jobs", "2", "--out", out_s][..],
            extra,
        ]
        .concat();
        m4d(&args)
    };
    let first = run("2", &[]);
    assert!(first.status.success(), "{}", text(&first));
    // extend the sweep to 3 trials: only the new ones run
    let log_lines = |p: &Path| std::fs::read_to_string(p.join("results.jsonl")).unwrap().lines().count();
    assert_eq!(log_lines(&out), 4);
    let refused = run("3", &[]);
    assert!(!refused.status.success() && text(&refused).contains("--resume"));
    let second = run("3", &["--resume"]);
    assert!(second.status.success(), "{}", text(&second));
    assert_eq!(log_lines(&out), 6, "finished episodes are not redone");

    let results: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results.len(), 6);
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    for (task, label) in [("reach-easy", "Reaching (easy)"), ("open-door-kitchen", "Open Door (kitchen)")] {
        let of: Vec<&serde_json::Value> = results.iter().filter(|r| r["task"] == task).collect();
        assert_eq!(of.len(), 3);
        let rate = |key: &str| 100.0 * of.iter().filter(|r| r[key] == true).count() as f64 / 3.0;
        let row = table.lines().find(|l| l.starts_with(&format!("| {label} |"))).unwrap();
        assert_eq!(row, format!("| {label} | {:.1} | {:.1} |", rate("success"), rate("collided")));
    }
    assert!(table.contains("| **Average** |"));
    let png = image::open(out.join("success.png")).unwrap();
    assert!(png.width() > 400);
    // the same seeds give the same episodes
    let again_dir = dir.path().join("again");
    let again = m4d(&["eval", "--tasks", "reach-easy", "--trials", "1", "--out", again_dir.to_str().unwrap()]);
    assert!(again.status.success());
    let again: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(again_dir.join("results.json")).unwrap()).unwrap();
    let strip = |r: &serde_json::Value| {
        let mut r = r.clone();
        r.as_object_mut().unwrap().remove("wall_s");
        r
    };
    assert_eq!(strip(&again[0]), strip(results.iter().find(|r| r["task"] == "reach-easy" && r["trial"] == 0).unwrap()));
}

#[test]
fn unknown_names_and_another_runs_folder_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, expected) in [
        (vec!["eval", "--agents", "oracle", "--out", out], "valid: expert"),
        (vec!["eval", "--tasks", "juggle", "--out", out], "possible values: wbc-two-table, reach-easy"),
        (vec!["eval", "--object", "apple", "--out", out], "possible values: banana, croissant, eggplant"),
        (vec!["eval", "--placement", "moved", "--out", out], "possible values: nominal, shifted"),
        (
            vec!["collect", "--task", "reach-easy", "--episodes", "1", "--agent", "oracle", "--out", out],
            "valid: expert",
        ),
        (vec!["dataset", "info", out], "index.json"),
    ] {
        let output = m4d(&args);
        assert!(!output.status.success(), "{args:?}");
        assert!(text(&output).contains(expected), "{args:?}: {}", text(&output));
    }
    std::fs::write(dir.path().join("notes.txt"), "someone else's").unwrap();
    let output = m4d(&["eval", "--tasks", "reach-easy", "--trials", "1", "--resume", "--out", out]);
    assert!(!output.status.success() && text(&output).contains("not a sweep"), "{}", text(&output));
    let output = m4d(&["collect", "--task", "reach-easy", "--episodes", "1", "--resume", "--out", out]);
    assert!(!output.status.success() && text(&output).contains("not a dataset"), "{}", text(&output));
}

/// Asserts that `m4d collect` of one `reach-easy` episode with `flags` fails naming `expected`
/// and writes nothing.
fn assert_collection_refused(dir: &Path, flags: &[&str], expected: &str) {
    let out = dir.join("refused");
    let args = ["collect", "--task", "reach-easy", "--episodes", "1", "--out", out.to_str().unwrap()];
    let refused = m4d(&[&args[..], flags].concat());
    assert!(!refused.status.success() && text(&refused).contains(expected), "{flags:?}: {}", text(&refused));
    assert!(!out.exists(), "a refused collection writes nothing");
}

#[test]
fn noise_injected_demonstrations_execute_the_noise_and_record_the_experts_goals() {
    let dir = tempfile::tempdir().unwrap();
    let collect = |name: &str, noise: &str| {
        let out = dir.path().join(name);
        let args = ["collect", "--task", "reach-easy", "--episodes", "1", "--size", "16", "--goal-noise", noise];
        let output = m4d(&[&args[..], &["--keep-failures", "--out", out.to_str().unwrap()]].concat());
        assert!(output.status.success(), "{}", text(&output));
        m4d_policy::dataset::load_episodes(&out).unwrap()
    };
    let (clean_spec, clean) = collect("clean", "0");
    let (noisy_spec, noisy) = collect("noisy", "0.05");
    assert_eq!((clean_spec.goal_noise, noisy_spec.goal_noise), (0.0, 0.05));
    let (clean, noisy) = (&clean[0], &noisy[0]);
    // the same start state gives the expert's same first goal: the label is not the noisy one
    assert_eq!(clean.ee_goal[..9], noisy.ee_goal[..9]);
    assert_eq!(clean.proprio[..19], noisy.proprio[..19]);
    // and so are the joint velocities: what the expert's own goal makes from the state, looked
    // ahead, not what the noisy goal made
    assert!(noisy_spec.joint_velocity_relabelled && !clean_spec.joint_velocity_relabelled);
    assert_eq!(clean.joint_velocity[..12], noisy.joint_velocity[..12]);
    // the perturbed goals were executed: the robot went elsewhere
    let tcp_gap = (clean.proprio[10 * 19] - noisy.proprio[10 * 19]).abs()
        + (clean.proprio[10 * 19 + 1] - noisy.proprio[10 * 19 + 1]).abs();
    assert!(tcp_gap > 1e-3, "TCP 10 steps in differs by {tcp_gap} m only");
    assert_collection_refused(
        dir.path(),
        &["--goal-noise", "0.5"],
        "--goal-noise 0.5: a standard deviation from 0 to 0.2 m",
    );
}

#[test]
fn driven_demonstrations_follow_the_driver_and_record_the_experts_goals() {
    let dir = tempfile::tempdir().unwrap();
    let collect = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let args = ["collect", "--task", "reach-easy", "--episodes", "1", "--seed", "3", "--size", "32"];
        let output = m4d(&[&args[..], extra, &["--keep-failures", "--out", out.to_str().unwrap()]].concat());
        assert!(output.status.success(), "{}", text(&output));
        m4d_policy::dataset::load_episodes(&out).unwrap()
    };
    let (_, expert) = collect("expert", &[]);
    let (_, policy) = collect("policy", &["--agent", "m4diffuser"]);
    let (spec, driven) = collect("driven", &["--driver", "m4diffuser"]);
    assert_eq!((spec.agent.as_str(), spec.driver.as_deref()), ("expert", Some("m4diffuser")));
    let (expert, policy, driven) = (&expert[0], &policy[0], &driven[0]);
    // the policy drove: the states are its own, step for step
    assert_eq!(driven.proprio, policy.proprio);
    // the labels are the expert's: its first goal from the shared start, then its goals from
    // the policy's states, which are not the policy's own actions
    assert_eq!(driven.ee_goal[..9], expert.ee_goal[..9]);
    assert_ne!(driven.ee_goal, policy.ee_goal);
    // the joint velocities too: the expert's goal's command from each state, not the driver's
    assert!(spec.joint_velocity_relabelled);
    assert_eq!(driven.joint_velocity[..12], expert.joint_velocity[..12]);
    assert_ne!(driven.joint_velocity, policy.joint_velocity);
    // a driver that sends joint velocities is refused
    assert_collection_refused(dir.path(), &["--driver", "planner"], "must send ee_goal");
}

#[test]
fn a_sweep_refuses_a_per_task_policy_without_a_checkpoint_for_one_of_its_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let agent = dir.path().join("agent");
    std::fs::create_dir_all(agent.join("reach-easy")).unwrap();
    std::fs::copy("checkpoints/dp-single/config.json", agent.join("reach-easy/config.json")).unwrap();
    let out = dir.path().join("sweep");
    let output = m4d(&[
        "eval",
        "--agents",
        agent.to_str().unwrap(),
        "--tasks",
        "reach-easy,open-door-kitchen",
        "--trials",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    assert!(text(&output).contains("no checkpoint for the task 'open-door-kitchen'"), "{}", text(&output));
    assert!(!out.exists(), "nothing runs before the agents are checked");
}

#[test]
fn envs_in_lockstep_give_the_episodes_of_one_env_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = |envs: &str| {
        let out = dir.path().join(format!("envs-{envs}"));
        let args = ["eval", "--agents", "m4diffuser,dp-single,expert", "--tasks", "reach-easy", "--trials", "3"];
        let output =
            m4d(&[&args[..], &["--jobs", "1", "--envs-per-job", envs, "--out", out.to_str().unwrap()]].concat());
        assert!(output.status.success(), "{}", text(&output));
        let mut records: Vec<serde_json::Value> =
            serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
        for r in &mut records {
            r.as_object_mut().unwrap().remove("wall_s");
        }
        records
    };
    // two envs for three trials of each agent: finished episodes are refilled, the two policies'
    // episodes are batched beside the expert's
    let (alone, lockstep) = (sweep("1"), sweep("2"));
    assert_eq!(alone.len(), 9);
    assert_eq!(alone, lockstep);
    let refused = m4d(&["eval", "--envs-per-job", "0", "--out", dir.path().join("x").to_str().unwrap()]);
    assert!(!refused.status.success() && text(&refused).contains("--envs-per-job"), "{}", text(&refused));
}
