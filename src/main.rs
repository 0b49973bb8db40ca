//! `hydrobench`: the user-facing command line. Thin: it parses arguments and wires the
//! library crates together; every command lives in `cli/<command>.rs`.
//!
//! Every command prints through the one locked stdout passed to it and returns the io
//! errors; a closed pipe (`hydrobench table1 x.csv | head -1`) is recognised once, here,
//! and ends the program quietly with exit 0.

use std::io::{self, Write};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// Pressure recording, statistics, model and reports for the crane-boom test stand.
#[derive(Parser)]
#[command(name = "hydrobench", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record 11 cycles without and 11 with the accumulator on the virtual stand, analyse them and write the report.
    Demo(cli::demo::Args),
    /// Analyse recordings: cycles, Table 1 per series, the with/without comparison, energy.
    Analyse(cli::analyse::Args),
    /// Excel's Descriptive Statistics (the paper's Table 1) for columns of a CSV file.
    Table1(cli::table1::Args),
    /// Excel's Regression and correlation (the paper's Table 2) for two columns of a CSV file.
    Table2(cli::table2::Args),
    /// Simulate a scenario with the paper's model.
    Simulate(cli::simulate::Args),
    /// Sweep the accumulator's design parameters (V0 x P0 x d_ak).
    Sweep(cli::sweep::Args),
    /// Write the PNG/HTML report for recordings, or the trend figures of a catalog.
    Report(cli::report::Args),
    /// Catalog recordings into a Hive-partitioned Parquet dataset (runs, cycles, samples).
    Catalog(cli::catalog::Args),
    /// Fit free model parameters to recorded pressure traces (Levenberg-Marquardt).
    Fit(cli::fit::Args),
    /// Check the model against recordings; exit 1 when a threshold fails (a CI gate).
    Check(cli::check::Args),
    /// The stand's condition (seals, leakage, precharge, damper) with its evidence; exit 1 on an alarm.
    Diagnose(cli::diagnose::Args),
    /// The accumulator / damper design for the recorded cycles (peak, energy or Pareto), with its 95 % interval.
    Design(cli::design::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stdout = io::stdout();
    let mut out = stdout.lock();
    let result = run(cli.command, &mut out).and_then(|code| {
        out.flush()?;
        Ok(code)
    });
    match result {
        Ok(code) => code,
        // The reader went away (`hydrobench ... | head`): nothing more to say, as ripgrep does.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            // 2 = bad input or a failure to run; commands that judge data (check) return 1 themselves.
            ExitCode::from(2)
        }
    }
}

/// Runs `command`, printing to `out` (stdout; every command's io errors come back here).
fn run(command: Command, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    match command {
        Command::Demo(args) => cli::demo::run(args, out),
        Command::Analyse(args) => cli::analyse::run(args, out),
        Command::Table1(args) => cli::table1::run(args, out),
        Command::Table2(args) => cli::table2::run(args, out),
        Command::Simulate(args) => cli::simulate::run(args, out),
        // Writes its table to a file and its progress to stderr: nothing on stdout.
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Report(args) => cli::report::run(args, out),
        Command::Catalog(args) => cli::catalog::run(args, out),
        Command::Fit(args) => cli::fit::run(args, out),
        Command::Check(args) => cli::check::run(args, out),
        Command::Diagnose(args) => cli::diagnose::run(args, out),
        Command::Design(args) => cli::design::run(args, out),
    }
}

/// Whether a closed pipe on stdout is anywhere in `err`'s chain.
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        cause
            .downcast_ref::<io::Error>()
            .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    })
}
