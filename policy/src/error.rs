//! The policy crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the policy layer.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// Input data has the wrong shape.
    #[error("{what}: expected {expected} values, got {got}")]
    Shape { what: String, expected: usize, got: usize },
    /// Input data holds a NaN or infinite value.
    #[error("{what}: value {index} is {value}, expected a finite number")]
    NonFinite { what: String, index: usize, value: f64 },
    /// A file could not be read, written or parsed.
    #[error("{path}: {reason}")]
    File { path: PathBuf, reason: String },
    /// A tensor operation failed.
    #[error("tensor: {0}")]
    Tensor(#[from] candle_core::Error),
    /// Sampling produced an empty action chunk (a config with a zero-length horizon).
    #[error("the policy produced no actions")]
    NoActions,
    /// Training stopped: the loss is not finite.
    #[error("the training loss became {loss} at step {step}; the last good checkpoint is kept")]
    NonFiniteLoss { step: u64, loss: f32 },
    /// A dataset cannot be written or resumed as asked.
    #[error("{0}")]
    Dataset(String),
    /// A configuration value is invalid.
    #[error("config field '{field}': {reason}")]
    Config { field: &'static str, reason: String },
    /// A field of a saved file is invalid.
    #[error("{path}: field '{field}' {reason}")]
    InvalidField { path: PathBuf, field: &'static str, reason: String },
}

/// Shorthand for results of this crate.
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
