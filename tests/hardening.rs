//! Bad input and interrupted runs from the command line: every case is a clear error naming
//! what is wrong, nothing already on disk is lost, and the process never panics or aborts.

use std::path::Path;
use std::process::{Command, Output};

fn m4d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_m4d")).args(args).output().expect("run m4d")
}

fn text(output: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr))
}

/// Fails with a message containing every one of `expected`, without a panic.
fn assert_refused(output: &Output, expected: &[&str]) {
    let message = text(output);
    assert!(!output.status.success(), "accepted: {message}");
    // 1 for the command's errors, 2 for clap's argument errors; never a signal (abort)
    assert!(matches!(output.status.code(), Some(1 | 2)), "an error exit, not a crash: {message}");
    assert!(!message.contains("panicked"), "{message}");
    for part in expected {
        assert!(message.contains(part), "{part:?} not in: {message}");
    }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut all: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    all.sort();
    all
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.path().is_file() {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
}

/// A dataset of one `reach-easy` demonstration with the wrist camera at 32 px, in `dir/data`.
fn one_demonstration(dir: &Path) -> std::path::PathBuf {
    let data = dir.join("data");
    let collected = m4d(&[
        "collect",
        "--task",
        "reach-easy",
        "--episodes",
        "1",
        "--size",
        "32",
        "--cameras",
        "wrist",
        "--out",
        data.to_str().unwrap(),
    ]);
    assert!(collected.status.success(), "{}", text(&collected));
    data
}

/// One demonstration under `dir` and a two-step run trained on it: (the dataset, the run).
fn a_trained_run(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let data = one_demonstration(dir);
    let run = dir.join("run");
    let trained = train_two_steps(&data, &run, &[]);
    assert!(trained.status.success(), "{}", text(&trained));
    (data, run)
}

/// `m4d train` of the `dp-single` config on `data` for 2 steps into `run`, with `extra` flags.
fn train_two_steps(data: &Path, run: &Path, extra: &[&str]) -> Output {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dp-single.json");
    let args = [
        "train",
        "--config",
        config.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--train-steps",
        "2",
        "--out",
        run.to_str().unwrap(),
    ];
    m4d(&[&args[..], extra].concat())
}

#[test]
fn sweep_ranges_are_checked_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let eval = |extra: &[&str], name: &str| {
        let o = out(name);
        m4d(&[&["eval", "--tasks", "reach-easy", "--agents", "expert", "--out", o.as_str()], extra].concat())
    };
    assert_refused(&eval(&["--jobs", "100000"], "a"), &["--jobs 100000", "1 to 256"]);
    assert_refused(&eval(&["--jobs", "0"], "b"), &["--jobs 0"]);
    assert_refused(&eval(&["--trials", "18446744073709551615"], "c"), &["--trials 18446744073709551615"]);
    assert_refused(&eval(&["--seed", "18446744073709551615", "--trials", "2"], "d"), &["--seed 18446744073709551615"]);
    assert_refused(&eval(&["--size", "0", "--render"], "e"), &["--size 0"]);
    let collect = m4d(&[
        "collect",
        "--task",
        "reach-easy",
        "--episodes",
        "2",
        "--seed",
        "18446744073709551615",
        "--size",
        "32",
        "--out",
        out("f").as_str(),
    ]);
    assert_refused(&collect, &["--seed 18446744073709551615", "--episodes 2"]);
}

