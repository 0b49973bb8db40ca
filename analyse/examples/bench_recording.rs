//! The input of the benchmark's Analyse workload (bench/workloads/analyse_hour.py): a
//! recording of bench cycles at the stand's rates (pressures at 1 kHz, angle and valve at
//! 100 Hz, as data/stand.dbc sends them), recorded through the virtual stand into an MCAP
//! file exactly as `hydrobench-acquire` writes one. Deterministic: the same arguments give
//! the same file.
//!
//! `cargo run --release -p hydrobench-analyse --example bench_recording -- OUT.mcap [SECONDS]`
//!
//! SECONDS defaults to 3600 (one hour, 400 cycles of 9 s, about 8 M frames).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use hydrobench_model::bench::{Accumulator, key};
use hydrobench_stand::virtual_stand::{RecordOptions, VirtualStandOptions, record_run_with};

#[path = "../benches/support/hour_trace.rs"]
mod hour_trace;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (out, seconds) = match args.as_slice() {
        [out] => (PathBuf::from(out), Ok(3600.0)),
        [out, s] => (PathBuf::from(out), s.parse::<f64>()),
        _ => {
            eprintln!("usage: bench_recording OUT.mcap [SECONDS (default 3600)]");
            return ExitCode::from(2);
        }
    };
    let seconds = match seconds {
        Ok(s) if s > 0.0 && s.is_finite() => s,
        _ => {
            eprintln!("SECONDS must be a positive number, found {:?}", args.get(1));
            return ExitCode::from(2);
        }
    };
    let mut meta = BTreeMap::new();
    meta.insert(key::ACCUMULATOR.to_owned(), Accumulator::On.to_string());
    meta.insert(
        key::SCENARIO.to_owned(),
        format!("bench_recording {seconds} s"),
    );
    // a scratch input of bench/run: a file left by an interrupted run is replaced
    let how = RecordOptions {
        tare: None,
        overwrite: true,
    };
    match record_run_with(
        &hour_trace::trace(seconds),
        &VirtualStandOptions::default(),
        meta,
        &out,
        &how,
        None,
    ) {
        Ok(c) => {
            println!("{}: {} frames", out.display(), c.frames());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("recording {}: {e:#}", out.display());
            ExitCode::FAILURE
        }
    }
}
