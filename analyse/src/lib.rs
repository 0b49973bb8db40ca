//! hydrobench-analyse: trace tables, cycles, the paper's Table 1 and Table 2 statistics.
//!
//! The data path of this crate, one module per arrow: MCAP recording -> [`load`] (raw CAN
//! frames decoded with the recording's own DBC, channels aligned on one time base) -> a
//! trace (the shared schema of `hydrobench_model::trace`, so a simulated run enters here
//! too) -> [`cycles`] (lift / lower / hold, per-cycle peaks, decrement, energies) ->
//! [`stats`] (Excel's Descriptive Statistics = Table 1, Excel's Regression + correlation =
//! Table 2, the with/without-accumulator comparison) -> [`analysis`] (a batch of runs in
//! series) and [`table`] (polars frames, CSV/Parquet). Printing them is presentation: the
//! `hydrobench` CLI does it with the labels and number formats of hydrobench-reports.
//!
//! Model vs experiment for a recorded run is one path, [`replay`]: [`accumulator`] decides
//! whether the accumulator was connected (flag, then run metadata, then data), the run's
//! segments give the cycles the model replays, and [`compare`] computes Table 2, NRMSE and
//! the peak errors. `hydrobench fit`, `check` and `report` all take it.
//!
//! The stand's condition (seals, leakage, precharge, damper), each with a verdict and its
//! evidence, and the baseline a drift gate compares against: [`diagnose`].
//!
//! The report of recordings, from loading to `index.html` (each run's replay and diagnosis
//! done once, every stage timed by [`timings`]), mapped into the plain data of
//! hydrobench-reports: [`report`].
//!
//! The same numbers as an Excel workbook (`analyse --xlsx`, `report --xlsx`): Table 1 and
//! Table 2 as Excel's Data Analysis tools lay them out, the cycles, energies, metadata and
//! the diagnosis: [`xlsx`].
//!
//! ```
//! use hydrobench_analyse::stats::descriptive;
//!
//! // The paper's Table 1, "with accumulator" column (peaks from tests/data/table1-peaks.csv).
//! let peaks = [8.742, 9.823, 9.875, 9.916, 9.953, 10.235, 10.266, 10.377, 11.659, 11.977, 12.241];
//! let t1 = descriptive(&peaks)?;
//! assert_eq!(format!("{:.3}", t1.mean), "10.460");
//! assert_eq!(format!("{:.4}", t1.standard_error.expect("n > 1")), "0.3199");
//! # Ok::<(), hydrobench_analyse::Error>(())
//! ```
#![warn(missing_docs)]

pub mod accumulator;
pub mod analysis;
pub mod batch;
pub mod catalog;
pub mod compare;
pub mod design;
pub mod diagnose;
pub mod load;
pub mod replay;
pub mod report;
pub mod residuals;
pub mod table;
pub mod timings;
pub mod xlsx;

/// Cycles of a trace (hydrobench-cycles, polars-free, shared with the recorder).
pub use hydrobench_cycles as cycles;
/// The paper's statistics (hydrobench-cycles).
pub use hydrobench_cycles::stats;

