//! MCAP recordings -> trace tables with the columns and units of a simulated trace.
//!
//! The raw CAN frames of the recording are decoded with the recording's own attached
//! `stand.dbc` / `stand.toml` (faster than parsing the decoded JSON channels, and the same
//! decoder the recorder used). Unfinished files are read by the acquire crate's linear scan;
//! what was cut is returned in [`LoadedRun::damage`] for the caller to warn about.
//!
//! **Time base and alignment.** The rows are the samples of the piston-side pressure
//! (`p_piston_mpa`, Table 1's quantity; the fastest role present when it is missing).
//! `t_s` = (t_ns - start_ns) / 1e9 with `start_ns` from the run metadata, else the first
//! frame's time. Every other role column holds, at each row, its latest sample at or before
//! the row's time (zero-order hold, no interpolation); the cell is NaN when that sample is
//! flagged (a fault is never bridged by an older value), before the channel's first sample,
//! or when the sample is older than [`LoadOptions::stale_s`] (the channel went silent).
//!
//! **Tare.** A recording with a `tare` metadata record (`record --tare`) has those zeros
//! subtracted from its role columns here, once ([`LoadedRun::metadata`] then holds the
//! `tare.*` keys and `tare.applied`); the flags stay the recorder's (decided on the values
//! as measured).
//!
//! **Flagged samples** (sensor error, not available, out of range) are never used: they are
//! counted per column in [`LoadedRun::flagged`]; on the base channel the row stays and its
//! value is NaN.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hydrobench_can::Error as AcquireError;
use hydrobench_can::decode::{Decoder, SampleStatus};
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::Role;
use hydrobench_model::bench::key;
use hydrobench_model::trace::{P_PISTON_MPA, Trace};
use hydrobench_store::reader::{Recording, read_recording_with};
use serde::Serialize;

use crate::{Error, Result};

/// Options of the loader.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadOptions {
    /// A held value older than this is not used (NaN instead) \[s\] (default 0.5).
    pub stale_s: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { stale_s: 0.5 }
    }
}

/// Flagged samples of one column, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Flagged {
    /// Sensor error (J1939 error indicator, short frame).
    pub error: u64,
    /// Not available (J1939).
    pub not_available: u64,
    /// Outside the sensor's valid range.
    pub out_of_range: u64,
}

impl Flagged {
    /// All flagged samples.
    pub fn total(&self) -> u64 {
        self.error + self.not_available + self.out_of_range
    }
}

/// A recording as a trace table.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedRun {
    /// The file (empty when loaded from memory).
    pub path: PathBuf,
    /// The trace: `t_s` and one column per role present.
    pub trace: Trace,
    /// The `run` metadata record (accumulator, load_kg, operator, ...).
    pub metadata: BTreeMap<String, String>,
    /// The `acquisition` metadata record (the recorder's counters: frames, kernel_drops,
    /// error_frames, ...; empty when the recording has none).
    pub acquisition: BTreeMap<String, String>,
    /// Flagged samples excluded, per column.
    pub flagged: BTreeMap<String, Flagged>,
    /// Valid samples used, per column.
    pub valid: BTreeMap<String, u64>,
    /// Frames whose id the DBC does not know.
    pub unknown_frames: u64,
    /// `None` for a file read completely, else what was cut, and the chunks not read for
    /// their compression (warn with it).
    pub damage: Option<String>,
}

/// Reads an MCAP file into a trace (see the module docs). Its errors name the file.
///
/// The frames are decoded while the file is read, not kept: memory holds the file and the
/// samples of the role columns, not 88 bytes per frame.
pub fn load_recording(path: &Path, opts: &LoadOptions) -> Result<LoadedRun> {
    load_with(path, opts, &mut |on_frame| {
        Recording::open_with(path, on_frame)
    })
}

