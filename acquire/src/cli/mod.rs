//! The command line: [`Cli`] (clap), one module per command with its arguments and its
//! `run`, and [`Outcome`], the one place where how a command ended becomes the exit code.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod export;
mod import;
mod info;
mod record;
mod recover;
mod sim;

/// CAN acquisition for the hydrobench test stand.
#[derive(Parser)]
#[command(name = "hydrobench-acquire", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record live SocketCAN interfaces into an MCAP file (SIGINT/SIGTERM finish the file,
    /// SIGHUP closes it and starts the next).
    Record(record::Args),
    /// Convert a candump -l log (file or - for stdin) into an MCAP recording.
    Import(import::Args),
    /// Write a recording's raw frames as a candump -l log (replayable with canplayer).
    Export(export::Args),
    /// Show channels, counts, time span, metadata and counters of a recording.
    Info(info::Args),
    /// Rewrite a damaged or unfinished recording as a valid indexed file.
    Recover(recover::Args),
    /// Virtual stand: simulate the bench series and send the frames a real stand would
    /// send (DBC rates, noise, quantisation) into an MCAP file (the same decode path as
    /// record/import), a candump log, or onto a SocketCAN interface (in real time). Runs
    /// the hydrobench-sim binary with these arguments (hydrobench-sim --help).
    Sim(sim::Args),
}

impl Cli {
    /// Runs the command; its exit code.
    pub fn run(self) -> ExitCode {
        let result = match self.command {
            Command::Record(args) => record::run(args),
            Command::Import(args) => import::run(args),
            Command::Export(args) => export::run(args),
            Command::Info(args) => info::run(args),
            Command::Recover(args) => recover::run(args),
            Command::Sim(args) => sim::run(args),
        };
        hydrobench_acquire::command::exit_code(result)
    }
}
