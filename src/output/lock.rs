//! `run.lock`: one process at a time in a run folder.
//!
//! A run (new or resumed) writes its process id to `DIR/run.lock` before it
//! touches anything else in the folder and removes it when it ends. A
//! second process finding the lock of a live cellflow process refuses the
//! folder, so two runs cannot interleave their rows or cut each other's
//! files back on resume. A lock left by a killed process (SIGKILL, a machine
//! going away) is stale and taken over. Whether the process is alive is read
//! from `/proc`; where there is no `/proc`, every lock counts as stale.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside a run folder.
pub const LOCK_FILE: &str = "run.lock";

/// A held lock; dropping it removes the file.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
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
    /// Takes `dir`'s lock for this process (the folder must exist). The
    /// file holds `PID PROGRAM`; a lock is live while process PID runs
    /// PROGRAM (so a reused process id does not count).
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        let path = dir.join(LOCK_FILE);
        let me = std::process::id();
        let program = running_program(me).unwrap_or_default();
        for _ in 0..2 {
            if let Some(pid) = holder(dir) {
                return Err(LockError::Busy(pid));
            }
            if path.exists() {
                // stale: its process is gone
                let _ = std::fs::remove_file(&path);
            }
            // create_new: of two processes starting at once, one gets it
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{me} {program}").map_err(LockError::Io)?;
                    f.sync_all().map_err(LockError::Io)?;
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(LockError::Io(e)),
            }
        }
        Err(LockError::Busy(holder(dir).unwrap_or(0)))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // only our own lock: a process that took over a folder we lost
        // (cannot happen while we live, but be safe) keeps its file
        let ours = std::fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| t.split(' ').next()?.parse::<u32>().ok())
            == Some(std::process::id());
        if ours {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
