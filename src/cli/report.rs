//! `hydrobench report`: recordings -> analysis -> model comparison -> figures, `index.html`
//! and `summary.json`, built by `hydrobench_analyse::report::build`; or, for a catalog
//! folder, its trend report. `hydrobench demo` ends with the same [`build`].

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use hydrobench_analyse::report::{self as library, Built, ReportOptions};
use hydrobench_analyse::xlsx::Workbook;
use hydrobench_reports::Software;

use super::args::{ParamsFile, Recordings, Shown, WorkbookFile};
use super::print;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub recordings: Recordings,
    /// Output folder for index.html, summary.json and the PNG figures.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub params: ParamsFile,
    #[command(flatten)]
    pub shown: Shown,
    #[command(flatten)]
    pub workbook: WorkbookFile,
    /// With a catalog folder (LAKE/, see `hydrobench catalog`): the trends from this date on
    /// (YYYY-MM-DD, inclusive).
    #[arg(long, value_name = "DATE")]
    pub since: Option<String>,
    /// With a catalog folder: only this stand's runs (its name as recorded).
    #[arg(long, value_name = "NAME")]
    pub stand: Option<String>,
    /// A `hydrobench design` output folder: adds the Design section (its design.json).
    #[arg(long, value_name = "DIR")]
    pub design: Option<PathBuf>,
    /// Print on stderr where the time went, stage by stage (load, cycles, fits, model,
    /// figures, HTML).
    #[arg(long)]
    pub timings: bool,
}

/// Runs the command: exit 0 when every input was used, 1 when some were not (each named on
/// stderr; the report covers the others), as `analyse` and `catalog` do.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let inputs = &args.recordings.inputs;
    if let [lake] = inputs.as_slice()
        && lake.join(hydrobench_analyse::catalog::MANIFEST).is_file()
    {
        anyhow::ensure!(
            args.workbook.xlsx.is_none(),
            "--xlsx needs recordings: a catalog's trend report has no workbook (query the \
             catalog's Parquet parts instead, see docs/catalog.md)"
        );
        return super::trends::run(
            &library::trends::TrendOptions {
                lake,
                since: args.since.as_deref(),
                stand: args.stand.as_deref(),
                out: &args.out,
                lang: args.shown.lang,
            },
            out,
        );
    }
    anyhow::ensure!(
        args.since.is_none() && args.stand.is_none(),
        "--since and --stand need one catalog folder (LAKE/ with {}, see `hydrobench catalog`)",
        hydrobench_analyse::catalog::MANIFEST
    );
    if let Some(dir) = &args.design {
        anyhow::ensure!(
            dir.join("design.json").is_file(),
            "--design {}: no design.json there (the folder `hydrobench design --out` wrote)",
            dir.display()
        );
    }
    args.workbook.check()?;
    let opts = ReportOptions {
        design: args.design,
        ..options(args.out, args.params.params, args.shown)
    };
    let built = build(inputs, &opts, out, args.timings)?;
    args.workbook.write(&Workbook::of_report(&built))?;
    writeln!(out, "report: {}", built.index.display())?;
    for (_, why) in &built.failed {
        eprintln!("error: {why}");
    }
    Ok(if built.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The report's options as the command line gives them.
pub fn options(out: PathBuf, params: Option<PathBuf>, shown: Shown) -> ReportOptions {
    ReportOptions {
        lang: shown.lang,
        params,
        units: shown.units,
        software: Software::new("hydrobench", env!("CARGO_PKG_VERSION")),
        ..ReportOptions::new(out)
    }
}

/// Builds the report with a progress bar, prints its warnings on stderr (and the timings
/// when asked) and its key figures on `out`.
pub fn build(
    inputs: &[PathBuf],
    opts: &ReportOptions,
    out: &mut impl Write,
    timings: bool,
) -> anyhow::Result<Built> {
    let bar = super::progress::bar("recordings");
    let built = library::build(inputs, opts, &|p| super::progress::show(&bar, p));
    bar.finish_and_clear();
    let built = built?;
    for w in &built.warnings {
        eprintln!("warning: {w}");
    }
    if timings {
        print::timings(&built.timings);
    }
    print::key_figures(out, &built.analysis, &built.report, opts.lang)?;
    Ok(built)
}
