//! Success and collision rates of a sweep's records, and the markdown table of them in the
//! layout of the paper's Table III.

use m4d_agents::sweep::EpisodeRecord;
use m4d_env::TaskId;

/// Success and collision rates of one agent on one task.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Rates {
    /// Episodes counted.
    pub episodes: usize,
    /// Success rate (%).
    pub success: f64,
    /// Collision rate (%).
    pub collision: f64,
}

/// The rates of `agent` on `task` among `records` (None when it has no episodes there).
pub fn rates(records: &[EpisodeRecord], task: TaskId, agent: &str) -> Option<Rates> {
    let of: Vec<&EpisodeRecord> = records.iter().filter(|r| r.task == task && r.agent == agent).collect();
    if of.is_empty() {
        return None;
    }
    let percent = |n: usize| 100.0 * n as f64 / of.len() as f64;
    Some(Rates {
        episodes: of.len(),
        success: percent(of.iter().filter(|r| r.outcome.success).count()),
        collision: percent(of.iter().filter(|r| r.outcome.collided).count()),
    })
}

/// The mean rates of `agent` over the tasks it has episodes on (Table III's Average row).
pub fn average(records: &[EpisodeRecord], tasks: &[TaskId], agent: &str) -> Option<Rates> {
    let all: Vec<Rates> = tasks.iter().filter_map(|&t| rates(records, t, agent)).collect();
    if all.is_empty() {
        return None;
    }
    let n = all.len() as f64;
    Some(Rates {
        episodes: all.iter().map(|r| r.episodes).sum(),
        success: all.iter().map(|r| r.success).sum::<f64>() / n,
        collision: all.iter().map(|r| r.collision).sum::<f64>() / n,
    })
}

/// The markdown table: one row per task and the average, a success and a collision column
/// per agent.
pub fn table(records: &[EpisodeRecord], tasks: &[TaskId], agents: &[&str]) -> String {
    let mut out = String::from("| Task |");
    for agent in agents {
        out += &format!(" {agent} Success (%) | {agent} Coll. (%) |");
    }
    out += "\n|---|";
    out += &"---:|---:|".repeat(agents.len());
    out += "\n";
    let cell = |r: Option<Rates>| match r {
        Some(r) => format!(" {:.1} | {:.1} |", r.success, r.collision),
        None => " - | - |".to_owned(),
    };
    for &task in tasks {
        out += &format!("| {} |", task.label());
        for agent in agents {
            out += &cell(rates(records, task, agent));
        }
        out += "\n";
    }
    out += "| **Average** |";
    for agent in agents {
        out += &cell(average(records, tasks, agent));
    }
    out += "\n";
    out
}
