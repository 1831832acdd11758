//! Training: demonstration windows with random-crop augmentation, AdamW with linear warm-up
//! and cosine decay, EMA weights, checkpoints that resume, NaN detection, and open-loop replay
//! of the training windows; and HoMeR's keypose policy.

pub mod adam_ema;
pub mod checkpoint;
pub mod keypose;
pub mod micro_batch;
pub mod replay;
pub mod samples;
pub mod trainer;

pub use checkpoint::{Checkpoint, Normalizers};
pub use replay::{replay_error, replay_errors};
pub use samples::TrainingData;
pub use trainer::{Trainer, learning_rate};
