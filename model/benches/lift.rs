//! The two cases of benchmark workload 3 (bench/workloads/model_solve.py) with the adaptive
//! solver at rtol 1e-6, with accumulator: a 10 s lift (paper-lift) and one 11.4 s bench cycle
//! (the first cycle of bench-series: lower with 560 kg, lift). Each with the full trace of
//! `hydrobench simulate` and with the states alone (`Output::StatesWithoutEnergies`, the
//! work of the workload's scipy peer).

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Output, RunOptions, Scenario, SolverChoice, run, run_with};

/// The full-trace and states-only runs of one case, benchmarked as `<name>` and
/// `<name>_states_only`.
fn both_outputs(c: &mut Criterion, name: &str, scenario: &Scenario) {
    let params = Params::lv184a10().expect("default parameters");
    let solver = SolverChoice::Adaptive { rtol: 1e-6 };
    c.bench_function(name, |b| {
        b.iter(|| run(&params, scenario, true, solver).expect("runs"))
    });
    c.bench_function(&format!("{name}_states_only"), |b| {
        b.iter(|| {
            run_with(
                &params,
                scenario,
                &RunOptions::new(true)
                    .solver(solver)
                    .output(Output::StatesWithoutEnergies),
            )
            .expect("runs")
        })
    });
}

fn lift(c: &mut Criterion) {
    let scenario = Scenario::paper_lift().expect("paper-lift");
    both_outputs(c, "paper_lift_10s_adaptive_rtol1e-6", &scenario);
}

fn bench_cycle(c: &mut Criterion) {
    let mut scenario = Scenario::bench_series().expect("bench-series");
    scenario.cycles = 1;
    scenario.loads_kg.truncate(1);
    both_outputs(c, "bench_cycle_11s_adaptive_rtol1e-6", &scenario);
}

criterion_group!(benches, lift, bench_cycle);
criterion_main!(benches);
