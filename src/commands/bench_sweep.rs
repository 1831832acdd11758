//! The sweep part of `m4d bench`: episodes per minute of the shipped `pick-place-easy` policies
//! on one worker thread, envs stepped in lockstep (their chunks sampled as one batch) against
//! one env at a time, with the same seeds in one run; and whether the records agree.

use anyhow::Result;
use m4d_agents::sweep::{EpisodeRecord, Silent, Sweep, SweepSpec};
use m4d_env::TaskId;
use serde::Serialize;

/// The task the sweeps run.
const TASK: TaskId = TaskId::PickPlaceEasy;

/// One agent's sweep at one lockstep width.
#[derive(Serialize)]
pub struct SweepReport {
    /// The agent (its `checkpoints/<agent>/pick-place-easy/` policy).
    pub agent: String,
    /// Envs the worker stepped in lockstep.
    pub envs_per_job: usize,
    /// Episodes run.
    pub episodes: u64,
    /// Episodes per minute on one worker thread.
    pub episodes_per_minute: f64,
    /// Against one env at a time in the same run.
    pub ratio_to_one_env: f64,
    /// Whether every record equals the one-env-at-a-time sweep's (wall times aside).
    pub same_records: bool,
}

/// The records without their wall times, sorted, for comparing sweeps.
fn comparable(mut records: Vec<EpisodeRecord>) -> Vec<EpisodeRecord> {
    for r in &mut records {
        r.wall_s = 0.0;
    }
    records.sort_by_key(|r| r.trial);
    records
}

/// Episodes per minute and the records of `trials` episodes of `agent` with `envs` in lockstep.
fn sweep(agent: &str, trials: u64, envs: usize) -> Result<(f64, Vec<EpisodeRecord>)> {
    let image_size = m4d_agents::registry::make(agent, TASK, Default::default())?.image_size().unwrap_or(96);
    let sweep = Sweep {
        spec: SweepSpec {
            controller: m4d_controllers::Preset::RemQp,
            object: Default::default(),
            placement: Default::default(),
            seed_base: 100_000,
            render: true,
            image_size,
        },
        tasks: vec![TASK],
        agents: vec![agent.to_owned()],
        trials,
        jobs: 1,
        envs_per_job: envs,
        video: false,
        video_height: 0,
    };
    let dir = tempfile::tempdir()?;
    let started = std::time::Instant::now();
    let records = sweep.run(dir.path(), false, &Silent)?;
    Ok((60.0 * trials as f64 / started.elapsed().as_secs_f64(), comparable(records)))
}

/// Sweeps of each shipped `pick-place-easy` policy at 1 env and at each of `widths`.
pub fn bench_sweeps(quick: bool) -> Result<Vec<SweepReport>> {
    let (agents, widths, trials): (&[&str], &[usize], u64) =
        if quick { (&["m4diffuser"], &[2], 2) } else { (&["m4diffuser", "dp-multi-remqp"], &[4, 8, 16], 16) };
    let mut reports = Vec::new();
    for agent in agents {
        m4d_agents::registry::check(agent, &[TASK])?;
        let (alone, reference) = sweep(agent, trials, 1)?;
        reports.push(SweepReport {
            agent: agent.to_string(),
            envs_per_job: 1,
            episodes: trials,
            episodes_per_minute: alone,
            ratio_to_one_env: 1.0,
            same_records: true,
        });
        for &envs in widths {
            let (rate, records) = sweep(agent, trials, envs)?;
            reports.push(SweepReport {
                agent: agent.to_string(),
                envs_per_job: envs,
                episodes: trials,
                episodes_per_minute: rate,
                ratio_to_one_env: rate / alone,
                same_records: records == reference,
            });
        }
    }
    Ok(reports)
}
