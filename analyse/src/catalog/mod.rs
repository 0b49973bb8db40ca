//! The run catalog: recordings -> a Hive-partitioned Parquet dataset that DuckDB, Polars,
//! Spark and Trino read as it is (the schema, the layout and the queries: docs/catalog.md).
//!
//! ```text
//! LAKE/catalog.json                                   schema version, one entry per file (by SHA-256)
//! LAKE/runs/stand=S/date=YYYY-MM-DD/<sha256>.parquet    one row per recording
//! LAKE/cycles/stand=S/date=YYYY-MM-DD/<sha256>.parquet  one row per cycle
//! LAKE/samples/stand=S/date=YYYY-MM-DD/<sha256>.parquet the trace, decimated (plots across runs)
//! ```
//!
//! Each recording is its own part file in each table, named by its content's SHA-256, so
//! [`Lake::add`] is incremental and idempotent: a file whose hash is in the manifest is
//! skipped, a new one adds its three parts, a changed one (same path, new hash) adds its
//! parts and removes the old ones. Every part is written to a temporary name and renamed,
//! and the manifest is written last (also renamed): a catalog stopped half-way holds whole
//! parts, and the next run writes the missing ones again under the same names.
//!
//! One process writes into a LAKE at a time: [`Lake::open`] takes LAKE's advisory lock
//! (`LAKE/.catalog.lock`, [`WhenLocked`]) and reads the manifest under it, and the lock is
//! held until the [`Lake`] is dropped, so two runs never lose each other's entries. Under
//! the lock, [`Lake::add`] removes what a run killed half-way left: temporary files, and
//! parts that no manifest entry names.
//!
//! A file that cannot be analysed (not an MCAP file, no stand role, ...) gets a `runs` row
//! with `status = failed` and the error; an unfinished recording that was read as far as it
//! goes is `status = damaged` with what was cut. The partition columns `stand` and `date`
//! are in the folder names only (Hive's layout; Spark refuses a file column of the same name).

mod columns;
mod lock;
mod rows;

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::analysis::Options;
use crate::batch::{self, OnProgress};
use crate::load::expand_paths;
use crate::{Error, Result, with_causes};

pub use lock::{LOCK_FILE, WhenLocked};
pub use rows::{CYCLES_TABLE, RUNS_TABLE, SAMPLES_TABLE, TrendRun, read_trend_runs};

/// The version of the tables' columns and the layout; a LAKE of another version is refused
/// ([`Error::CatalogVersion`]) rather than mixed.
pub const SCHEMA_VERSION: i64 = 1;

/// The manifest's file name in LAKE.
pub const MANIFEST: &str = "catalog.json";

/// The partition value of a recording without a `stand` in its run metadata, or one that
/// could not be read.
pub const UNKNOWN_STAND: &str = "unknown";

/// Options of [`Lake::add`].
#[derive(Debug, Clone)]
pub struct CatalogOptions {
    /// The analysis (cycle thresholds, parameters); `by` is not used.
    pub analysis: Options,
    /// Rate of the decimated `samples` table \[Hz\] (default 20): every n-th row of the
    /// trace, n = round(1 / (rate x sample interval)). For plotting shapes across runs; the
    /// peaks are in `cycles`.
    pub samples_hz: f64,
    /// Diagnose each run ([`crate::diagnose`], against the analysis' parameters) into the
    /// `runs` table's `diag_*` columns (null when false: a fit costs a few seconds a run).
    pub diagnose: bool,
}

impl CatalogOptions {
    /// The default analysis, samples at 20 Hz, no diagnosis.
    pub fn new() -> Result<CatalogOptions> {
        Ok(CatalogOptions {
            analysis: Options::new(Vec::new())?,
            samples_hz: 20.0,
            diagnose: false,
        })
    }
}

/// How a recording went into the catalog.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Read and analysed whole.
    Ok,
    /// An unfinished or damaged recording, read as far as it goes and analysed (the row's
    /// `damage` says what was cut).
    Damaged,
    /// Not analysed: the row's `error` says why; no cycles, no samples.
    Failed,
}

