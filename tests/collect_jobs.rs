//! `m4d collect --jobs N` writes the same episode files and index as one job: each worker
//! records in an env of its own, an episode depends only on its seed, and one writer adds
//! them in seed order.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn collect(out: &Path, jobs: &str) {
    let output = Command::new(env!("CARGO_BIN_EXE_m4d"))
        .args([
            "collect",
            "--task",
            "reach-easy",
            "--episodes",
            "3",
            "--seed",
            "5",
            "--size",
            "16",
            "--keep-failures",
            "--jobs",
            jobs,
        ])
        .arg("--out")
        .arg(out)
        .output()
        .expect("run m4d");
    assert!(output.status.success(), "--jobs {jobs}: {}", String::from_utf8_lossy(&output.stderr));
}

/// Every file of `dir` by name, with its bytes (but the lock file, which names its process).
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != m4d_policy::folder_lock::LOCK_FILE)
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect()
}

#[test]
fn two_jobs_write_the_files_of_one() {
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    collect(&one, "1");
    collect(&two, "2");
    let (one, two) = (files(&one), files(&two));
    assert_eq!(one.keys().collect::<Vec<_>>(), two.keys().collect::<Vec<_>>());
    assert_eq!(one.len(), 4, "three episodes and the index: {:?}", one.keys());
    for (name, bytes) in &one {
        assert!(bytes == &two[name], "{name} differs between one job and two");
    }
}
