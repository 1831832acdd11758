//! A folder that one command writes into is refused to a second writer, which names the
//! holder: two collections resumed into one dataset had left six episode files and three index
//! entries, and `dataset info` passed.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_second_collection_into_a_dataset_being_written_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let collect = |seed: &str| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_m4d"));
        command.args(["collect", "--task", "reach-easy", "--episodes", "3", "--size", "16", "--jobs", "1"]);
        command.args(["--seed", seed, "--resume", "--out"]).arg(&data);
        command
    };
    let mut first = collect("0").stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let started = Instant::now();
    while !data.join("index.json").exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "the first collection never wrote its index");
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = collect("100").output().unwrap();
    let message = String::from_utf8_lossy(&second.stderr);
    let first_status = first.wait().unwrap();
    assert!(first_status.success());
    assert!(!second.status.success(), "the second writer was let in");
    assert!(message.contains("in use by another writer") && message.contains("collect"), "{message}");
    // the first collection's episodes only
    let index: serde_json::Value = serde_json::from_slice(&std::fs::read(data.join("index.json")).unwrap()).unwrap();
    let seeds: Vec<u64> = index["episodes"].as_array().unwrap().iter().map(|e| e["seed"].as_u64().unwrap()).collect();
    assert!(seeds.iter().all(|s| *s < 3), "{seeds:?}");
    // free again once the first is done
    let after = collect("100").output().unwrap();
    assert!(after.status.success(), "{}", String::from_utf8_lossy(&after.stderr));
}