#[test]
fn a_sweep_that_ran_no_episode_does_not_block_the_next_and_a_torn_record_is_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = out.to_str().unwrap();
    let base = ["eval", "--tasks", "reach-easy", "--agents", "expert", "--out", o];
    // images larger than the scene's offscreen buffer: the first env fails after sweep.json
    let failed = m4d(&[&base[..], &["--trials", "1", "--render", "--size", "1000"]].concat());
    assert!(!failed.status.success() && text(&failed).contains("1000"), "{}", text(&failed));
    assert!(out.join("sweep.json").exists());
    // a retry into the folder runs, with or without --resume
    let retried = m4d(&[&base[..], &["--trials", "1"]].concat());
    assert!(retried.status.success(), "{}", text(&retried));
    // a kill mid-write leaves a torn last line; the resumed sweep drops it and appends whole lines
    let log = out.join("results.jsonl");
    let mut bytes = std::fs::read(&log).unwrap();
    bytes.extend_from_slice(br#"{"task":"reach-easy","agent":"exp"#);
    std::fs::write(&log, &bytes).unwrap();
    let resumed = m4d(&[&base[..], &["--trials", "2", "--resume"]].concat());
    assert!(resumed.status.success(), "{}", text(&resumed));
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    let trials: Vec<u64> = lines.iter().map(|r| r["trial"].as_u64().unwrap()).collect();
    assert_eq!(trials, [0, 1], "every record whole, none lost");
}

#[test]
fn train_never_overwrites_a_checkpoint_it_was_not_asked_to() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("checkpoints/dp-single");
    let run = dir.path().join("run");
    copy_dir(&shipped, &run);
    let before = files(&run);
    let data = one_demonstration(dir.path());
    let train = |extra: &[&str]| train_two_steps(&data, &run, extra);
    assert_refused(&train(&[]), &["holds a checkpoint", "--overwrite", "model.safetensors"]);
    assert_refused(&train(&["--resume"]), &["--resume", "train_state.json", "model.safetensors"]);
    assert_refused(&train(&["--save-every", "0"]), &["--save-every"]);
    assert_refused(&train(&["--eval-trials", "0"]), &["--eval-trials"]);
    assert_eq!(files(&run), before, "the checkpoint is untouched");
    let replaced = train(&["--overwrite"]);
    assert!(replaced.status.success(), "{}", text(&replaced));
    assert!(run.join("train_state.json").exists());
    assert_ne!(
        std::fs::read(run.join("model.safetensors")).unwrap(),
        before.iter().find(|f| f.0 == "model.safetensors").unwrap().1
    );
}

#[test]
fn flipped_bytes_in_a_checkpoint_are_named_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = a_trained_run(dir.path());
    let model = run.join("model.safetensors");
    let mut bytes = std::fs::read(&model).unwrap();
    let last = bytes.len() - 5;
    bytes[last] ^= 0x40;
    std::fs::write(&model, &bytes).unwrap();
    let replay = m4d(&["dataset", "replay", data.to_str().unwrap(), "--checkpoint", run.to_str().unwrap()]);
    assert_refused(&replay, &["model.safetensors", "checksum", "corrupt"]);
}

#[test]
fn a_checkpoint_without_its_checksum_and_with_overwritten_bytes_is_refused_not_replayed_as_nan() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = a_trained_run(dir.path());
    // the file as an older version wrote it (no checksum in the header), then 1000 bytes of its
    // tensor data overwritten
    let model = run.join("model.safetensors");
    let bytes = std::fs::read(&model).unwrap();
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + header_len]).unwrap();
    header.as_object_mut().unwrap().remove("__metadata__");
    let mut text_header = serde_json::to_vec(&header).unwrap();
    while !text_header.len().is_multiple_of(8) {
        text_header.push(b' ');
    }
    let mut body = bytes[8 + header_len..].to_vec();
    body[..1000].fill(0xff);
    let rewritten = [&(text_header.len() as u64).to_le_bytes()[..], &text_header, &body].concat();
    std::fs::write(&model, rewritten).unwrap();
    let replay = m4d(&["dataset", "replay", data.to_str().unwrap(), "--checkpoint", run.to_str().unwrap()]);
    assert_refused(&replay, &["model.safetensors", "not finite", "corrupt"]);
}