/// [`load_recording`] of a file already read into memory: `bytes` is the content of
/// `path` (the catalog reads each file once, hashing it as it reads). Its errors name the
/// file as [`load_recording`]'s do.
pub fn load_recording_bytes(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedRun> {
    load_with(path, opts, &mut |on_frame| {
        read_recording_with(bytes, on_frame).map_err(|e| match e {
            AcquireError::Recording(m) => {
                AcquireError::Recording(format!("{}: {m}", path.display()))
            }
            e => e,
        })
    })
}

/// How [`load_with`] reads the recording: hands each raw frame to the closure it is given.
type ReadFrames<'a> =
    dyn FnMut(&mut dyn FnMut(&Recording, &Frame)) -> hydrobench_can::Result<Recording> + 'a;

/// The trace of the recording `read` reads (the file `path`).
fn load_with(path: &Path, opts: &LoadOptions, read: &mut ReadFrames<'_>) -> Result<LoadedRun> {
    let mut columns = Columns::default();
    let mut decoder: Option<hydrobench_can::Result<Decoder>> = None;
    // Frames read before both stand files were (none in the recorder's files, which attach
    // them first): decoded once the decoder exists.
    let mut early: Vec<Frame> = Vec::new();
    // The reader's errors name the file; the others get its name here.
    let rec = read(&mut |rec, frame| {
        if decoder.is_none()
            && ["stand.dbc", "stand.toml"]
                .iter()
                .all(|n| rec.attachment(n).is_some())
        {
            decoder = Some(rec.decoder());
        }
        match &decoder {
            Some(Ok(d)) => {
                for f in early.drain(..) {
                    columns.push(d, &f);
                }
                columns.push(d, frame);
            }
            // The error is returned once the file is read.
            Some(Err(_)) => {}
            None => early.push(*frame),
        }
    })?;
    let decoder = match decoder {
        Some(d) => d,
        None => rec.decoder(),
    }
    .map_err(|e| Error::in_file(path, Error::Acquire(e)))?;
    for f in &early {
        columns.push(&decoder, f);
    }
    let mut run = columns
        .into_run(&rec, opts)
        .map_err(|e| Error::in_file(path, e))?;
    run.path = path.to_owned();
    Ok(run)
}

/// The trace of a recording already read (see the module docs).
pub fn recording_to_trace(rec: &Recording, opts: &LoadOptions) -> Result<LoadedRun> {
    let decoder = rec.decoder()?;
    let mut columns = Columns::default();
    for frame in &rec.frames {
        columns.push(&decoder, frame);
    }
    columns.into_run(rec, opts)
}

/// The samples of each role column, in the slots of [`Role::index`] ([`Role::ALL`] order),
/// as the frames are decoded.
#[derive(Default)]
struct Columns {
    /// Per column: (t_ns, value), NaN for a flagged sample; in frame order.
    samples: [Vec<(u64, f64)>; Role::COUNT],
    /// Valid samples per column.
    valid: [u64; Role::COUNT],
    /// Flagged samples per column.
    flagged: [Flagged; Role::COUNT],
    /// Frames seen, and those whose id the DBC does not know.
    frames: u64,
    unknown: u64,
    /// The earliest frame time.
    first_ns: Option<u64>,
}

impl Columns {
    fn push(&mut self, decoder: &Decoder, frame: &Frame) {
        self.frames += 1;
        self.first_ns = Some(self.first_ns.map_or(frame.t_ns, |t| t.min(frame.t_ns)));
        let known = decoder.decode_roles(frame, &mut |s| {
            let Some(role) = s.role else { return };
            let col = role.index();
            let value = match s.status {
                SampleStatus::Valid => {
                    self.valid[col] += 1;
                    s.value
                }
                // a role on a multiplexor whose value selects no layout: no measurement
                SampleStatus::Error | SampleStatus::UnknownMux => {
                    self.flagged[col].error += 1;
                    f64::NAN
                }
                SampleStatus::NotAvailable => {
                    self.flagged[col].not_available += 1;
                    f64::NAN
                }
                SampleStatus::OutOfRange => {
                    self.flagged[col].out_of_range += 1;
                    f64::NAN
                }
            };
            self.samples[col].push((s.t_ns, value));
        });
        if known.is_none() {
            self.unknown += 1;
        }
    }

    fn into_run(self, rec: &Recording, opts: &LoadOptions) -> Result<LoadedRun> {
        let unknown = self.unknown;
        let mut samples: BTreeMap<&'static str, Vec<(u64, f64)>> = BTreeMap::new();
        let mut flagged = BTreeMap::new();
        let mut valid = BTreeMap::new();
        for (k, mut s) in self.samples.into_iter().enumerate() {
            if s.is_empty() {
                continue;
            }
            let col = Role::ALL[k].column();
            // Log-time order, ties in file order (a stable sort of each column is the same
            // as sorting the frames first).
            if !s.is_sorted_by_key(|x| x.0) {
                s.sort_by_key(|x| x.0);
            }
            samples.insert(col, s);
            valid.insert(col.to_owned(), self.valid[k]);
            if self.flagged[k].total() > 0 {
                flagged.insert(col.to_owned(), self.flagged[k]);
            }
        }
        let mut metadata = rec.metadata.get("run").cloned().unwrap_or_default();
        apply_tare(rec, &mut metadata, &mut samples)?;
        let acquisition = rec.metadata.get("acquisition").cloned().unwrap_or_default();
        let base_col = if samples.contains_key(P_PISTON_MPA) {
            P_PISTON_MPA
        } else {
            samples
                .iter()
                .max_by_key(|(_, v)| v.len())
                .map(|(c, _)| *c)
                .ok_or_else(|| Error::Undefined {
                    statistic: "trace of a recording",
                    reason: format!(
                        "no frame carries a stand role ({} frames, {unknown} unknown ids)",
                        self.frames
                    ),
                })?
        };
        let base = samples.remove(base_col).unwrap_or_default();
        let t0 = metadata
            .get(hydrobench_model::bench::key::TRACE_ORIGIN_NS)
            .and_then(|s| s.parse::<u64>().ok())
            .or(self.first_ns)
            .unwrap_or(0);
        let t_s: Vec<f64> = base
            .iter()
            // the difference in integers: a Unix time in ns (1.8e18) as an f64 keeps 256 ns
            .map(|(t, _)| (i128::from(*t) - i128::from(t0)) as f64 / 1e9)
            .collect();
        let mut trace = Trace::new(t_s);
        let stale_ns = (opts.stale_s * 1e9) as u64;
        for col in Role::ALL.map(Role::column) {
            // Each column's samples are freed once it is aligned (peak memory).
            let values = if col == base_col {
                base.iter().map(|&(_, v)| v).collect()
            } else {
                let Some(s) = samples.remove(col) else {
                    continue;
                };
                // A flagged sample is NaN: never bridged by an older value.
                hydrobench_cycles::stream::held(&base, &s, stale_ns)
            };
            trace.set_column(col, values);
        }
        Ok(LoadedRun {
            path: PathBuf::new(),
            trace,
            metadata,
            acquisition,
            flagged,
            valid,
            unknown_frames: unknown,
            damage: match (&rec.damage, &rec.unsupported) {
                (Some(d), Some(u)) => Some(format!("{d}; {u}")),
                (d, u) => d
                    .as_ref()
                    .map(ToString::to_string)
                    .or_else(|| u.as_ref().map(ToString::to_string)),
            },
        })
    }
}

/// The tare (see [`hydrobench_store::tare`]), the one place it is applied: the zeros of
/// the recording's `tare` metadata record are subtracted from their role columns' samples,
/// the record's keys (`tare.*`) join the run's metadata, and `tare.applied` names the
/// columns it was subtracted from. A recording without the record is left as it is.
fn apply_tare(
    rec: &Recording,
    metadata: &mut BTreeMap<String, String>,
    samples: &mut BTreeMap<&'static str, Vec<(u64, f64)>>,
) -> Result<()> {
    let Some(record) = rec.metadata.get(key::TARE_RECORD) else {
        return Ok(());
    };
    let mut applied = Vec::new();
    for (role, zero) in hydrobench_store::tare::offsets(record)? {
        if let Some(s) = samples.get_mut(role.column()) {
            for x in s.iter_mut() {
                x.1 -= zero;
            }
            applied.push(role.column());
        }
    }
    metadata.extend(record.iter().map(|(k, v)| (k.clone(), v.clone())));
    metadata.insert(key::TARE_APPLIED.to_owned(), applied.join(","));
    Ok(())
}

/// The MCAP files named by `paths`: files as given, folders expanded to their `*.mcap`
/// files (sorted by name, not recursive).
pub fn expand_paths(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.extension()
                        .is_some_and(|x| x.eq_ignore_ascii_case("mcap"))
                })
                .collect();
            files.sort();
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}
