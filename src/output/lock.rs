//! `run.lock`: one process at a time in a run folder.
//!
//! A run (new or resumed) takes an exclusive `flock` on `DIR/run.lock`
//! before it touches anything else in the folder, writes its process id
//! there and removes the file when it ends. A second process finds the lock
//! held and refuses the folder, so two runs cannot interleave their rows or
//! cut each other's files back on resume. The system releases the lock of a
//! process that dies (SIGKILL, a machine going away), so a file left behind
//! is taken over without judging it by its contents (a just-created, still
//! empty file was once taken as stale). `status` reads the process id and
//! whether it is alive from `/proc`.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside a run folder.
pub const LOCK_FILE: &str = "run.lock";

/// A held lock; dropping it removes the file and releases the lock.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    /// The locked file (the lock lasts as long as it is open).
    file: std::fs::File,
}

/// Why a folder could not be locked.
#[derive(Debug)]
pub enum LockError {
    /// A live process holds it (its id).
    Busy(u32),
    Io(io::Error),
}

/// The id of the live process holding `dir`'s lock, if any.
pub fn holder(dir: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    let (pid, program) = text.trim_end().split_once(' ')?;
    let pid: u32 = pid.parse().ok()?;
    (running_program(pid).as_deref() == Some(program)).then_some(pid)
}

/// The program (first command-line word) process `pid` runs, if it is alive.
fn running_program(pid: u32) -> Option<String> {
    let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let first = cmd.split(|b| *b == 0).next()?;
    Some(String::from_utf8_lossy(first).into_owned())
}

impl RunLock {
    /// Takes `dir`'s lock for this process (the folder must exist): an
    /// exclusive `flock` on `run.lock`, which the system releases when the
    /// process ends however it ends, so a lock is never judged stale by its
    /// contents and two processes starting at once cannot both hold it. The
    /// file then holds `PID PROGRAM`, for `status` and the busy message.
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        let path = dir.join(LOCK_FILE);
        let me = std::process::id();
        let program = running_program(me).unwrap_or_default();
        // a run ending removes its file: the one opened may be gone from
        // the folder by the time it is locked, then try again
        for _ in 0..8 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(LockError::Io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    return Err(LockError::Busy(holder(dir).unwrap_or(0)));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(LockError::Io(e)),
            }
            if !names_file(&path, &file) {
                continue;
            }
            file.set_len(0).map_err(LockError::Io)?;
            writeln!(file, "{me} {program}").map_err(LockError::Io)?;
            file.sync_all().map_err(LockError::Io)?;
            return Ok(RunLock { path, file });
        }
        Err(LockError::Busy(holder(dir).unwrap_or(0)))
    }
}

/// Whether `path` names the open `file` (the same inode).
fn names_file(path: &Path, file: &std::fs::File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(path), file.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // remove the file while still holding the lock; the lock goes with
        // the file handle just after
        if names_file(&self.path, &self.file) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
