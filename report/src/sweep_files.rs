//! The files a finished sweep leaves in its folder beside its log.

use std::path::Path;

use m4d_agents::sweep::EpisodeRecord;
use m4d_env::TaskId;
use m4d_policy::atomic::write_atomic;

use crate::error::{ReportError, Result};

/// Every record, as pretty JSON.
pub const RESULTS_FILE: &str = "results.json";
/// The markdown table of [`crate::table`].
pub const TABLE_FILE: &str = "table.md";
/// The bar plot of [`crate::bar_plot`].
pub const PLOT_FILE: &str = "success.png";

/// Writes `results.json`, `table.md` and `success.png` of a sweep's `records` into `out`, each
/// atomically, and returns the table. `agents` are the names the records carry, in the
/// table's column order.
pub fn write_sweep_report(out: &Path, records: &[EpisodeRecord], tasks: &[TaskId], agents: &[&str]) -> Result<String> {
    let json = serde_json::to_string_pretty(records).expect("records serialize");
    write_atomic(&out.join(RESULTS_FILE), json.as_bytes())?;
    let table = crate::table(records, tasks, agents);
    write_atomic(&out.join(TABLE_FILE), table.as_bytes())?;
    let plot_path = out.join(PLOT_FILE);
    let plot = crate::bar_plot(records, tasks, agents)?;
    let mut png = Vec::new();
    plot.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|source| ReportError::Encode { path: plot_path.clone(), source })?;
    write_atomic(&plot_path, &png)?;
    Ok(table)
}
