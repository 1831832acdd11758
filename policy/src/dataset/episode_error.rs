//! What can be wrong with an episode file: its container, its metadata, its tensors, or its
//! agreement with the dataset index that lists it.

use safetensors::tensor::Dtype;

/// Why an episode file is not a valid episode (of its dataset).
#[derive(Debug, thiserror::Error)]
pub enum EpisodeFileError {
    /// The file cannot be read.
    #[error("cannot read: {0}")]
    Read(#[source] std::io::Error),
    /// The bytes are not a whole safetensors file (truncated, say).
    #[error("not a complete safetensors file ({0})")]
    Container(#[source] safetensors::SafeTensorError),
    /// The header lacks the episode's metadata.
    #[error("the header has no 'episode' metadata")]
    NoMetadata,
    /// The episode's metadata does not parse.
    #[error("metadata 'episode': {0}")]
    Metadata(#[source] serde_json::Error),
    /// The file is of another format version.
    #[error("format '{found}', expected '{expected}'")]
    Format {
        /// The format the file names.
        found: String,
        /// The format this build reads.
        expected: &'static str,
    },
    /// A tensor the metadata implies is absent.
    #[error("tensor '{0}' is missing")]
    MissingTensor(String),
    /// A tensor has another type or shape than the metadata implies.
    #[error("tensor '{name}' is {dtype:?} {shape:?}, expected {expected_dtype:?} {expected_shape:?}")]
    TensorLayout {
        /// The tensor.
        name: String,
        /// Its type.
        dtype: Dtype,
        /// Its shape.
        shape: Vec<usize>,
        /// The type expected.
        expected_dtype: Dtype,
        /// The shape expected.
        expected_shape: Vec<usize>,
    },
    /// A phase index names no phase.
    #[error("phase index {index} beyond the {phases} phase names")]
    PhaseIndex {
        /// The index found.
        index: u8,
        /// The phase names there are.
        phases: usize,
    },
    /// A proprioception or action tensor holds NaN or an infinity.
    #[error("tensor '{tensor}' holds {value} at step {step}, column {column}: expected finite values")]
    NotFinite {
        /// The tensor.
        tensor: &'static str,
        /// The value.
        value: f32,
        /// Its step.
        step: usize,
        /// Its column.
        column: usize,
    },
    /// The point clouds' steps are not ascending within the episode.
    #[error("tensor 'cloud.step' {steps:?}: expected ascending steps below {limit}")]
    CloudSteps {
        /// The steps found.
        steps: Vec<u32>,
        /// The episode's length.
        limit: usize,
    },
    /// A point cloud holds NaN or an infinity.
    #[error("tensor 'cloud.points' holds {value} at cloud {cloud}: expected finite values")]
    CloudNotFinite {
        /// The value.
        value: f32,
        /// The cloud it is in.
        cloud: usize,
    },
    /// The file's checksum differs from the index's.
    #[error("checksum {found:08x} differs from the index's {indexed:08x}: the file is corrupt")]
    Checksum {
        /// The file's CRC-32.
        found: u32,
        /// The index's.
        indexed: u32,
    },
    /// Seed, steps or success differ from the index entry.
    #[error("seed, steps or success differ from the index")]
    IndexMismatch,
    /// Task, agent, cameras or image size differ from the dataset's.
    #[error("task, agent, cameras or image size differ from the dataset's")]
    SpecMismatch,
    /// The point clouds have another size than the dataset's.
    #[error("point clouds of {found} points, the dataset's have {expected}")]
    CloudPoints {
        /// The episode's points per cloud.
        found: usize,
        /// The dataset's.
        expected: usize,
    },
}
