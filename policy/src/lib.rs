//! Diffusion policies for whole-body mobile manipulation.
//!
//! This crate knows nothing of MuJoCo: it sees vectors, tensors, episodes and configs. It holds
//! the pieces that the policies are built from, starting with the min-max normalizer that every
//! checkpoint carries.
//!
//! The normalizer maps each dimension's recorded range onto [-1, 1] and back:
//!
//! ```
//! use m4d_policy::MinMaxNormalizer;
//!
//! let rows = [[0.0, 10.0], [2.0, 30.0]];
//! let normalizer = MinMaxNormalizer::fit(rows.iter().map(|row| row.as_slice()))?;
//! assert_eq!(normalizer.normalize(&[1.0, 30.0])?, vec![0.0, 1.0]);
//! assert_eq!(normalizer.denormalize(&[-1.0, 0.0])?, vec![0.0, 20.0]);
//! # Ok::<(), m4d_policy::PolicyError>(())
//! ```

pub mod atomic;
pub(crate) mod config;
pub mod dataset;
pub mod differences;
pub(crate) mod ema;
pub(crate) mod error;
pub mod folder_lock;
pub(crate) mod inference;
pub mod init;
pub mod model;
pub mod nets;
pub(crate) mod normalizer;
pub(crate) mod rotation;
pub(crate) mod scheduler;
pub mod train;

pub use config::{ActionSpace, DiffusionConfig, Network};

/// The version of the policies' inference arithmetic. Within a version, a checkpoint acts the
/// same, bit for bit, on the same machine; it goes up whenever a change to the networks' ops
/// changes the bits of their outputs (2: matrix products computed alike whatever the batch),
/// so that sweeps made under another version are known to be stale (`m4d info --json`
/// reports it).
pub const INFERENCE_VERSION: u32 = 2;
pub use ema::EmaSchedule;
pub use error::{PolicyError, Result};
pub use inference::{DiffusionPolicy, PolicyInput};
pub use model::{DiffusionModel, ObsBatch};
pub use normalizer::MinMaxNormalizer;
pub use scheduler::NoiseSchedule;