#[test]
fn bench_checks_its_arguments_before_measuring() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-configs");
    let out = dir.path().join("bench.json");
    let refused =
        m4d(&["bench", "--quick", "--policy-configs", missing.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_refused(&refused, &["--policy-configs", "no-configs"]);
    // refused before the first measurement is printed
    assert!(!text(&refused).contains("Env::step"), "{}", text(&refused));
    let refused = m4d(&["bench", "--quick", "--out", dir.path().to_str().unwrap()]);
    assert_refused(&refused, &["--out", "is a folder"]);
    assert!(!text(&refused).contains("Env::step") && !out.exists());
}

#[test]
fn lists_that_name_one_item_twice_and_runs_into_a_dataset_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = one_demonstration(dir.path());
    let d = data.to_str().unwrap();
    // the same folder spelled another way
    let twice = format!("{d},{}/./data", dir.path().display());
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    assert_refused(
        &m4d(&["eval", "--agents", "expert,expert", "--tasks", "reach-easy", "--trials", "1", "--out", o]),
        &["--agents", "'expert' is listed twice"],
    );
    assert_refused(
        &m4d(&["eval", "--tasks", "reach-easy,reach-easy", "--trials", "1", "--out", o]),
        &["--tasks", "'reach-easy' is listed twice"],
    );
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/dp-single.json");
    assert_refused(&m4d(&["train", "--config", config, "--data", &twice, "--out", o]), &["--data", "listed twice"]);
    let export = ["dataset", "export", "--format", "lerobot", d, &twice[d.len() + 1..], "--out", o];
    assert_refused(&m4d(&export), &["listed twice"]);
    assert!(!out.exists(), "a refused command writes nothing");
    // a run is never written among a dataset's episodes, not even with --overwrite
    let before = files(&data);
    assert_refused(
        &m4d(&["train", "--config", config, "--data", d, "--out", d, "--overwrite"]),
        &["is a dataset", "index.json"],
    );
    assert_eq!(files(&data), before);
}

#[test]
fn a_resumed_video_sweep_writes_the_videos_a_killed_run_left_out_and_bad_sizes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let o = out.to_str().unwrap();
    let sweep = ["eval", "--agents", "expert", "--tasks", "reach-easy", "--trials", "1", "--video"];
    let refused = m4d(&[&sweep[..], &["--video-size", "8", "--out", o]].concat());
    assert_refused(&refused, &["--video-size", "64 to 960"]);
    assert!(!out.exists(), "a refused sweep writes nothing");
    let first = m4d(&[&sweep[..], &["--video-size", "96", "--out", o]].concat());
    assert!(first.status.success(), "{}", text(&first));
    let videos = out.join("videos");
    let mp4 = std::fs::read_dir(&videos).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().unwrap() == "mp4");
    let mp4 = mp4.expect("an MP4 of the episode");
    let results = std::fs::read(out.join("results.json")).unwrap();
    // as if the run had been killed after the record was logged but before the video was written
    std::fs::remove_file(&mp4).unwrap();
    let resumed = m4d(&[&sweep[..], &["--video-size", "96", "--out", o, "--resume"]].concat());
    assert!(resumed.status.success(), "{}", text(&resumed));
    assert!(mp4.is_file(), "the missing video was written on resume");
    let records: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let before: serde_json::Value = serde_json::from_slice(&results).unwrap();
    let strip = |mut v: serde_json::Value| {
        for r in v.as_array_mut().unwrap() {
            r.as_object_mut().unwrap().remove("wall_s");
        }
        v
    };
    assert_eq!(strip(records), strip(before), "the episode ran again with the same record");
}

#[test]
fn a_loss_that_blows_up_before_the_first_checkpoint_says_none_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let data = one_demonstration(dir.path());
    let shipped =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dp-single.json")).unwrap();
    let mut config: serde_json::Value = serde_json::from_str(&shipped).unwrap();
    config["learning_rate"] = serde_json::json!(1e30);
    let config_path = dir.path().join("diverging.json");
    std::fs::write(&config_path, config.to_string()).unwrap();
    let run = dir.path().join("run");
    let args = ["train", "--config", config_path.to_str().unwrap(), "--data", data.to_str().unwrap()];
    let output = m4d(&[&args[..], &["--train-steps", "20", "--out", run.to_str().unwrap()]].concat());
    assert_refused(&output, &["the training loss became", "no checkpoint was written"]);
    assert!(!text(&output).contains("is kept"), "{}", text(&output));
    assert!(!run.join("model.safetensors").exists(), "nothing claims to be a checkpoint");
}
