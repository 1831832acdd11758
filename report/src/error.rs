//! The report crate's error type.

/// What can go wrong in drawing or writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The plotting library failed to draw.
    #[error("plot: {0}")]
    Plot(String),
    /// An image could not be encoded.
    #[error("cannot encode {path}: {source}")]
    Encode {
        /// The file it was meant for.
        path: std::path::PathBuf,
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// A file could not be written whole (the atomic writer names the path).
    #[error(transparent)]
    Write(#[from] m4d_policy::PolicyError),
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>> for ReportError {
    fn from(error: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        ReportError::Plot(error.to_string())
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;
