//! Reports of evaluation sweeps, shared by `m4d eval`, `m4d train` and the Python package:
//! the success and collision rates in the layout of the paper's Table III, a bar plot of them,
//! and the files a sweep folder ends with (`results.json`, `table.md`, `success.png`).
//!
//! Table III's layout from the records of a finished sweep (`m4d eval --out out/eval`):
//!
//! ```no_run
//! use m4d_agents::EpisodeRecord;
//! use m4d_env::TaskId;
//!
//! let text = std::fs::read_to_string("out/eval/results.json")?;
//! let records: Vec<EpisodeRecord> = serde_json::from_str(&text)?;
//! println!("{}", m4d_report::table(&records, &[TaskId::PickPlaceEasy], &["m4diffuser", "expert"]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub(crate) mod bar_plot;
pub mod canvas;
pub(crate) mod error;
pub(crate) mod rates;
pub(crate) mod sweep_files;

pub use bar_plot::bar_plot;
pub use error::{ReportError, Result};
pub use rates::{Rates, average, rates, table};
pub use sweep_files::write_sweep_report;
