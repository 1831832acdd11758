//! Diffusion policies for whole-body mobile manipulation.
//!
//! This crate knows nothing of MuJoCo: it sees vectors, tensors, episodes and configs. It holds
//! the pieces that the policies are built from, starting with the min-max normalizer that every
//! checkpoint carries.

pub mod atomic;
pub mod config;
pub mod dataset;
pub mod differences;
pub mod ema;
pub mod error;
pub mod folder_lock;
pub mod inference;
pub mod init;
pub mod model;
pub mod nets;
pub mod normalizer;
pub mod rotation;
pub mod scheduler;
pub mod train;

pub use config::{ActionSpace, DiffusionConfig, Network};
pub use ema::EmaSchedule;
pub use error::{PolicyError, Result};
pub use inference::{DiffusionPolicy, PolicyInput};
pub use model::{DiffusionModel, ObsBatch};
pub use normalizer::MinMaxNormalizer;
pub use scheduler::NoiseSchedule;