impl Status {
    /// `ok`, `damaged`, `failed`: the `status` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Damaged => "damaged",
            Status::Failed => "failed",
        }
    }
}

/// One catalogued file in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The file's absolute path when it was catalogued.
    pub path: String,
    /// Its size \[bytes\].
    pub bytes: u64,
    /// Its `stand` partition (the folder name's value).
    pub stand: String,
    /// Its `date` partition, `YYYY-MM-DD` (UTC).
    pub date: String,
    /// How it went in.
    pub status: Status,
}

#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    schema_version: i64,
    /// By SHA-256 (lowercase hex).
    runs: BTreeMap<String, Entry>,
}

/// What one [`Lake::add`] did.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Files added (new or changed), with their hash and entry, in input order.
    pub added: Vec<(String, Entry)>,
    /// Old entries of changed files (same path, new content), removed with their rows.
    pub replaced: Vec<Entry>,
    /// Files whose content was already in (by hash).
    pub unchanged: usize,
    /// Files given that hold the same content as another one given or already in (their
    /// path, the path catalogued).
    pub duplicates: Vec<(String, String)>,
    /// Files that went in as `failed` rows (path, error).
    pub failed: Vec<(String, String)>,
    /// Files that could not be read or whose rows could not be written: not in the
    /// catalog (path, error naming the file).
    pub errors: Vec<(String, String)>,
    /// What a run stopped half-way (killed) had left and this one removed: temporary files
    /// (`.<name>.<pid>-<n>.tmp`) and parts that no manifest entry names.
    pub leftovers_removed: usize,
}

/// A catalog folder, opened for adding.
#[derive(Debug)]
pub struct Lake {
    root: PathBuf,
    manifest: Manifest,
    /// Held while the Lake lives when it was opened for adding.
    _lock: Option<lock::LakeLock>,
}

impl Lake {
    /// Opens LAKE for adding, creating it (and an empty manifest) when it does not exist,
    /// and holds its lock ([`LOCK_FILE`]) until the Lake is dropped; when another process
    /// holds it, waits or fails as `when_locked` says. The manifest is read under the lock.
    /// Refuses a folder that holds files but no manifest (not a catalog), a manifest of
    /// another [`SCHEMA_VERSION`], and a folder that cannot be written.
    pub fn open(root: &Path, when_locked: WhenLocked<'_>) -> Result<Lake> {
        // Checked before anything is created in the folder (the lock file too), and again
        // under the lock, where the answer counts.
        manifest_or_empty(root)?;
        std::fs::create_dir_all(root).map_err(io_at("creating", root))?;
        let lock = lock::LakeLock::acquire(root, when_locked)?;
        let lake = Lake {
            root: root.to_owned(),
            manifest: manifest_or_empty(root)?,
            _lock: Some(lock),
        };
        // Written now, so that an unwritable LAKE is said before any file is analysed.
        lake.write_manifest()?;
        Ok(lake)
    }

