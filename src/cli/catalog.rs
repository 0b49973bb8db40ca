//! `hydrobench catalog RUNS... --out LAKE/`: recordings -> the run catalog (Hive-partitioned
//! Parquet: LAKE/runs, LAKE/cycles, LAKE/samples; docs/catalog.md), incrementally: a file
//! whose content is in already is skipped.

// The argument docs are the --help text, where `[Hz]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::catalog::{CatalogOptions, Lake, Status, WhenLocked};

use super::args::{ParamsFile, Recordings};
use super::progress;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub recordings: Recordings,
    /// The catalog folder (created when missing).
    #[arg(long, value_name = "LAKE")]
    pub out: PathBuf,
    #[command(flatten)]
    pub params: ParamsFile,
    /// Rate of the decimated samples table [Hz].
    #[arg(long, default_value_t = 20.0)]
    pub samples_hz: f64,
    /// Diagnose each new run (hydrobench diagnose: seals, leakage, precharge, damper) into
    /// the runs table's diag_* columns; a few seconds a run.
    #[arg(long)]
    pub diagnose: bool,
    /// Fail at once when another catalog run is writing into LAKE, instead of waiting for it.
    #[arg(long)]
    pub no_wait: bool,
}

/// Runs the command: exit 0 when every file is in, 1 when one went in as a `failed` row or
/// could not be catalogued (each named on stderr), 2 when LAKE cannot be used (also when
/// another run holds its lock and `--no-wait` is given; without it, the run waits).
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.samples_hz.is_finite() && args.samples_hz > 0.0,
        "--samples-hz must be a positive rate, found {}",
        args.samples_hz
    );
    let mut opts = CatalogOptions::new().context("catalog options")?;
    opts.analysis.params = args.params.load()?;
    opts.samples_hz = args.samples_hz;
    opts.diagnose = args.diagnose;
    let lake_shown = args.out.display().to_string();
    let waiting = |holder: Option<u32>| {
        let pid = holder.map_or_else(String::new, |p| format!(" (pid {p})"));
        eprintln!("waiting for another catalog run on {lake_shown}{pid} to finish ...");
    };
    let mut lake = Lake::open(
        &args.out,
        if args.no_wait {
            WhenLocked::Fail
        } else {
            WhenLocked::Wait(&waiting)
        },
    )?;
    let bar = progress::bar("recordings catalogued");
    let outcome = lake.add(&args.recordings.inputs, &opts, &|p| progress::show(&bar, p))?;
    bar.finish_and_clear();
    for (path, entry) in outcome.added.iter().map(|(_, e)| (&e.path, e)) {
        if entry.status == Status::Damaged {
            eprintln!("warning: {path}: damaged recording, catalogued as far as it reads");
        }
    }
    for (path, first) in &outcome.duplicates {
        eprintln!("warning: {path}: same content as {first}, catalogued once");
    }
    for e in &outcome.replaced {
        eprintln!(
            "note: {}: changed since it was catalogued, its old rows replaced",
            e.path
        );
    }
    for (_, why) in &outcome.failed {
        eprintln!("error: {why} (catalogued as a failed run)");
    }
    for (_, why) in &outcome.errors {
        eprintln!("error: {why}");
    }
    if outcome.leftovers_removed > 0 {
        eprintln!(
            "note: {lake_shown}: removed {} temporary or unlisted files a stopped catalog run had left",
            outcome.leftovers_removed
        );
    }
    let count = |s: Status| outcome.added.iter().filter(|(_, e)| e.status == s).count();
    writeln!(
        out,
        "{}: {} added ({} damaged, {} failed), {} replaced, {} unchanged, {} not catalogued; {} recordings in the catalog",
        args.out.display(),
        outcome.added.len(),
        count(Status::Damaged),
        count(Status::Failed),
        outcome.replaced.len(),
        outcome.unchanged,
        outcome.errors.len(),
        lake.entries().len()
    )?;
    Ok(if outcome.failed.is_empty() && outcome.errors.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
