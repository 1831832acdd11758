//! Files that appear whole or not at all: written to a temporary file beside the target, then
//! renamed over it.

use std::path::{Path, PathBuf};

use crate::error::{PolicyError, Result};

/// Writes `bytes` to `path` through a temporary file and a rename, so that a reader (or a run
/// killed half way) never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |temp| std::fs::write(temp, bytes).map_err(PolicyError::io(temp, "write")))
}

/// Lets `write` fill a temporary file beside `path`, then renames it over `path`; the
/// temporary file is removed if either step fails.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| PolicyError::File { path: path.to_owned(), reason: "the path has no file name".into() })?;
    let temp: PathBuf = path.with_file_name(format!(".{}.tmp{}", name.to_string_lossy(), std::process::id()));
    write(&temp).inspect_err(|_| {
        let _ = std::fs::remove_file(&temp);
    })?;
    std::fs::rename(&temp, path).map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        PolicyError::io(path, "rename into place")(e)
    })
}
