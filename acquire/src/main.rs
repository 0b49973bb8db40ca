//! `hydrobench-acquire`: record the stand's CAN bus into MCAP, import/export candump
//! logs, inspect and recover recordings. Thin: clap and the exit code in `cli/mod.rs`, one
//! file per command in `cli/`, the work in the library.

use std::process::ExitCode;

use clap::Parser;

#[macro_use]
extern crate hydrobench_acquire;

mod cli;

fn main() -> ExitCode {
    cli::Cli::parse().run()
}
