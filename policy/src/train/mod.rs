//! Training: demonstration windows with random-crop augmentation, AdamW with linear warm-up
//! and cosine decay, EMA weights, checkpoints that resume, and NaN detection.

pub mod checkpoint;
pub mod samples;
pub mod trainer;

pub use checkpoint::{Checkpoint, Normalizers};
pub use samples::TrainingData;
pub use trainer::{Trainer, learning_rate};
