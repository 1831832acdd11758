//! The threaded sweep under load: HoMeR sweeps (point clouds, three cameras, two workers, each
//! with its own GL context and policy) run back to back beside a competing CPU load, as the
//! sweep that once died with SIGSEGV did (concurrent draws into llvmpipe). Every sweep must end
//! by itself, never by a signal, with every record written.

use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Sweeps run back to back; each has two tasks of one trial on two workers.
const SWEEPS: u64 = 3;

/// Threads that keep the cores busy while the sweeps run, until dropped.
struct CompetingLoad {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl CompetingLoad {
    fn start(threads: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..threads)
            .map(|k| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = k as u64 + 1;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                        }
                        std::hint::black_box(x);
                    }
                })
            })
            .collect();
        Self { stop, threads }
    }
}

impl Drop for CompetingLoad {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

#[test]
fn homer_sweeps_on_two_workers_under_load_end_without_a_signal() {
    let dir = tempfile::tempdir().unwrap();
    let _load = CompetingLoad::start(2);
    for k in 0..SWEEPS {
        let out = dir.path().join(format!("sweep-{k}"));
        let seed = (530_000 + 10 * k).to_string();
        let output = Command::new(env!("CARGO_BIN_EXE_m4d"))
            .args(["eval", "--agents", "homer", "--tasks", "reach-easy,open-door-kitchen", "--trials", "1"])
            .args(["--seed", &seed, "--jobs", "2", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let message = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
        assert!(output.status.code() == Some(0), "sweep {k} ended with {:?}: {message}", output.status);
        let records = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
        assert_eq!(records.lines().count(), 2, "sweep {k}: every episode recorded");
    }
}