    /// Opens an existing catalog for reading (its manifest checked as by [`Lake::open`]).
    pub fn open_existing(root: &Path) -> Result<Lake> {
        let manifest = read_manifest(&root.join(MANIFEST))?;
        Ok(Lake {
            root: root.to_owned(),
            manifest,
            _lock: None,
        })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The catalogued files, by SHA-256.
    pub fn entries(&self) -> &BTreeMap<String, Entry> {
        &self.manifest.runs
    }

    /// Catalogs the MCAP files (and folders of them) in `inputs` that are not in yet, one
    /// file per task on all cores; `progress` after each file hashed and catalogued.
    ///
    /// Each file is read once: hashed as it is read, then analysed from memory when its hash
    /// is new. Of two files given with the same content, the first in `inputs` is the one
    /// catalogued (its path in the rows), the other a duplicate.
    pub fn add(
        &mut self,
        inputs: &[PathBuf],
        opts: &CatalogOptions,
        progress: OnProgress<'_>,
    ) -> Result<Outcome> {
        let files = expand_paths(inputs)?;
        let mut out = Outcome::default();
        let root = self.root.clone();
        let known = &self.manifest.runs;
        let claims = Claims::default();
        let mut read = batch::for_each_indexed_file(&files, progress, |i, f| {
            let path = std::fs::canonicalize(f).unwrap_or_else(|_| f.to_owned());
            let (bytes, sha) = read_hashed(f)?;
            let rows = (!known.contains_key(&sha) && claims.take(&sha, i)).then(|| {
                let _done = Done(&claims, i);
                rows::catalog_file(&root, &path, &bytes, &sha, opts)
            });
            Ok::<_, Error>(FileRead { path, sha, rows })
        });
        // A later file that catalogued a hash before the first one with it took over: its
        // parts were overwritten by the first one's where they have the same partition (an
        // analysed file's comes from its content), and go here where they do not.
        let mut first: BTreeMap<String, (usize, Option<(String, String)>)> = BTreeMap::new();
        for (i, r) in read.iter().enumerate() {
            if let Ok(r) = r {
                let partition = match &r.rows {
                    Some(Ok((e, _))) => Some((e.stand.clone(), e.date.clone())),
                    _ => None,
                };
                first.entry(r.sha.clone()).or_insert((i, partition));
            }
        }
        for (i, r) in read.iter_mut().enumerate() {
            let Ok(r) = r else { continue };
            let (owner, partition) = &first[&r.sha];
            if *owner == i {
                continue;
            }
            if let Some(Ok((e, _))) = r.rows.take()
                && partition.as_ref() != Some(&(e.stand.clone(), e.date.clone()))
            {
                rows::remove_parts(&self.root, &r.sha, &e)?;
            }
        }
        // The hashes catalogued before under each path (one lookup per file added, not a
        // walk of the manifest).
        let mut by_path: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for (s, e) in &self.manifest.runs {
            by_path.entry(e.path.clone()).or_default().push(s.clone());
        }
        let mut taken: BTreeMap<String, String> = BTreeMap::new();
        for (f, r) in files.iter().zip(read) {
            let FileRead { path, sha, rows } = match r {
                Err(e) => {
                    out.errors.push((f.display().to_string(), with_causes(&e)));
                    continue;
                }
                Ok(r) => r,
            };
            let shown = path.display().to_string();
            if let Some(first) = taken.get(&sha) {
                out.duplicates.push((shown, first.clone()));
                continue;
            }
            taken.insert(sha.clone(), shown.clone());
            let Some(rows) = rows else {
                // In the manifest before this run (a file of this run is never: `known`
                // is the manifest as it was).
                match self.manifest.runs.get(&sha) {
                    Some(e) if e.path != shown => out.duplicates.push((shown, e.path.clone())),
                    _ => out.unchanged += 1,
                }
                continue;
            };
            match rows {
                Ok((entry, error)) => {
                    if let Some(e) = error {
                        out.failed.push((entry.path.clone(), e));
                    }
                    // The same path with other content before: that content is gone.
                    for s in by_path.remove(&entry.path).unwrap_or_default() {
                        if let Some(e) = self.manifest.runs.remove(&s) {
                            rows::remove_parts(&self.root, &s, &e)?;
                            out.replaced.push(e);
                        }
                    }
                    self.manifest.runs.insert(sha.clone(), entry.clone());
                    out.added.push((sha, entry));
                }
                Err(e) => out.errors.push((shown, with_causes(&e))),
            }
        }
        self.write_manifest()?;
        out.leftovers_removed = self.remove_leftovers()?;
        Ok(out)
    }

    /// Removes what a run killed half-way left in LAKE: temporary files (in LAKE and its
    /// partition folders) and parts that no manifest entry names at their place (written
    /// before that run could write its manifest; the next run of those files writes them
    /// again). Only under the lock, where no other process writes. The count removed.
    fn remove_leftovers(&self) -> Result<usize> {
        let mut removed = 0;
        let mut remove = |path: &Path| -> Result<()> {
            match std::fs::remove_file(path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    Err(io_at("removing", path)(e))
                }
                _ => {
                    removed += 1;
                    Ok(())
                }
            }
        };
        for (name, path) in listing(&self.root)? {
            if is_temporary(&name) && path.is_file() {
                remove(&path)?;
            }
        }
        for table in [RUNS_TABLE, CYCLES_TABLE, SAMPLES_TABLE] {
            let folders = |dir: &Path| -> Result<Vec<(String, PathBuf)>> {
                Ok(listing(dir)?
                    .into_iter()
                    .filter(|(_, p)| p.is_dir())
                    .collect())
            };
            for (stand, stand_dir) in folders(&self.root.join(table))? {
                for (date, date_dir) in folders(&stand_dir)? {
                    for (name, path) in listing(&date_dir)? {
                        let named = name.strip_suffix(".parquet").is_some_and(|sha| {
                            self.manifest.runs.get(sha).is_some_and(|e| {
                                stand == format!("stand={}", e.stand)
                                    && date == format!("date={}", e.date)
                            })
                        });
                        if is_temporary(&name) || (name.ends_with(".parquet") && !named) {
                            remove(&path)?;
                        }
                    }
                }
            }
        }
        Ok(removed)
    }

