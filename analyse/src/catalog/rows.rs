//! One recording -> its rows in `runs`, `cycles` and `samples` (the columns are listed in
//! docs/catalog.md, in this order), and the runs read back for the trend report.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use hydrobench_model::bench::{Accumulator, key};
use hydrobench_model::trace::{Role, T_S};
use polars::prelude::*;

use super::columns::{Frame, write_part};
use super::{CatalogOptions, Entry, SCHEMA_VERSION, Status, UNKNOWN_STAND, io_at};
use super::{is_date, partition_value, utc};
use crate::analysis::{RunResult, analyse_loaded_run};
use crate::diagnose::{Quantity, RunDiagnosis};
use crate::load::{LoadedRun, load_recording_bytes};
use crate::stats::descriptive;
use crate::{Error, Result, with_causes};

/// The table of one row per recording.
pub const RUNS_TABLE: &str = "runs";
/// The table of one row per cycle.
pub const CYCLES_TABLE: &str = "cycles";
/// The decimated traces.
pub const SAMPLES_TABLE: &str = "samples";

/// `LAKE/<table>/stand=S/date=D/<sha>.parquet`.
fn part_path(root: &Path, table: &str, entry: &Entry, sha: &str) -> PathBuf {
    root.join(table)
        .join(format!("stand={}", entry.stand))
        .join(format!("date={}", entry.date))
        .join(format!("{sha}.parquet"))
}

/// Removes a recording's parts (those it has; a missing one is no error).
pub(super) fn remove_parts(root: &Path, sha: &str, entry: &Entry) -> Result<()> {
    for table in [RUNS_TABLE, CYCLES_TABLE, SAMPLES_TABLE] {
        let path = part_path(root, table, entry, sha);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(io_at("removing", &path)(e));
            }
            _ => {}
        }
    }
    Ok(())
}

/// What is known of the file itself, whether or not it could be analysed.
struct FileFacts<'a> {
    path: &'a Path,
    sha: &'a str,
    bytes: u64,
    modified_ns: Option<i128>,
}

/// Analyses `path` and writes its parts; the manifest entry and, for a `failed` row, the
/// error. `Err` only when its rows cannot be written.
pub(super) fn catalog_file(
    root: &Path,
    path: &Path,
    bytes: &[u8],
    sha: &str,
    opts: &CatalogOptions,
) -> Result<(Entry, Option<String>)> {
    let meta = std::fs::metadata(path).map_err(io_at("reading", path))?;
    let facts = FileFacts {
        path,
        sha,
        bytes: bytes.len() as u64,
        modified_ns: meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map(|d| d.as_nanos() as i128),
    };
    let analysed = load_recording_bytes(path, bytes, &opts.analysis.load).and_then(|run| {
        let result =
            analyse_loaded_run(&run, &opts.analysis).map_err(|e| Error::in_file(path, e))?;
        Ok((run, result))
    });
    match analysed {
        Ok((run, result)) => {
            let started = run
                .metadata
                .get(key::RECORDING_STARTED_UNIX_NS)
                .and_then(|v| v.parse::<i64>().ok());
            let (date, date_source) = match started {
                Some(ns) => (utc(i128::from(ns)).0, "recorder"),
                None => (mtime_date(&facts), "file_modified"),
            };
            let entry = Entry {
                path: path.display().to_string(),
                bytes: facts.bytes,
                stand: partition_value(run.metadata.get(key::STAND).map_or("", String::as_str)),
                date,
                status: if run.damage.is_some() {
                    Status::Damaged
                } else {
                    Status::Ok
                },
            };
            let diagnosis = opts.diagnose.then(|| {
                let p = &opts.analysis.params;
                crate::diagnose::diagnose_analysed(&run, &result, p, p).map_err(|e| with_causes(&e))
            });
            let mut row = run_row(&facts, &entry, date_source, None, Some((&run, &result)))?;
            diagnosis_columns(&mut row, diagnosis.as_ref())?;
            write_part(&part_path(root, RUNS_TABLE, &entry, sha), row)?;
            if !result.cycles.is_empty() {
                write_part(
                    &part_path(root, CYCLES_TABLE, &entry, sha),
                    cycle_rows(&facts, &run, &result)?,
                )?;
            }
            if !run.trace.is_empty() {
                write_part(
                    &part_path(root, SAMPLES_TABLE, &entry, sha),
                    sample_rows(sha, &run, opts.samples_hz)?,
                )?;
            }
            Ok((entry, None))
        }
        Err(e) => {
            let error = with_causes(&e);
            let entry = Entry {
                path: path.display().to_string(),
                bytes: facts.bytes,
                stand: UNKNOWN_STAND.to_owned(),
                date: mtime_date(&facts),
                status: Status::Failed,
            };
            let mut row = run_row(&facts, &entry, "file_modified", Some(&error), None)?;
            diagnosis_columns(&mut row, None)?;
            write_part(&part_path(root, RUNS_TABLE, &entry, sha), row)?;
            Ok((entry, Some(error)))
        }
    }
}

