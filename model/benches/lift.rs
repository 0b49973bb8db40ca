//! A 10 s lift (paper-lift, with accumulator) with the adaptive solver at rtol 1e-6.

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};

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
}

criterion_group!(benches, lift);
criterion_main!(benches);
