//! An exclusive lock on a folder that a command writes into (a dataset, a sweep, a training
//! run), so that a second writer is refused, with the holder named, instead of interleaving its
//! files and index with the first's. The lock is the operating system's advisory lock on a
//! file in the folder (`flock` on Linux): it goes with the process, however that ends, so a
//! killed run leaves nothing to clean up.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::{PolicyError, Result};

/// The lock file's name in a locked folder; it holds the holder's process id and command.
pub const LOCK_FILE: &str = ".m4d.lock";

/// A held lock on a folder; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct FolderLock {
    dir: PathBuf,
    /// Whether this lock made the lock file (and so takes it away when abandoned).
    created: bool,
    _file: File,
}

impl FolderLock {
    /// Takes the lock of `dir` (made if missing), or refuses with [`PolicyError::FolderInUse`]
    /// naming the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(PolicyError::io(dir, "create the folder"))?;
        let path = dir.join(LOCK_FILE);
        let created = !path.exists();
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(PolicyError::io(&path, "open"))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder =
                    if holder.trim().is_empty() { "another process".to_owned() } else { holder.trim().to_owned() };
                return Err(PolicyError::FolderInUse { dir: dir.to_owned(), holder });
            }
            Err(TryLockError::Error(source)) => return Err(PolicyError::io(&path, "lock")(source)),
        }
        let command: Vec<String> = std::env::args().collect();
        let _ = file.set_len(0).and_then(|()| file.rewind());
        let _ = write!(file, "process {}: {}", std::process::id(), command.join(" "));
        Ok(Self { dir: dir.to_owned(), created, _file: file })
    }

    /// Lets the lock go after a refused open, removing the lock file if this lock made it, so
    /// that a refusal leaves the folder as it was.
    pub fn abandon(self) {
        if self.created {
            let _ = std::fs::remove_file(self.dir.join(LOCK_FILE));
        }
    }

    /// The locked folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_with_the_holder_named_until_the_first_lets_go() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path()).unwrap();
        let error = FolderLock::acquire(dir.path()).unwrap_err().to_string();
        assert!(error.contains("in use by another writer"), "{error}");
        assert!(error.contains(&format!("process {}", std::process::id())), "{error}");
        drop(first);
        FolderLock::acquire(dir.path()).expect("free again");
    }
}
