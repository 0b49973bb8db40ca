//! The recorded cycles the fit's tests and benchmark fit to (`benches/fit.rs` includes this
//! file by path): a simulated bench series with the stand's noise and resolution.

use hydrobench_model::fit::FitCycle;
use hydrobench_model::noise::Rng;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, Trace};

/// The bench series simulated with `params`, pressures with noise and quantisation, cut
/// into cycles from 0.5 s after each load exchange to the next one: the first `n` cycles.
pub fn recorded_cycles(params: &Params, n: usize, seed: u64) -> Vec<FitCycle> {
    let bench = Scenario::bench_series().expect("bench scenario");
    let run = scenario::run(params, &bench, true, SolverChoice::default()).expect("simulates");
    let mut trace: Trace = run.trace.clone();
    let mut noise = Rng::new(seed);
    for name in [P_PISTON_MPA, P_ACCUMULATOR_MPA] {
        let col: Vec<f64> = trace
            .column(name)
            .expect("pressure")
            .iter()
            .map(|v| ((v + 0.02 * noise.normal()) / 0.001).round() * 0.001)
            .collect();
        trace.set_column(name, col);
    }
    let starts: Vec<f64> = run.summary.cycles.iter().map(|c| c.t_start_s).collect();
    let t_end = trace.t_s().last().copied().expect("rows");
    (0..n)
        .map(|c| {
            let end = starts.get(c + 1).copied().unwrap_or(t_end + 1.0);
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
