//! `hydrobench analyse`: recordings -> cycles -> Table 1 per series, the with/without
//! comparison and the energy figures.

// The argument docs are the --help text, where `[s]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::analysis::{Options, analyse_runs_with_progress, cycle_frame};
use hydrobench_analyse::table::write_table;
use hydrobench_analyse::xlsx::Workbook;

use super::args::{ParamsFile, Shown, WorkbookFile};
use super::print;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// MCAP recordings, or folders of them.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Run-metadata key that names a series (repeatable), e.g. `--by accumulator`.
    #[arg(long)]
    pub by: Vec<String>,
    /// Print the whole analysis as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the whole analysis as JSON to this file (the text report still prints).
    #[arg(long, value_name = "FILE")]
    pub json_out: Option<PathBuf>,
    /// Write the per-cycle table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the per-cycle table as Parquet.
    #[arg(long)]
    pub parquet: Option<PathBuf>,
    #[command(flatten)]
    pub workbook: WorkbookFile,
    /// Model parameter file for the energies.
    #[command(flatten)]
    pub params: ParamsFile,
    #[command(flatten)]
    pub shown: Shown,
    /// Detect phases from the boom rate even when the valve command is recorded.
    #[arg(long)]
    pub no_valve: bool,
    /// Shortest lift or lower phase [s] (default 0.5).
    #[arg(long)]
    pub min_phase_s: Option<f64>,
    /// Boom rate that starts a lift or lowering [rad/s] (default 0.02; ends at 0.4 x this).
    #[arg(long)]
    pub rate_on_rad_s: Option<f64>,
    /// Window after a stop for the stop transient and the log decrement [s] (default 2).
    #[arg(long)]
    pub stop_window_s: Option<f64>,
    /// Log decrement at or below which a cycle is flagged for seal wear (default 0.533).
    #[arg(long)]
    pub seal_wear_decrement: Option<f64>,
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let mut opts = Options::new(args.by.clone())?;
    let c = &mut opts.cycles;
    c.use_valve = !args.no_valve;
    if let Some(v) = args.min_phase_s {
        c.min_phase_s = v;
    }
    if let Some(v) = args.rate_on_rad_s {
        c.rate_on_rad_s = v;
        c.rate_off_rad_s = 0.4 * v;
    }
    if let Some(v) = args.stop_window_s {
        c.stop_window_s = v;
    }
    if let Some(v) = args.seal_wear_decrement {
        c.seal_wear_decrement = v;
    }
    opts.params = args.params.load()?;
    args.workbook.check()?;
    let bar = super::progress::bar("recordings");
    let a = analyse_runs_with_progress(&args.paths, &opts, &|p| super::progress::show(&bar, p))?;
    bar.finish_and_clear();
    for r in &a.runs {
        if let Some(d) = &r.damage {
            eprintln!("warning: {}: not read completely: {d}", r.name);
        }
        for (col, f) in &r.flagged {
            eprintln!(
                "warning: {}: {col}: {} flagged samples excluded (error {}, not available {}, out of range {})",
                r.name,
                f.total(),
                f.error,
                f.not_available,
                f.out_of_range
            );
        }
    }
    for (_, err) in &a.failed {
        eprintln!("error: {err}");
    }
    anyhow::ensure!(
        !a.runs.is_empty(),
        "no recording could be read ({} failed)",
        a.failed.len()
    );
    let mut frame = cycle_frame(&a)?;
    for path in [&args.csv, &args.parquet].into_iter().flatten() {
        write_table(path, &mut frame).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.json_out {
        let text = serde_json::to_string_pretty(&a)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    args.workbook
        .write(&Workbook::of_analysis(&a, args.shown.lang))?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&a)?)?;
    } else {
        print::analysis(out, &a, args.shown.lang, args.shown.units)?;
    }
    Ok(if a.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
