//! Fit of E_red, d_ak and c_visc to the 11-cycle bench series (the demo's size), from values
//! 30 %, 25 % and 50 % off; pressures with 0.02 MPa deterministic noise, 0.001 MPa steps.

#[path = "../tests/support/mod.rs"]
mod support;

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_model::fit::{FitOptions, fit};
use hydrobench_model::params::Params;

fn fit_bench(c: &mut Criterion) {
    let truth = Params::lv184a10().expect("default parameters");
    // All 11 cycles of the bench series.
    let data = support::recorded_cycles(&truth, 11, 3);
    let mut start = truth.clone();
    for (k, v) in [("E_red", 1.3e9), ("d_ak", 0.005), ("c_visc", 3.0e4)] {
        start.set(k, v).expect("inside bounds");
    }
    let options = FitOptions::new(&["E_red", "d_ak", "c_visc"]);
    let mut group = c.benchmark_group("fit");
    group.sample_size(10);
    group.bench_function("bench_series_11_cycles_3_free", |b| {
        b.iter(|| fit(&start, &data, &options, &mut |_| {}).expect("fits"))
    });
    group.finish();
}

criterion_group!(benches, fit_bench);
criterion_main!(benches);