/// The `runs` row's diagnosis columns: `diag_worst`, `diag_error`, and per quantity
/// `diag_<key>_estimate`, `_se`, `_verdict` (SI units, [`Quantity::unit`]); all null when
/// the run was not diagnosed.
fn diagnosis_columns(
    row: &mut DataFrame,
    diagnosis: Option<&std::result::Result<RunDiagnosis, String>>,
) -> Result<()> {
    let mut f = Frame::new(1);
    let ok = diagnosis.and_then(|d| d.as_ref().ok());
    f.text("diag_worst", [ok.map(|d| d.worst().label().to_owned())]);
    f.text(
        "diag_error",
        [diagnosis.and_then(|d| d.as_ref().err().cloned())],
    );
    for q in Quantity::ALL {
        let finding = ok.and_then(|d| d.finding(q));
        let k = q.key();
        f.f64_1(
            &format!("diag_{k}_estimate"),
            finding.and_then(|x| x.estimate),
        );
        f.f64_1(&format!("diag_{k}_se"), finding.and_then(|x| x.se));
        f.text(
            &format!("diag_{k}_verdict"),
            [finding.map(|x| x.verdict.label().to_owned())],
        );
    }
    let extra = f.finish()?;
    row.hstack_mut(extra.columns())
        .map(|_| ())
        .map_err(Error::Polars)
}

fn mtime_date(facts: &FileFacts<'_>) -> String {
    utc(facts.modified_ns.unwrap_or(0)).0
}

fn now_utc_text() -> String {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    let (d, t) = utc(ns);
    format!("{d}T{t}Z")
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn sum(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = v.flatten().filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum())
}

fn as_i64(v: u64) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

