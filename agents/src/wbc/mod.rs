//! The whole-body control benchmark of the paper's Sec. IV-B/C (Tables I and II): move the
//! object from Table A to Table B in four phases (Nav A, Desk A, Nav B, Desk B) with one
//! scripted sequence of TCP goals shared by every controller, so that the controller alone
//! decides how the base and the arm move.

mod butterworth;
mod metrics;
mod runner;
mod script;

pub use butterworth::Butterworth;
pub use metrics::{EpisodeMetrics, MOTION_FILTER, MotionAnalysis, MotionStats, Phase};
pub use runner::{TrajectorySample, WbcEpisode, WbcOptions, run_episode, run_with_controller};
pub use script::{Stage, WbcScript};
