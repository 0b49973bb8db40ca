//! The input both acquire benches run on: one bench cycle of the built-in bench series
//! (11.4 s of trace, 25,203 frames through the virtual stand), simulated with the accumulator.

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};
use hydrobench_model::trace::Trace;

/// The first cycle of `data/scenarios/bench-series.toml` and its simulated trace.
pub fn one_cycle() -> (Scenario, Trace) {
    let mut scenario = Scenario::bench_series().expect("bench-series");
    scenario.cycles = 1;
    scenario.loads_kg.truncate(1);
    let trace = run(
        &Params::lv184a10().expect("parameters"),
        &scenario,
        true,
        SolverChoice::default(),
    )
    .expect("runs")
    .trace;
    (scenario, trace)
}