/// The one row of `runs`; `analysed` is `None` for a failed file (every analysis column
/// null).
fn run_row(
    facts: &FileFacts<'_>,
    entry: &Entry,
    date_source: &str,
    error: Option<&str>,
    analysed: Option<(&LoadedRun, &RunResult)>,
) -> Result<DataFrame> {
    let mut f = Frame::new(1);
    let (run, result) = analysed.unzip();
    let meta = run.map(|r| &r.metadata);
    let acq = run.map(|r| &r.acquisition);
    let text = |m: Option<&BTreeMap<String, String>>, k: &str| m.and_then(|m| m.get(k)).cloned();
    let int = |m: Option<&BTreeMap<String, String>>, k: &str| {
        m.and_then(|m| m.get(k)).and_then(|v| v.parse::<i64>().ok())
    };
    let float = |m: Option<&BTreeMap<String, String>>, k: &str| {
        m.and_then(|m| m.get(k)).and_then(|v| v.parse::<f64>().ok())
    };
    f.i64_1("schema_version", Some(SCHEMA_VERSION));
    f.text_1("sha256", Some(facts.sha));
    f.text_1("path", Some(&entry.path));
    f.text(
        "file_name",
        [facts
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())],
    );
    f.i64_1("bytes", Some(as_i64(facts.bytes)));
    f.text_1("status", Some(entry.status.as_str()));
    f.text_1("error", error);
    f.text("damage", [run.and_then(|r| r.damage.clone())]);
    f.text_1("catalogued_utc", Some(&now_utc_text()));
    f.text_1("date_source", Some(date_source));
    let started = int(meta, key::RECORDING_STARTED_UNIX_NS);
    f.i64_1("started_unix_ns", started);
    f.text(
        "started_utc",
        [started.map(|ns| {
            let (d, t) = utc(i128::from(ns));
            format!("{d}T{t}Z")
        })],
    );
    f.i64_1("trace_origin_ns", int(meta, key::TRACE_ORIGIN_NS));
    f.text("stand_name", [text(meta, key::STAND)]);
    f.text("operator", [text(meta, key::OPERATOR)]);
    f.text(
        "accumulator",
        [meta
            .and_then(|m| Accumulator::from_metadata(m).ok().flatten())
            .map(|a| a.as_str().to_owned())],
    );
    f.f64_1("load_kg", float(meta, key::LOAD_KG));
    f.text("loads_kg", [text(meta, key::LOADS_KG)]);
    f.f64_1("t_oil_c", float(meta, key::T_OIL_C));
    f.text("notes", [text(meta, key::NOTES)]);
    f.text("source", [text(meta, key::SOURCE)]);
    f.text("tool", [text(meta, key::TOOL)]);
    f.text("scenario", [text(meta, key::SCENARIO)]);
    f.text("seed", [text(meta, key::SEED)]);
    f.text("faults", [text(meta, key::FAULTS)]);
    f.text(
        "metadata_json",
        [meta.and_then(|m| serde_json::to_string(m).ok())],
    );
    for k in [
        "frames",
        "kernel_drops",
        "error_frames",
        "bus_off",
        "remote_frames",
        "unknown_id_frames",
        "bad_lines_skipped",
        "first_frame_ns",
        "last_frame_ns",
    ] {
        f.i64_1(k, int(acq, k));
    }
    f.text(
        "acquisition_json",
        [acq.and_then(|m| serde_json::to_string(m).ok())],
    );
    f.i64_1("trace_rows", run.map(|r| as_i64(r.trace.len() as u64)));
    f.f64_1(
        "trace_duration_s",
        run.and_then(|r| Some(r.trace.t_s().last()? - r.trace.t_s().first()?)),
    );
    f.i64_1(
        "flagged_samples",
        run.map(|r| as_i64(r.flagged.values().map(|x| x.total()).sum())),
    );
    f.text(
        "flagged_json",
        [run.and_then(|r| serde_json::to_string(&r.flagged).ok())],
    );
    f.i64_1("unknown_frames", run.map(|r| as_i64(r.unknown_frames)));
    // The cycles: Table 1 of the peaks, means, energy totals.
    let cycles = result.map_or(&[][..], |r| r.cycles.as_slice());
    f.i64_1("cycles", result.map(|_| cycles.len() as i64));
    f.i64_1(
        "seal_wear_cycles",
        result.map(|_| cycles.iter().filter(|c| c.seal_wear).count() as i64),
    );
    let peaks: Vec<f64> = cycles.iter().map(|c| c.peak_piston_mpa).collect();
    let t1 = if peaks.is_empty() {
        None
    } else {
        Some(descriptive(&peaks)?)
    };
    let t = t1.as_ref();
    f.f64_1("peak_mean_mpa", t.map(|t| t.mean));
    f.f64_1("peak_standard_error_mpa", t.and_then(|t| t.standard_error));
    f.f64_1("peak_median_mpa", t.map(|t| t.median));
    f.f64_1("peak_mode_mpa", t.and_then(|t| t.mode));
    f.f64_1(
        "peak_standard_deviation_mpa",
        t.and_then(|t| t.standard_deviation),
    );
    f.f64_1(
        "peak_sample_variance_mpa2",
        t.and_then(|t| t.sample_variance),
    );
    f.f64_1("peak_kurtosis", t.and_then(|t| t.kurtosis));
    f.f64_1("peak_skewness", t.and_then(|t| t.skewness));
    f.f64_1("peak_range_mpa", t.map(|t| t.range));
    f.f64_1("peak_minimum_mpa", t.map(|t| t.minimum));
    f.f64_1("peak_maximum_mpa", t.map(|t| t.maximum));
    f.f64_1("peak_sum_mpa", t.map(|t| t.sum));
    f.f64_1(
        "peak_confidence_level_95_mpa",
        t.and_then(|t| t.confidence_level_95),
    );
    let it = || cycles.iter();
    f.f64_1(
        "mean_steady_lift_mpa",
        mean(it().map(|c| c.steady_lift_mpa)),
    );
    f.f64_1("mean_overshoot_pct", mean(it().map(|c| c.overshoot_pct)));
    f.f64_1("mean_rise_time_s", mean(it().filter_map(|c| c.rise_time_s)));
    f.f64_1(
        "mean_peak_accumulator_mpa",
        mean(it().filter_map(|c| c.peak_accumulator_mpa)),
    );
    f.f64_1(
        "mean_log_decrement",
        mean(it().filter_map(|c| c.log_decrement)),
    );
    f.f64_1("pump_energy_kj", sum(it().map(|c| Some(c.pump_energy_kj))));
    let cylinder = sum(it().map(|c| Some(c.cylinder_energy_kj)));
    f.f64_1("cylinder_energy_kj", cylinder);
    f.f64_1(
        "accumulator_stored_kj",
        sum(it().map(|c| c.accumulator_stored_kj)),
    );
    f.f64_1(
        "accumulator_returned_kj",
        sum(it().map(|c| c.accumulator_returned_kj)),
    );
    let delivered = sum(it().map(|c| c.accumulator_delivered_kj));
    f.f64_1("accumulator_delivered_kj", delivered);
    f.f64_1(
        "accumulator_share",
        match (delivered, cylinder) {
            (Some(d), Some(c)) if c != 0.0 => Some(d / c),
            _ => None,
        },
    );
    f.f64_1(
        "mean_accumulator_share",
        mean(it().filter_map(|c| c.accumulator_share)),
    );
    f.finish()
}

