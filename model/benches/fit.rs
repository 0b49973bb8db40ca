//! Fit of E_red, d_ak and c_visc to the 11-cycle bench series (the demo's size), from values
//! 30 %, 25 % and 50 % off; pressures with 0.02 MPa deterministic noise, 0.001 MPa steps.

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_model::fit::{FitCycle, FitOptions, fit};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA};

fn cycles(params: &Params) -> Vec<FitCycle> {
    let bench = Scenario::bench_series().expect("bench scenario");
    let run = scenario::run(params, &bench, true, SolverChoice::default()).expect("simulates");
    let mut trace = run.trace.clone();
    let mut state: u64 = 3;
    let mut uniform = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) + 1) as f64 / (1u64 << 53) as f64
    };
    for name in [P_PISTON_MPA, P_ACCUMULATOR_MPA] {
        let col: Vec<f64> = trace
            .column(name)
            .expect("pressure")
            .iter()
            .map(|v| {
                let n = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
                ((v + 0.02 * n) / 0.001).round() * 0.001
            })
            .collect();
        trace.set_column(name, col);
    }
    let starts: Vec<f64> = run.summary.cycles.iter().map(|c| c.t_start_s).collect();
    (0..starts.len())
        .map(|c| {
            let end = starts.get(c + 1).copied().unwrap_or(f64::INFINITY);
            FitCycle::from_trace(
                &trace,
                starts[c] + 0.5,
                end,
                true,
                &format!("cycle {}", c + 1),
            )
            .expect("cycle")
        })
        .collect()
}

fn fit_bench(c: &mut Criterion) {
    let truth = Params::lv184a10().expect("default parameters");
    let data = cycles(&truth);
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
