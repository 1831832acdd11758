//! The worker pool of sweeps and of the controller benchmark: scoped threads that take
//! numbered jobs in order, whichever is free next, each with state of its own (an env and its
//! GL context stay on the thread that made them).

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::{AgentError, Result};

/// The numbered jobs of a pool, handed out in order to whichever worker asks first.
#[derive(Debug)]
pub struct JobQueue {
    next: AtomicUsize,
    count: usize,
}

impl JobQueue {
    /// The next job nobody has taken, if any is left.
    pub fn take(&self) -> Option<usize> {
        let index = self.next.fetch_add(1, Ordering::Relaxed);
        (index < self.count).then_some(index)
    }
}

/// Runs `work(state, index)` for every index below `count` on up to `jobs` threads named
/// `name-k`, each of which makes its `state` with `init` first. A worker whose `init` or `work`
/// fails stops; the others carry on with the jobs left, and the first error is returned once
/// all have stopped (a thread that cannot start or that panics is an [`AgentError::Worker`]).
pub fn run_jobs<S>(
    count: usize,
    jobs: usize,
    name: &str,
    init: impl Fn() -> Result<S> + Sync,
    work: impl Fn(&mut S, usize) -> Result<()> + Sync,
) -> Result<()> {
    run_pool(count, jobs, name, init, |state, queue| {
        while let Some(index) = queue.take() {
            work(state, index)?;
        }
        Ok(())
    })
}

/// [`run_jobs`] for workers that take their jobs themselves from the [`JobQueue`] (several at
/// a time, say): `work(state, queue)` runs once per worker and returns when it has finished
/// the jobs it took and the queue has none left.
pub fn run_pool<S>(
    count: usize,
    jobs: usize,
    name: &str,
    init: impl Fn() -> Result<S> + Sync,
    work: impl Fn(&mut S, &JobQueue) -> Result<()> + Sync,
) -> Result<()> {
    let queue = JobQueue { next: AtomicUsize::new(0), count };
    let worker = || -> Result<()> {
        let mut state = init()?;
        work(&mut state, &queue)
    };
    std::thread::scope(|scope| -> Result<()> {
        let workers: Vec<_> = (0..jobs.min(count).max(1))
            .map(|k| std::thread::Builder::new().name(format!("{name}-{k}")).spawn_scoped(scope, worker))
            .collect::<std::io::Result<_>>()
            .map_err(|e| AgentError::Worker(format!("cannot start the worker threads: {e}")))?;
        let mut first = Ok(());
        for handle in workers {
            let outcome = handle.join().map_err(|_| AgentError::Worker("a worker panicked".into())).and_then(|r| r);
            if first.is_ok() {
                first = outcome;
            }
        }
        first
    })
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::run_jobs;
    use crate::error::AgentError;

    #[test]
    fn every_job_runs_once_with_its_workers_state() {
        let done = Mutex::new(Vec::new());
        run_jobs(
            10,
            3,
            "test",
            || Ok(std::thread::current().name().unwrap_or_default().to_owned()),
            |name, index| {
                assert!(name.starts_with("test-"));
                done.lock().unwrap().push(index);
                Ok(())
            },
        )
        .unwrap();
        let mut done = done.into_inner().unwrap();
        done.sort();
        assert_eq!(done, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn a_failing_job_stops_its_worker_and_is_returned_after_the_rest() {
        let done = Mutex::new(0);
        let outcome = run_jobs(
            6,
            2,
            "test",
            || Ok(()),
            |_, index| {
                if index == 1 {
                    return Err(AgentError::Worker("job 1 failed".into()));
                }
                *done.lock().unwrap() += 1;
                Ok(())
            },
        );
        assert!(matches!(outcome, Err(AgentError::Worker(ref m)) if m == "job 1 failed"), "{outcome:?}");
        assert_eq!(done.into_inner().unwrap(), 5, "the other worker ran the jobs left");
    }
}