/// One row per cycle: the run's keys, then every [`crate::cycles::Cycle`] field.
fn cycle_rows(facts: &FileFacts<'_>, run: &LoadedRun, result: &RunResult) -> Result<DataFrame> {
    let cs = &result.cycles;
    let n = cs.len();
    let mut f = Frame::new(n);
    let meta = &run.metadata;
    let rep = |v: Option<String>| std::iter::repeat_n(v, n);
    f.text("sha256", rep(Some(facts.sha.to_owned())));
    f.text("path", rep(Some(facts.path.display().to_string())));
    f.text(
        "accumulator",
        rep(Accumulator::from_metadata(meta)
            .ok()
            .flatten()
            .map(|a| a.as_str().to_owned())),
    );
    f.text("operator", rep(meta.get(key::OPERATOR).cloned()));
    let started = meta
        .get(key::RECORDING_STARTED_UNIX_NS)
        .and_then(|v| v.parse::<i64>().ok());
    f.i64("started_unix_ns", std::iter::repeat_n(started, n));
    // The load of each cycle from `loads_kg` (one per cycle), else the run's `load_kg`.
    let loads: Vec<f64> = meta
        .get(key::LOADS_KG)
        .map(|v| v.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_default();
    let run_load = meta.get(key::LOAD_KG).and_then(|v| v.parse::<f64>().ok());
    f.f64(
        "load_kg",
        cs.iter()
            .map(|c| loads.get(c.cycle.wrapping_sub(1)).copied().or(run_load)),
    );
    f.i64("cycle", cs.iter().map(|c| Some(c.cycle as i64)));
    let col = |f: &mut Frame, name: &str, get: &dyn Fn(&crate::cycles::Cycle) -> Option<f64>| {
        f.f64(name, cs.iter().map(get));
    };
    col(&mut f, "t_lift_start_s", &|c| Some(c.t_lift_start_s));
    col(&mut f, "t_lift_end_s", &|c| Some(c.t_lift_end_s));
    col(&mut f, "lift_duration_s", &|c| Some(c.lift_duration_s));
    col(&mut f, "angle_range_rad", &|c| Some(c.angle_range_rad));
    col(&mut f, "peak_piston_mpa", &|c| Some(c.peak_piston_mpa));
    col(&mut f, "t_peak_s", &|c| Some(c.t_peak_s));
    col(&mut f, "steady_lift_mpa", &|c| Some(c.steady_lift_mpa));
    col(&mut f, "overshoot_mpa", &|c| Some(c.overshoot_mpa));
    col(&mut f, "overshoot_pct", &|c| Some(c.overshoot_pct));
    col(&mut f, "rise_time_s", &|c| c.rise_time_s);
    col(&mut f, "peak_accumulator_mpa", &|c| c.peak_accumulator_mpa);
    col(&mut f, "log_decrement", &|c| c.log_decrement);
    f.boolean("seal_wear", cs.iter().map(|c| Some(c.seal_wear)));
    col(&mut f, "pump_energy_kj", &|c| Some(c.pump_energy_kj));
    col(&mut f, "cylinder_energy_kj", &|c| {
        Some(c.cylinder_energy_kj)
    });
    col(&mut f, "accumulator_stored_kj", &|c| {
        c.accumulator_stored_kj
    });
    col(&mut f, "accumulator_returned_kj", &|c| {
        c.accumulator_returned_kj
    });
    col(&mut f, "accumulator_delivered_kj", &|c| {
        c.accumulator_delivered_kj
    });
    col(&mut f, "accumulator_share", &|c| c.accumulator_share);
    f.finish()
}

/// Every n-th row of the trace (n from the median sample interval and `hz`), with every
/// role's column (nulls for a role the recording lacks, so every part has one schema).
fn sample_rows(sha: &str, run: &LoadedRun, hz: f64) -> Result<DataFrame> {
    let t = run.trace.t_s();
    let mut dt: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    dt.sort_by(f64::total_cmp);
    let step = match dt.get(dt.len() / 2) {
        Some(&d) if hz > 0.0 => ((1.0 / (hz * d)).round() as usize).max(1),
        _ => 1,
    };
    let rows: Vec<usize> = (0..t.len()).step_by(step).collect();
    let mut f = Frame::new(rows.len());
    f.text(
        "sha256",
        std::iter::repeat_n(Some(sha.to_owned()), rows.len()),
    );
    f.f64(T_S, rows.iter().map(|&i| Some(t[i])));
    for role in Role::ALL {
        let col = run.trace.column(role.column());
        f.f64(
            role.column(),
            rows.iter().map(|&i| col.and_then(|c| c.get(i).copied())),
        );
    }
    f.finish()
}

/// A run of the catalog as the trend report reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrendRun {
    /// The `stand` partition (as in the folder name).
    pub stand: String,
    /// The `date` partition.
    pub date: String,
    /// The file catalogued.
    pub path: String,
    /// `ok`, `damaged` or `failed`.
    pub status: String,
    /// When the recorder started \[ns since the epoch\] (None: not recorded).
    pub started_unix_ns: Option<i64>,
    /// `on`, `off` or None.
    pub accumulator: Option<String>,
    /// Cycles found.
    pub cycles: Option<i64>,
    /// Mean peak piston pressure \[MPa\].
    pub peak_mean_mpa: Option<f64>,
    /// Delivered over cylinder energy, all cycles.
    pub accumulator_share: Option<f64>,
    /// Mean log decrement.
    pub mean_log_decrement: Option<f64>,
    /// The diagnosed precharge P0 \[Pa\] (`catalog --diagnose`; None otherwise).
    pub precharge_pa: Option<f64>,
}

