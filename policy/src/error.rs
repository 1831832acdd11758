//! The policy crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the policy layer.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// Input data has the wrong shape.
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        /// What the data is.
        what: String,
        /// The values expected.
        expected: usize,
        /// The values given.
        got: usize,
    },
    /// Input data holds a NaN or infinite value.
    #[error("{what}: value {index} is {value}, expected a finite number")]
    NonFinite {
        /// What the data is.
        what: String,
        /// The index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A file or folder could not be read, written or created.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (`read`, `write`, `create the folder`, ...).
        action: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file's content does not parse or is not of the expected layout.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A tensor operation failed.
    #[error("tensor: {0}")]
    Tensor(#[from] candle_core::Error),
    /// Policies asked to act together that cannot (they hold different weights).
    #[error("policies cannot act together: {0}")]
    Batch(String),
    /// Sampling produced an empty action chunk (a config with a zero-length horizon).
    #[error("the policy produced no actions")]
    NoActions,
    /// Training stopped: the loss is not finite. `kept` is the step of the run's last
    /// checkpoint, which stays as it was (none when the run had not saved one yet).
    #[error("the training loss became {loss} at step {step}; {}", kept_checkpoint(*kept))]
    NonFiniteLoss {
        /// The step at which it happened.
        step: u64,
        /// The loss.
        loss: f32,
        /// The step of the checkpoint kept, if any.
        kept: Option<u64>,
    },
    /// Another process is writing into the folder (see [`crate::folder_lock::FolderLock`]).
    #[error("{}: in use by another writer ({holder}); wait for it to finish, or choose another folder", dir.display())]
    FolderInUse {
        /// The folder.
        dir: PathBuf,
        /// Who holds it: its process id and command.
        holder: String,
    },
    /// A dataset folder cannot be written or resumed as asked.
    #[error("{}: {problem}", dir.display())]
    DatasetFolder {
        /// The folder.
        dir: PathBuf,
        /// Why not (not empty, no index, another spec).
        problem: String,
    },
    /// An episode of this seed is already in the dataset.
    #[error("episode seed {seed} is already in the dataset")]
    DuplicateEpisode {
        /// The seed.
        seed: u64,
    },
    /// Training was given no episodes.
    #[error("the dataset has no episodes")]
    EmptyDataset,
    /// An episode has more distinct phases than its file can index.
    #[error("an episode has more than 256 phases")]
    TooManyPhases,
    /// An episode file could not be encoded.
    #[error("episode file: {0}")]
    Encode(#[from] safetensors::SafeTensorError),
    /// A configuration value is invalid.
    #[error("config field '{field}': {reason}")]
    Config {
        /// The config field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A field of a saved file is invalid.
    #[error("{path}: field '{field}' {reason}")]
    InvalidField {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

impl PolicyError {
    /// An [`PolicyError::Io`] error on `path` while doing `action`.
    pub fn io(path: &std::path::Path, action: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_owned();
        move |source| PolicyError::Io { path, action, source }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;

/// What a run that stopped on a non-finite loss still has.
fn kept_checkpoint(kept: Option<u64>) -> String {
    match kept {
        Some(step) => format!("the checkpoint of step {step} is kept"),
        None => "no checkpoint was written (lower the learning rate, or check the data's values)".to_owned(),
    }
}
