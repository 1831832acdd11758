//! Diffusion policies for whole-body mobile manipulation.
//!
//! This crate knows nothing of MuJoCo: it sees vectors, tensors, episodes and configs. It holds
//! the pieces that the policies are built from, starting with the min-max normalizer that every
//! checkpoint carries.

pub mod error;
pub mod normalizer;

pub use error::{PolicyError, Result};
pub use normalizer::MinMaxNormalizer;