    fn write_manifest(&self) -> Result<()> {
        let path = self.root.join(MANIFEST);
        let text = serde_json::to_string_pretty(&self.manifest).map_err(|e| Error::Catalog {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        write_atomic(&path, text.as_bytes())
    }
}

/// LAKE's manifest; an empty one when there is none and the folder is missing or holds
/// nothing but the lock file and temporary files (a run killed before it wrote one).
fn manifest_or_empty(root: &Path) -> Result<Manifest> {
    let path = root.join(MANIFEST);
    if path.exists() {
        return read_manifest(&path);
    }
    if root.is_dir() {
        for e in std::fs::read_dir(root).map_err(io_at("listing", root))? {
            let name = e.map_err(io_at("listing", root))?.file_name();
            let name = name.to_string_lossy();
            if name != LOCK_FILE && !is_temporary(&name) {
                return Err(Error::NotACatalog {
                    path: root.to_owned(),
                });
            }
        }
    }
    Ok(Manifest {
        schema_version: SCHEMA_VERSION,
        runs: BTreeMap::new(),
    })
}

fn read_manifest(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path).map_err(io_at("reading", path))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Catalog {
        path: path.to_owned(),
        reason: format!("not a catalog manifest: {e}"),
    })?;
    let found = value
        .get("schema_version")
        .and_then(serde_json::Value::as_i64);
    if found != Some(SCHEMA_VERSION) {
        return Err(Error::CatalogVersion {
            path: path.to_owned(),
            found: found.map_or_else(|| "none".to_owned(), |v| v.to_string()),
            expected: SCHEMA_VERSION,
        });
    }
    serde_json::from_value(value).map_err(|e| Error::Catalog {
        path: path.to_owned(),
        reason: format!("not a catalog manifest: {e}"),
    })
}

/// What the one read of a file gave [`Lake::add`].
struct FileRead {
    /// The file's absolute path (as given when it has none).
    path: PathBuf,
    /// Its content's SHA-256.
    sha: String,
    /// Its manifest entry and error ([`rows::catalog_file`]) when this file was catalogued;
    /// `None` when its hash was in already (the manifest, or a file given before it).
    rows: Option<Result<(Entry, Option<String>)>>,
}

/// Which file of [`Lake::add`] catalogues each new hash: the first (by index) that has it.
/// The tasks run in any order, so a later file may take a hash first; the first one then
/// takes it over, waits until that file's parts are written, and writes its own over them.
#[derive(Default)]
struct Claims {
    state: Mutex<ClaimState>,
    changed: Condvar,
}

#[derive(Default)]
struct ClaimState {
    /// The file (index) that catalogues each hash so far.
    owner: BTreeMap<String, usize>,
    /// The files whose cataloguing has ended.
    done: BTreeSet<usize>,
}