/// Everything that can go wrong in this crate; messages carry the evidence.
///
/// A variant either shows its cause in its own message or exposes it as the error's
/// `source`, never both, so that an error chain (`{:#}`) says each cause once: the other
/// crates' errors are forwarded (transparent: their own causes are their sources), the causes this
/// crate adds context to ([`Error::Comparison`]) are sources.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A polars operation failed (reading, writing or converting a table).
    #[error("table: {0}")]
    Polars(polars::error::PolarsError),
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A table path whose extension is neither `.csv` nor `.parquet`.
    #[error("unsupported table file extension {found:?}: expected \"csv\" or \"parquet\"")]
    Extension {
        /// The extension found (empty when there is none).
        found: String,
    },
    /// A column that the caller asked for is not in the table.
    #[error("no column {name:?}; the table has {available:?}")]
    MissingColumn {
        /// The column asked for.
        name: String,
        /// The columns the table has.
        available: Vec<String>,
    },
    /// A column that cannot be read as numbers.
    #[error("column {name:?} is not numeric (type {dtype})")]
    NotNumeric {
        /// The column.
        name: String,
        /// Its polars data type.
        dtype: String,
    },
    /// Columns of unequal length where equal lengths are required.
    #[error("column {name:?} has {found} values, expected {expected}")]
    Length {
        /// The column.
        name: String,
        /// Expected number of values.
        expected: usize,
        /// Number of values found.
        found: usize,
    },
    /// A statistic that is undefined for so few values.
    #[error("{statistic} needs at least {needed} values, found {found}")]
    TooFew {
        /// The statistic.
        statistic: &'static str,
        /// Minimum number of values.
        needed: usize,
        /// Number of values given.
        found: usize,
    },
    /// The model failed: a parameter file, a cycle it cannot start from, a replay.
    #[error(transparent)]
    Model(#[from] hydrobench_model::Error),
    /// A cycle measure or statistic failed (hydrobench-cycles; its message says which).
    #[error(transparent)]
    Cycles(#[from] hydrobench_cycles::Error),
    /// Reading or decoding a recording failed (the acquire crate's error; the reader's
    /// name the file). Transparent: the acquire crate's errors expose their causes (the OS
    /// error, the mcap crate's) as sources, so the chain says each cause once.
    #[error(transparent)]
    Acquire(hydrobench_can::Error),
    /// A run-metadata value that does not parse (the model crate's `bench` vocabulary).
    #[error(transparent)]
    RunMeta(hydrobench_model::Error),
    /// Nothing says whether the accumulator was connected ([`accumulator::decide`]).
    #[error(
        "the recording does not say whether the accumulator was connected: no {key} run \
         metadata and no {column} samples",
        key = hydrobench_model::bench::key::ACCUMULATOR,
        column = hydrobench_model::trace::P_ACCUMULATOR_MPA
    )]
    AccumulatorUnknown,
    /// A recording without a cycle to replay ([`replay::replay_cycles`]).
    #[error("no cycle (lower, then lift) found")]
    NoCycle,
    /// A cycle asked for that the recording does not have.
    #[error("has {found} cycles, cycle {asked} was asked for")]
    NoSuchCycle {
        /// The 1-based cycle number asked for.
        asked: usize,
        /// The cycles the recording has.
        found: usize,
    },
    /// A recording or baseline that `diagnose` cannot judge (the message says what is
    /// missing or which baseline does not match).
    #[error("diagnose: {0}")]
    Diagnose(String),
    /// A design problem that cannot be posed (a free parameter, a constraint, the bounds).
    #[error("design: {0}")]
    Design(String),
    /// Model vs experiment failed over one stretch (a cycle, or all cycles).
    #[error("model vs experiment over {stretch}")]
    Comparison {
        /// "cycle 3", "all cycles".
        stretch: String,
        /// Why.
        #[source]
        source: Box<Error>,
    },
    /// An error in one file, named once (`error` is not a `source`: it is part of the message,
    /// with its own chain of causes, so that a batch's per-file line says everything).
    #[error("{}: {}", path.display(), with_causes(error.as_ref()))]
    InFile {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong in it.
        error: Box<Error>,
    },
    /// Reading, writing or listing a file failed (the file named, the OS error as source).
    #[error("{action} {}", path.display())]
    File {
        /// `reading`, `writing`, `creating`, `listing`, `removing`.
        action: &'static str,
        /// The file or folder.
        path: std::path::PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A catalog file that cannot be used (a manifest that is not one, a part that does not
    /// read or write).
    #[error("catalog {}: {reason}", path.display())]
    Catalog {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong, with the evidence.
        reason: String,
    },
    /// A catalog written by another schema version (see `catalog::SCHEMA_VERSION`).
    #[error(
        "catalog {}: schema version {found}, this hydrobench reads and writes version \
         {expected}; catalog into a new folder (the recordings are the source: cataloguing \
         them again rebuilds it)",
        path.display()
    )]
    CatalogVersion {
        /// The manifest.
        path: std::path::PathBuf,
        /// The version found (`none` when the manifest has none).
        found: String,
        /// The version this build writes.
        expected: i64,
    },
    /// A catalog folder that holds other files but no manifest.
    #[error(
        "{}: not a catalog (no {manifest}, and the folder is not empty); give a new or empty \
         folder",
        path.display(),
        manifest = catalog::MANIFEST
    )]
    NotACatalog {
        /// The folder.
        path: std::path::PathBuf,
    },
    /// A step of a report failed (the step named: `analysing`, `hashing FILE`, ...; the
    /// cause as source).
    #[error("{step}")]
    Report {
        /// What the report was doing.
        step: String,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A report of which no recording could be read (each file's reason, naming it).
    #[error("no recording could be read: {}", .0.join("; "))]
    NoRecording(Vec<String>),
    /// A trend report of a catalog without an analysed run in the dates and stand asked
    /// for (the message says how many were catalogued and failed).
    #[error("{0}")]
    NoTrendRuns(String),
    /// Drawing a figure or writing the report (hydrobench-reports' error, whose messages
    /// name the figure or the file).
    #[error(transparent)]
    Reports(#[from] hydrobench_reports::Error),
    /// An Excel workbook that cannot be written where asked ([`xlsx`]: a name not ending
    /// in `.xlsx`, a folder that does not exist, a file that exists without `--force`);
    /// the message names the file.
    #[error("{0}")]
    Workbook(String),
    /// A statistic that is undefined for this data (constant series, non-finite values...).
    #[error("{statistic} is undefined: {reason}")]
    Undefined {
        /// The statistic.
        statistic: &'static str,
        /// Why, with the offending value.
        reason: String,
    },
}

impl Error {
    /// True when the model failed on valid input (`hydrobench_model::Error::is_model_failure`:
    /// a simulation that diverged or left the physical state space), also inside a
    /// comparison: a check counts these as failures of the model, not as bad input.
    pub fn is_model_failure(&self) -> bool {
        match self {
            Error::Model(e) => e.is_model_failure(),
            Error::Comparison { source, .. } => source.is_model_failure(),
            _ => false,
        }
    }
}

impl From<polars::error::PolarsError> for Error {
    fn from(e: polars::error::PolarsError) -> Error {
        Error::Polars(e)
    }
}

impl From<hydrobench_can::Error> for Error {
    fn from(e: hydrobench_can::Error) -> Error {
        Error::Acquire(e)
    }
}

/// `error` followed by each of its causes, `: `-separated.
pub(crate) fn with_causes(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// `error`, said of the file `path`.
    pub fn in_file(path: &std::path::Path, error: Error) -> Error {
        Error::InFile {
            path: path.to_owned(),
            error: Box::new(error),
        }
    }
}
