//! The command line: [`Cli`] (clap), one module per command with its arguments and its
//! `run`, and [`Outcome`], the one place where how a command ended becomes the exit code.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `eprintln!` that cannot panic: a message for a closed stderr is dropped, the command
/// goes on and its exit code says how it ended.
macro_rules! status {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod export;
mod import;
mod info;
mod progress;
mod record;
mod recover;
mod setup;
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
    /// Record live SocketCAN interfaces into an MCAP file (SIGINT/SIGTERM finish the file).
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
    /// record/import), a candump log, or onto a SocketCAN interface (in real time).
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
        Outcome::from(result).exit_code()
    }
}

/// How a command ended.
enum Outcome {
    /// It did its work (an interrupted recording is finished and kept: that is done too).
    Done,
    /// The reader of its output went away (`info x.mcap | head -1`): what it wanted was
    /// written, so the command ends quietly, as ripgrep does.
    ClosedPipe,
    /// Bad input or a failure to run; the error and its causes are printed.
    Failed(anyhow::Error),
}

impl From<anyhow::Result<()>> for Outcome {
    fn from(result: anyhow::Result<()>) -> Outcome {
        match result {
            Ok(()) => Outcome::Done,
            Err(e) if is_closed_pipe(&e) => Outcome::ClosedPipe,
            Err(e) => Outcome::Failed(e),
        }
    }
}

impl Outcome {
    /// 0 done (also for a closed pipe), 2 failed (clap's code for bad arguments too).
    fn exit_code(self) -> ExitCode {
        match self {
            Outcome::Done | Outcome::ClosedPipe => ExitCode::SUCCESS,
            Outcome::Failed(e) => {
                status!("error: {e:#}");
                ExitCode::from(2)
            }
        }
    }
}

/// True when an I/O error in `e`'s chain is a broken pipe.
fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        let kind = match cause.downcast_ref::<std::io::Error>() {
            Some(io) => Some(io.kind()),
            None => cause
                .downcast_ref::<hydrobench_acquire::Error>()
                .and_then(hydrobench_acquire::Error::io_kind),
        };
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}