impl Claims {
    /// Whether file `i` catalogues `sha`: no file before it has taken it. When a later file
    /// had, waits until that one is done.
    fn take(&self, sha: &str, i: usize) -> bool {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let before = state.owner.get(sha).copied();
        match before {
            Some(j) if j < i => return false,
            _ => {
                state.owner.insert(sha.to_owned(), i);
            }
        }
        if let Some(j) = before {
            // `j` is running (only a running task takes a hash), so this wait ends.
            while !state.done.contains(&j) {
                state = self
                    .changed
                    .wait(state)
                    .unwrap_or_else(PoisonError::into_inner);
            }
        }
        true
    }
}

/// Says file `.1` done with its hash when dropped: its parts are written (or it failed, or
/// panicked: a waiting task never hangs).
struct Done<'a>(&'a Claims, usize);

impl Drop for Done<'_> {
    fn drop(&mut self) {
        let mut state = self.0.state.lock().unwrap_or_else(PoisonError::into_inner);
        state.done.insert(self.1);
        self.0.changed.notify_all();
    }
}

/// Blocks of this size are read and hashed in turn, so each is hashed while it is in the
/// cache.
const READ_BLOCK_BYTES: usize = 1 << 20;

/// A file's content and its SHA-256 (lowercase hex), hashed as it is read: one pass over
/// the file.
pub fn read_hashed(path: &Path) -> Result<(Vec<u8>, String)> {
    let mut file = std::fs::File::open(path).map_err(io_at("reading", path))?;
    // The size is a hint: a file that grows or shrinks meanwhile is read as it is.
    let hint = file.metadata().map_or(0, |m| m.len() as usize);
    let mut bytes = Vec::with_capacity(hint + 1);
    let mut hasher = Sha256::new();
    loop {
        let done = bytes.len();
        let n = Read::by_ref(&mut file)
            .take(READ_BLOCK_BYTES as u64)
            .read_to_end(&mut bytes)
            .map_err(io_at("reading", path))?;
        if n == 0 {
            break;
        }
        hasher.update(&bytes[done..]);
    }
    let hex = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((bytes, hex))
}

/// Writes `bytes` to a temporary file beside `path` and renames it over `path`.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_beside(path);
    std::fs::write(&tmp, bytes).map_err(io_at("writing", path))?;
    std::fs::rename(&tmp, path).map_err(io_at("writing", path))
}

/// The entries of a folder (name, path); none when it does not exist.
fn listing(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let entries = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        r => r.map_err(io_at("listing", dir))?,
    };
    entries
        .map(|e| {
            let e = e.map_err(io_at("listing", dir))?;
            Ok((e.file_name().to_string_lossy().into_owned(), e.path()))
        })
        .collect()
}

