//! `hydrobench-sim`: the virtual stand, a bench without hardware. Simulates the bench
//! series on the stand twin (or the paper's model) and sends the frames a real stand would
//! send (DBC rates, noise, quantisation; or CiA 404 transmitters on a CANopen bus) into an
//! MCAP file through the recorder's decode path, a candump log, or onto a SocketCAN
//! interface in real time. `hydrobench-acquire sim` runs this binary.

use std::process::ExitCode;

use clap::Parser;

#[macro_use]
extern crate hydrobench_acquire;

mod sim;

/// The virtual stand of hydrobench: simulate the bench series and send the frames a real
/// stand would send into an MCAP file, a candump log, or onto a SocketCAN interface.
#[derive(Parser)]
#[command(name = "hydrobench-sim", version)]
struct Cli {
    #[command(flatten)]
    args: sim::Args,
}

fn main() -> ExitCode {
    hydrobench_acquire::command::exit_code(sim::run(Cli::parse().args))
}
