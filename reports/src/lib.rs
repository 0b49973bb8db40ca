//! PNG figures and the self-contained HTML report of hydrobench.
//!
//! The last arrow of the data path: statistics, energies and traces come in as plain data
//! (slices of `f64` in engineering units, small structs, key/value metadata), figures go out
//! as PNG bytes and the report as one `index.html` with the figures embedded as data URIs,
//! plus `summary.json` with the same numbers. This crate does not depend on the analyse
//! crate (no dataframes): the caller maps its results into the types here.
//!
//! Text is drawn with the embedded DejaVu Sans (see `assets/README.md`), so figures need
//! no system fonts and Russian labels render. Every figure and the report take a [`Lang`];
//! [`i18n`] holds every label of both languages and [`number`] every number format, for
//! the `hydrobench` CLI's printed tables too.
//!
//! ```
//! use hydrobench_reports::{figures, Lang, Xy};
//!
//! // A pressure transient [MPa] over time [s]: the paper's Fig. 5, one curve each.
//! let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
//! let without: Vec<f64> = t.iter().map(|t| 10.0 + 8.0 * (-t).exp() * (12.0 * t).sin().abs()).collect();
//! let with: Vec<f64> = t.iter().map(|t| 10.0 + 5.0 * (-t).exp() * (12.0 * t).sin().abs()).collect();
//! let png = figures::pressure_with_without(Xy::new(&t, &without), Xy::new(&t, &with), None, Lang::Ru)?;
//! assert_eq!(&png[1..4], b"PNG");
//! # Ok::<(), hydrobench_reports::Error>(())
//! ```
//!
//! A report: fill a [`Report`] (every field is optional or a list), then write
//! `index.html` and `summary.json` into one folder.
//!
//! ```
//! use hydrobench_reports::{
//!     figures, write_report, write_summary, summary_json, Figure, Flag, InputFile, Lang, Report,
//!     RunMeta, SealWear, Software,
//! };
//!
//! let dir = tempfile::tempdir().expect("tempdir");
//! let lang: Lang = "ru".parse()?;
//! let report = Report {
//!     lang,
//!     software: Some(Software::new("hydrobench", "0.1.0")),
//!     inputs: vec![InputFile::from_bytes("params.toml", b"d_c = 0.11\n")],
//!     runs: vec![RunMeta {
//!         name: "with.mcap".into(),
//!         series: "with".into(),
//!         cycles: 11,
//!         metadata: vec![("notes".into(), "<script>alert(1)</script>".into())],
//!     }],
//!     // The analysis decided the seals are worn, at its limit (the paper's 0.533).
//!     flags: vec![Flag::seal_wear(SealWear { log_decrement: 0.52, worn: true, limit: 0.533 }, lang)],
//!     seal_wear_limit: Some(0.533),
//!     figures: vec![Figure {
//!         caption: "Peaks".into(),
//!         png: figures::peak_boxplots(&[17.0, 18.0, 19.5], &[10.0, 10.5, 11.0], lang)?,
//!     }],
//!     ..Report::default()
//! };
//! let index = write_report(dir.path(), &report)?;
//! write_summary(dir.path(), &summary_json(&report)?)?;
//! let html = std::fs::read_to_string(index).expect("read");
//! assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
//! assert!(!html.contains("<script>"));
//! # Ok::<(), hydrobench_reports::Error>(())
//! ```
#![warn(missing_docs)]

pub mod design;
pub mod figures;
mod font;
pub mod html;
pub mod i18n;
pub mod number;
mod report;
pub mod summary;
pub mod traceability;
pub mod units;

pub use figures::{Peak, Phase, PhaseKind, RunPlot, SweepPoint, Xy};
pub use html::write_report;
pub use i18n::{Lang, labels};
pub use report::{
    ConditionRow, CycleEnergy, CycleRow, DescriptiveStats, Figure, Flag, FlagStatus, Report,
    ResidualPhase, ResidualRow, RunMeta, SealWear, Table1, Table2,
};
pub use summary::{summary_json, write_summary};
pub use traceability::{InputFile, Software};

/// Errors of the reports crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Input data that cannot be drawn or tabulated (the message says what and where).
    #[error("invalid input for {what}: {detail}")]
    Input {
        /// The figure or table being made.
        what: &'static str,
        /// What is wrong, with the values found.
        detail: String,
    },
    /// Plotters failed while drawing.
    #[error("drawing {what} failed")]
    Draw {
        /// The figure being drawn.
        what: &'static str,
        /// The backend's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The embedded font could not be registered with plotters.
    #[error("the embedded DejaVuSans.ttf is not a valid font")]
    Font,
    /// PNG encoding failed.
    #[error("encoding {what} as PNG failed")]
    Png {
        /// The figure being encoded.
        what: &'static str,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// A file could not be read or written.
    #[error("{action} {path}")]
    Io {
        /// "reading", "writing" or "creating".
        action: &'static str,
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// `summary.json` could not be serialised.
    #[error("serialising summary.json")]
    Json(#[from] serde_json::Error),
    /// A language code other than `en` or `ru`.
    #[error("unknown language {found:?}: expected \"en\" or \"ru\"")]
    Lang {
        /// What was given.
        found: String,
    },
}

/// Result of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Writes `bytes` to `path` atomically, mapping the error to [`Error::Io`] with the path.
///
/// The bytes go to a temporary file in the same folder, which is renamed over `path` once
/// complete: a CI job or a browser that reads the report folder while it is written, or after
/// the process was killed, sees the old file or the new one, never half of one.
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let io = |source| Error::Io {
        action: "writing",
        path: path.display().to_string(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".hydrobench-");
    // The mode `fs::write` would give (0o666 less the umask), not the temp file's private 0o600.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