/// Whether a file name is one [`temp_beside`] gives.
fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// `.<name>.<pid>-<n>.tmp` beside `path`: unique in the process, and no reader's glob of
/// `*.parquet` sees it.
pub(crate) fn temp_beside(path: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

pub(crate) fn io_at(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_owned();
    move |source| Error::File {
        action,
        path,
        source,
    }
}

/// A Hive partition value: ASCII letters, digits, `.`, `_`, `-` as they are, every other
/// byte as `%XX` (Hive's and Spark's escaping), so a stand called `bay 2/a` is one folder.
pub fn partition_value(text: &str) -> String {
    if text.is_empty() {
        return UNKNOWN_STAND.to_owned();
    }
    let mut out = String::new();
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The UTC calendar date and time of `unix_ns`: (`YYYY-MM-DD`, `HH:MM:SS`) (one home for
/// the calendar: the model's run vocabulary, which the recorder's `--out` patterns use too).
pub use hydrobench_model::bench::utc;

/// Days since 1970-01-01 of a date `YYYY-MM-DD` (None when [`is_date`] says no).
pub fn day_number(date: &str) -> Option<i64> {
    if !is_date(date) {
        return None;
    }
    let (y, m, d): (i64, i64, i64) = (
        date[0..4].parse().ok()?,
        date[5..7].parse().ok()?,
        date[8..10].parse().ok()?,
    );
    // Days from civil (Howard Hinnant's algorithm), the inverse of [`utc`].
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    Some(era * 146_097 + doe - 719_468)
}

/// Whether `text` is a date `YYYY-MM-DD` (digits and dashes in those places, a month
/// 01-12 and a day 01-31).
pub fn is_date(text: &str) -> bool {
    let b = text.as_bytes();
    b.len() == 10
        && b.iter().enumerate().all(|(i, c)| {
            if i == 4 || i == 7 {
                *c == b'-'
            } else {
                c.is_ascii_digit()
            }
        })
        && matches!(text[5..7].parse::<u8>(), Ok(1..=12))
        && matches!(text[8..10].parse::<u8>(), Ok(1..=31))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates_match_the_calendar() {
        // 2026-12-17 09:00:00 UTC = 1 797 498 000 s (date -u -d @1797498000).
        assert_eq!(
            utc(1_797_498_000 * 1_000_000_000),
            ("2026-12-17".to_owned(), "09:00:00".to_owned())
        );
        assert_eq!(utc(0), ("1970-01-01".to_owned(), "00:00:00".to_owned()));
        // 2024-02-29 23:59:59 UTC = 1 709 251 199 s, a leap day.
        assert_eq!(utc(1_709_251_199_000_000_000).0, "2024-02-29");
        // and back: 1 797 498 000 s / 86 400 = day 20 804 (+ 0.375)
        assert_eq!(day_number("2026-12-17"), Some(20_804));
        assert_eq!(day_number("2024-02-29"), Some(19_782));
        assert_eq!(day_number("1970-01-01"), Some(0));
    }

    #[test]
    fn partition_values_escape_what_a_folder_name_cannot_hold() {
        assert_eq!(partition_value("stand-2"), "stand-2");
        assert_eq!(partition_value("bay 2/a=b"), "bay%202%2Fa%3Db");
        assert_eq!(partition_value(""), UNKNOWN_STAND);
    }

    #[test]
    fn a_second_open_fails_or_waits_while_the_first_holds_the_lake() {
        let dir = tempfile::tempdir().expect("temp dir");
        let root = dir.path().join("lake");
        let first = Lake::open(&root, WhenLocked::Fail).expect("first");
        // flock(2) locks an open file: a second open in the same process conflicts too.
        let e = Lake::open(&root, WhenLocked::Fail).expect_err("locked");
        let text = e.to_string();
        let want = format!(
            "catalog {}: another catalog run (pid {}) is writing into it",
            root.display(),
            std::process::id()
        );
        assert!(text.starts_with(&want), "{text}");
        assert!(text.ends_with("not waiting (--no-wait)"), "{text}");
        drop(first);
        let said = std::cell::Cell::new(false);
        let waiting = |_: Option<u32>| said.set(true);
        Lake::open(&root, WhenLocked::Wait(&waiting)).expect("free again");
        assert!(!said.get(), "nothing to wait for");
    }

    #[test]
    fn a_lake_killed_before_its_first_manifest_is_still_a_catalog() {
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::write(dir.path().join(LOCK_FILE), b"123\n").expect("lock file");
        std::fs::write(dir.path().join(".catalog.json.123-0.tmp"), b"{").expect("tmp");
        let lake = Lake::open(dir.path(), WhenLocked::Fail).expect("a catalog");
        assert!(lake.entries().is_empty());
        std::fs::write(dir.path().join("notes.txt"), b"x").expect("a foreign file");
        std::fs::remove_file(dir.path().join(MANIFEST)).expect("no manifest");
        drop(lake);
        let e = Lake::open(dir.path(), WhenLocked::Fail).expect_err("not a catalog");
        assert!(matches!(e, Error::NotACatalog { .. }), "{e}");
    }

    #[test]
    fn dates_are_checked() {
        assert!(is_date("2026-12-01"));
        for bad in [
            "2026-13-01",
            "2026-1-01",
            "20261201",
            "2026-12-32",
            "yesterday",
        ] {
            assert!(!is_date(bad), "{bad}");
        }
    }
}
