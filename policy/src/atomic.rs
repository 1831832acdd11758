//! Files that appear whole or not at all: written to a temporary file beside the target, then
//! renamed over it.

use std::path::{Path, PathBuf};

use crate::error::{PolicyError, Result};

/// Writes `bytes` to `path` through a temporary file and a rename, so that a reader (or a run
/// killed half way) never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |p: &Path, what: &str, e: std::io::Error| PolicyError::File {
        path: p.to_owned(),
        reason: format!("{what}: {e}"),
    };
    let name = path
        .file_name()
        .ok_or_else(|| PolicyError::File { path: path.to_owned(), reason: "the path has no file name".into() })?;
    let temp: PathBuf = path.with_file_name(format!(".{}.tmp{}", name.to_string_lossy(), std::process::id()));
    std::fs::write(&temp, bytes).map_err(|e| io(&temp, "cannot write", e))?;
    std::fs::rename(&temp, path).map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        io(path, "cannot rename into place", e)
    })
}
