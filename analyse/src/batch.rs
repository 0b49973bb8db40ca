//! Many files on all cores: one file per task ([`for_each_file`]), so memory holds the files
//! in flight (one per worker thread), not the folder, and a file that fails is one result
//! among the others, never the end of the batch.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use rayon::prelude::*;

/// How far a batch is, after each file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Files done (in any order).
    pub files_done: usize,
    /// Files in the batch.
    pub files_total: usize,
    /// Bytes of the files done.
    pub bytes_done: u64,
    /// Bytes of all the batch's files (a file whose size cannot be read counts 0).
    pub bytes_total: u64,
}

/// What a batch calls after each file (from the worker threads).
pub type OnProgress<'a> = &'a (dyn Fn(Progress) + Sync);

/// A progress callback that does nothing.
pub fn no_progress(_: Progress) {}

/// `task(file)` for every file, on rayon's pool (one file per task), the results in the
/// order of `files`; `progress` after each.
pub fn for_each_file<T: Send>(
    files: &[PathBuf],
    progress: OnProgress<'_>,
    task: impl Fn(&Path) -> T + Sync,
) -> Vec<T> {
    for_each_indexed_file(files, progress, |_, f| task(f))
}

/// [`for_each_file`] with each file's index in `files` (the catalog tells the first of two
/// files with the same content by it).
pub fn for_each_indexed_file<T: Send>(
    files: &[PathBuf],
    progress: OnProgress<'_>,
    task: impl Fn(usize, &Path) -> T + Sync,
) -> Vec<T> {
    let sizes: Vec<u64> = files
        .iter()
        .map(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
        .collect();
    let bytes_total = sizes.iter().sum();
    let files_done = AtomicUsize::new(0);
    let bytes_done = AtomicU64::new(0);
    files
        .par_iter()
        .zip(&sizes)
        .enumerate()
        .map(|(i, (f, &size))| {
            let out = task(i, f);
            let files_done = files_done.fetch_add(1, Ordering::Relaxed) + 1;
            let bytes_done = bytes_done.fetch_add(size, Ordering::Relaxed) + size;
            progress(Progress {
                files_done,
                files_total: files.len(),
                bytes_done,
                bytes_total,
            });
            out
        })
        .collect()
}
