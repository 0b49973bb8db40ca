//! LAKE's advisory lock: one `catalog` writes into a LAKE at a time, so the manifest is
//! read, changed and written by one process (no lost update).
//!
//! The lock is `flock(2)` on `LAKE/.catalog.lock` (through fs4), held from [`Lake::open`]
//! until the [`Lake`] is dropped. The OS releases it when the process ends, however it ends
//! (SIGKILL too), so a killed run never leaves LAKE locked; the file itself stays (removing
//! it would let a third process lock a new file while a second one waits on the old one).
//! The holder writes its process id into the file, for the waiting run's message.
//!
//! [`Lake::open`]: super::Lake::open
//! [`Lake`]: super::Lake

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

use super::io_at;
use crate::{Error, Result};

/// The lock file's name in LAKE (hidden: no reader's glob sees it).
pub const LOCK_FILE: &str = ".catalog.lock";

/// What [`super::Lake::open`] does when another process holds LAKE's lock.
#[derive(Clone, Copy)]
pub enum WhenLocked<'a> {
    /// Wait until it is released; `waiting` is called once before waiting, with the
    /// holder's process id when it could be read (the CLI says so on stderr).
    Wait(&'a dyn Fn(Option<u32>)),
    /// Fail at once with [`Error::Catalog`] naming LAKE (`catalog --no-wait`).
    Fail,
}

impl std::fmt::Debug for WhenLocked<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WhenLocked::Wait(_) => "Wait",
            WhenLocked::Fail => "Fail",
        })
    }
}

/// The held lock; released when dropped (the file is closed).
#[derive(Debug)]
pub(super) struct LakeLock {
    file: File,
}

impl LakeLock {
    /// Takes LAKE's exclusive lock (`root` exists), waiting or failing as `when` says.
    pub(super) fn acquire(root: &Path, when: WhenLocked<'_>) -> Result<LakeLock> {
        let path = root.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_at("creating", &path))?;
        // fs4's trait methods by path: std's `File::try_lock` (Rust 1.89) has the same name.
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let holder = holder_pid(&mut file);
                match when {
                    WhenLocked::Fail => {
                        let pid = holder.map_or_else(String::new, |p| format!(" (pid {p})"));
                        return Err(Error::Catalog {
                            path: root.to_owned(),
                            reason: format!(
                                "another catalog run{pid} is writing into it (it holds {}); \
                                 not waiting (--no-wait)",
                                path.display()
                            ),
                        });
                    }
                    WhenLocked::Wait(waiting) => {
                        waiting(holder);
                        fs4::FileExt::lock(&file).map_err(io_at("locking", &path))?;
                    }
                }
            }
            Err(fs4::TryLockError::Error(e)) => return Err(io_at("locking", &path)(e)),
        }
        // Informational only: a failure to write the pid does not stop the run.
        let _ = file
            .set_len(0)
            .and_then(|()| file.seek(SeekFrom::Start(0)))
            .and_then(|_| writeln!(file, "{}", std::process::id()));
        Ok(LakeLock { file })
    }
}

impl Drop for LakeLock {
    /// Clears the process id while the lock is still held (a killed run's stays, but then
    /// nobody holds the lock and nobody reads it).
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
    }
}

/// The process id the holder wrote into the lock file, if it reads as one.
fn holder_pid(file: &mut File) -> Option<u32> {
    let mut text = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.take(32).read_to_string(&mut text).ok()?;
    text.trim().parse().ok()
}
