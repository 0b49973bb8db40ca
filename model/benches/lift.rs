//! The two cases of benchmark workload 3 (bench/workloads/model_solve.py) with the adaptive
//! solver at rtol 1e-6, with accumulator: a 10 s lift (paper-lift) and one 11.4 s bench cycle
//! (the first cycle of bench-series: lower with 560 kg, lift). Each with the full trace of
//! `hydrobench simulate` and with the states alone (`Output::StatesWithoutEnergies`, the
//! work of the workload's scipy peer).

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Output, Scenario, SolverChoice, run, run_with_output};

fn lift(c: &mut Criterion) {
    let params = Params::lv184a10().expect("default parameters");
    let scenario = Scenario::paper_lift().expect("paper-lift");
    c.bench_function("paper_lift_10s_adaptive_rtol1e-6", |b| {
        b.iter(|| {
            run(
                &params,
                &scenario,
                true,
                SolverChoice::Adaptive { rtol: 1e-6 },
            )
            .expect("runs")
        })
    });
    c.bench_function("paper_lift_10s_adaptive_rtol1e-6_states_only", |b| {
        b.iter(|| {
            run_with_output(
                &params,
                &scenario,
                true,
                SolverChoice::Adaptive { rtol: 1e-6 },
                Output::StatesWithoutEnergies,
            )
            .expect("runs")
        })
    });
}

fn bench_cycle(c: &mut Criterion) {
    let params = Params::lv184a10().expect("default parameters");
    let mut scenario = Scenario::bench_series().expect("bench-series");
    scenario.cycles = 1;
    scenario.loads_kg.truncate(1);
    c.bench_function("bench_cycle_11s_adaptive_rtol1e-6", |b| {
        b.iter(|| {
            run(
                &params,
                &scenario,
                true,
                SolverChoice::Adaptive { rtol: 1e-6 },
            )
            .expect("runs")
        })
    });
    c.bench_function("bench_cycle_11s_adaptive_rtol1e-6_states_only", |b| {
        b.iter(|| {
            run_with_output(
                &params,
                &scenario,
                true,
                SolverChoice::Adaptive { rtol: 1e-6 },
                Output::StatesWithoutEnergies,
            )
            .expect("runs")
        })
    });
}

criterion_group!(benches, lift, bench_cycle);
criterion_main!(benches);