/// The runs of the catalog in `root` from `since` (a date, inclusive) of `stand` (the name
/// as recorded), read from the `runs` parts whose partitions match (the others are not
/// opened). Sorted by date, start time, path.
pub fn read_trend_runs(
    root: &Path,
    since: Option<&str>,
    stand: Option<&str>,
) -> Result<Vec<TrendRun>> {
    let want_stand = stand.map(partition_value);
    let mut out = Vec::new();
    let table = root.join(RUNS_TABLE);
    if !table.is_dir() {
        return Ok(out);
    }
    for s in sorted_dir(&table)? {
        let Some(stand) = partition(&s, "stand") else {
            continue;
        };
        if want_stand.as_ref().is_some_and(|w| *w != stand) {
            continue;
        }
        for d in sorted_dir(&s)? {
            let Some(date) = partition(&d, "date") else {
                continue;
            };
            if !is_date(&date) || since.is_some_and(|since| date.as_str() < since) {
                continue;
            }
            for file in sorted_dir(&d)? {
                if file.extension().is_none_or(|e| e != "parquet") {
                    continue;
                }
                out.extend(read_runs_part(&file, &stand, &date)?);
            }
        }
    }
    out.sort_by(|a, b| {
        (&a.date, a.started_unix_ns, &a.path).cmp(&(&b.date, b.started_unix_ns, &b.path))
    });
    Ok(out)
}

