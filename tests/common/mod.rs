//! What the end-to-end tests share: short recordings of the bench series through the
//! virtual stand, and the `hydrobench` binary's output checked for success.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::Trace;
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};

/// The first two cycles of the bench series with the accumulator, simulated by the paper's
/// model with the built-in parameters: the scenario and the trace.
pub fn two_cycles() -> (Scenario, Trace) {
    let params = Params::lv184a10().expect("default parameters");
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = 2;
    bench.loads_kg.truncate(2);
    let run = scenario::run(&params, &bench, true, SolverChoice::default()).expect("simulates");
    (bench, run.trace)
}

/// [`two_cycles`] recorded through the virtual stand (default options) into `dir/name`.
pub fn record_two_cycles(dir: &Path, name: &str) -> PathBuf {
    let (bench, trace) = two_cycles();
    let options = VirtualStandOptions::default();
    let meta = virtual_stand::run_metadata(&bench, true, &options);
    let path = dir.join(name);
    virtual_stand::record_run(&trace, &options, meta, &path, None).expect("records");
    path
}

/// The stdout of a `hydrobench` run that must succeed (its stderr in the failure).
pub fn succeeded(out: &Output) -> &[u8] {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    &out.stdout
}
