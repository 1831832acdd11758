//! The thread count of candle's kernels is computed once, not per matrix product: without
//! `RAYON_NUM_THREADS` it comes from parsing `/proc/cpuinfo`, and a policy episode that read
//! that file for every product spent about a fifth of its time in the kernel formatting it.
//! `strace` counts the opens of a policy rollout and of a few training steps, run as users run
//! them (the variable unset).

use std::path::Path;
use std::process::Command;

/// How many times a process run as `m4d args` (under `strace -f`) opened `/proc/cpuinfo`.
fn cpuinfo_opens(args: &[&str], log: &Path) -> usize {
    let status = Command::new("strace")
        .args(["-f", "-qq", "-e", "trace=open,openat", "-o"])
        .arg(log)
        .arg(env!("CARGO_BIN_EXE_m4d"))
        .args(args)
        .env_remove("RAYON_NUM_THREADS")
        .env_remove("CANDLE_NUM_THREADS")
        .status()
        .expect("strace runs (scripts/setup.sh installs it)");
    assert!(status.success(), "m4d {args:?} under strace: {status}");
    let trace = std::fs::read_to_string(log).expect("the strace log");
    trace.lines().filter(|line| line.contains("/proc/cpuinfo")).count()
}

#[test]
fn a_policy_rollout_and_training_read_the_cpu_count_at_most_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    // 60 steps of the shipped policy: 30 chunks sampled, each of hundreds of products
    let rollout = cpuinfo_opens(
        &[
            "rollout",
            "--task",
            "pick-place-easy",
            "--agent",
            "m4diffuser",
            "--seed",
            "100000",
            "--steps",
            "60",
            "--out",
            &path("rollout"),
        ],
        &dir.path().join("rollout.trace"),
    );
    assert!(rollout <= 1, "a 60-step policy rollout opened /proc/cpuinfo {rollout} times");

    let data = path("data");
    let collect = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args(["collect", "--task", "reach-easy", "--episodes", "1", "--size", "32", "--jobs", "1", "--out", &data])
        .output()
        .unwrap();
    assert!(collect.status.success(), "{}", String::from_utf8_lossy(&collect.stderr));
    let training = cpuinfo_opens(
        &[
            "train",
            "--config",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/m4diffuser-pick-place.json"),
            "--data",
            &data,
            "--train-steps",
            "4",
            "--out",
            &path("run"),
        ],
        &dir.path().join("train.trace"),
    );
    assert!(training <= 1, "4 training steps opened /proc/cpuinfo {training} times");
}