fn sorted_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io_at("listing", dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    v.sort();
    Ok(v)
}

/// `value` of a folder named `name=value`.
fn partition(dir: &Path, name: &str) -> Option<String> {
    let n = dir.file_name()?.to_str()?;
    n.strip_prefix(name)?.strip_prefix('=').map(str::to_owned)
}

fn read_runs_part(file: &Path, stand: &str, date: &str) -> Result<Vec<TrendRun>> {
    let cols = [
        "path",
        "status",
        "started_unix_ns",
        "accumulator",
        "cycles",
        "peak_mean_mpa",
        "accumulator_share",
        "mean_log_decrement",
        "diag_P0_estimate",
    ];
    let df = ParquetReader::new(File::open(file).map_err(io_at("reading", file))?)
        .with_columns(Some(cols.iter().map(|c| (*c).to_owned()).collect()))
        .finish()
        .map_err(|e| Error::Catalog {
            path: file.to_owned(),
            reason: e.to_string(),
        })?;
    let bad = |e: PolarsError| Error::Catalog {
        path: file.to_owned(),
        reason: e.to_string(),
    };
    let text = |name: &str| -> Result<Vec<Option<String>>> {
        Ok(df
            .column(name)
            .map_err(bad)?
            .str()
            .map_err(bad)?
            .iter()
            .map(|v| v.map(str::to_owned))
            .collect())
    };
    let int = |name: &str| -> Result<Vec<Option<i64>>> {
        Ok(df
            .column(name)
            .map_err(bad)?
            .i64()
            .map_err(bad)?
            .iter()
            .collect())
    };
    let float = |name: &str| -> Result<Vec<Option<f64>>> {
        Ok(df
            .column(name)
            .map_err(bad)?
            .f64()
            .map_err(bad)?
            .iter()
            .collect())
    };
    let (path, status, acc) = (text("path")?, text("status")?, text("accumulator")?);
    let (started, cycles) = (int("started_unix_ns")?, int("cycles")?);
    let (peak, share, dec) = (
        float("peak_mean_mpa")?,
        float("accumulator_share")?,
        float("mean_log_decrement")?,
    );
    let p0 = float("diag_P0_estimate")?;
    Ok((0..df.height())
        .map(|i| TrendRun {
            stand: stand.to_owned(),
            date: date.to_owned(),
            path: path[i].clone().unwrap_or_default(),
            status: status[i].clone().unwrap_or_default(),
            started_unix_ns: started[i],
            accumulator: acc[i].clone(),
            cycles: cycles[i],
            peak_mean_mpa: peak[i],
            accumulator_share: share[i],
            mean_log_decrement: dec[i],
            precharge_pa: p0[i],
        })
        .collect())
}
