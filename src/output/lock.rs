//! A folder held by one writer at a time: an advisory lock (`flock`) on `<dir>/.gearc.lock`,
//! which names its holder. The operating system drops the lock when the holder exits,
//! also on kill -9, so a lock is never left stale; a second writer is refused with the
//! holder's name instead of gluing its rows into the first one's (issue 21).

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside a locked folder.
pub const LOCK_FILE: &str = ".gearc.lock";

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the folder.
    #[error("{dir} is in use by {holder}; wait for it to finish, or write to another folder")]
    Held {
        /// The folder.
        dir: PathBuf,
        /// Who holds it, as recorded in the lock file.
        holder: String,
    },
    /// The lock file could not be created or locked.
    #[error("cannot lock {path}: {source}")]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A held folder lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct FolderLock {
    file: File,
}

impl FolderLock {
    /// Locks `dir` (which must exist) for this process, recording `what` (e.g.
    /// `gearc sweep`) with the process id and host as the holder.
    pub fn acquire(dir: &Path, what: &str) -> Result<FolderLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                // Best effort: the holder's record is for the message only.
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: if holder.is_empty() {
                        "another process".to_string()
                    } else {
                        holder.to_string()
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        let record = format!(
            "{what} (process {} on {})\n",
            std::process::id(),
            host_name()
        );
        file.set_len(0)
            .and_then(|()| file.seek(SeekFrom::Start(0)))
            .and_then(|_| file.write_all(record.as_bytes()))
            .and_then(|()| file.flush())
            .map_err(io)?;
        Ok(FolderLock { file })
    }
}

/// Who holds `dir`'s lock now (`gearc sweep (process 12 on node3)`), or `None` when
/// nobody does; read-only apart from a lock taken and dropped at once, for
/// `gearc sweep --status`.
pub fn lock_holder(dir: &Path) -> Option<String> {
    let mut file = File::open(dir.join(LOCK_FILE)).ok()?;
    match file.try_lock_shared() {
        Ok(()) => {
            // Best effort: the shared lock goes with the handle anyway.
            let _ = file.unlock();
            None
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            Some(if holder.is_empty() {
                "another process".to_string()
            } else {
                holder.to_string()
            })
        }
        Err(std::fs::TryLockError::Error(_)) => None,
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // The record is cleared so a later reader does not mistake it for a holder; the
        // lock itself goes with the file handle.
        let _ = self.file.set_len(0);
    }
}

/// This machine's name, for lock records (`this machine` when it cannot be read).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "this machine".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_naming_the_holder_then_granted_after_release() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path(), "gearc sweep").unwrap();
        let e = FolderLock::acquire(dir.path(), "gearc sweep").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("in use by gearc sweep (process"), "{m}");
        assert!(m.contains(&std::process::id().to_string()), "{m}");
        let holder = lock_holder(dir.path()).unwrap();
        assert!(holder.starts_with("gearc sweep (process"), "{holder}");
        drop(first);
        assert_eq!(lock_holder(dir.path()), None);
        assert!(FolderLock::acquire(dir.path(), "gearc merge").is_ok());
    }
}
