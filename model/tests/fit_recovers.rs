//! `fit` recovers the parameters a bench series was simulated with, from noisy, quantised
//! pressures (0.02 MPa Gaussian noise as the virtual stand's default, 0.001 MPa steps as
//! the DBC's P_Piston/P_Accumulator resolution), starting from perturbed values.

use hydrobench_model::fit::{FitCycle, FitOptions, FitReport, fit};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, Trace};

/// SplitMix64 + Box-Muller: deterministic Gaussian noise.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) + 1) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The bench series simulated with `params`, pressures with noise and quantisation, cut
/// into cycles from 0.5 s after each load exchange to the next one.
fn recorded_cycles(params: &Params, n: usize, seed: u64) -> Vec<FitCycle> {
    let bench = Scenario::bench_series().expect("bench scenario");
    let run = scenario::run(params, &bench, true, SolverChoice::default()).expect("simulates");
    let mut trace: Trace = run.trace.clone();
    let mut noise = Noise(seed);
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

fn perturbed(truth: &Params, values: &[(&str, f64)]) -> Params {
    let mut p = truth.clone();
    for (k, v) in values {
        p.set(k, *v).expect("inside bounds");
    }
    p
}

fn assert_recovered(report: &FitReport, truth: &Params) {
    for p in &report.parameters {
        let true_value = truth.get(&p.name).expect("known key");
        let (lo, hi) = (
            p.lower_95.expect("identifiable"),
            p.upper_95.expect("identifiable"),
        );
        assert!(
            lo <= true_value && true_value <= hi,
            "{}: true {true_value} outside [{lo}, {hi}] (estimate {}, start {})",
            p.name,
            p.estimate,
            p.start
        );
    }
}

#[test]
fn fit_recovers_three_parameters_within_their_intervals() {
    let truth = Params::lv184a10().expect("default");
    let cycles = recorded_cycles(&truth, 3, 7);
    let start = perturbed(
        &truth,
        &[("E_red", 1.3e9), ("d_ak", 0.005), ("c_visc", 3.0e4)],
    );
    let options = FitOptions::new(&["E_red", "d_ak", "c_visc"]);
    let report = fit(&start, &cycles, &options, &mut |_| {}).expect("fits");
    assert!(report.converged, "{}", report.termination);
    assert!(
        report.unidentifiable.is_empty(),
        "{:?}",
        report.unidentifiable
    );
    assert_recovered(&report, &truth);
    // The noise estimate finds the 0.02 MPa that was added, and the fit explains the data
    // down to it (weighted RMS ~1).
    assert!(
        (report.piston.noise_mpa - 0.02).abs() < 0.002,
        "{:?}",
        report.piston
    );
    assert!(
        (report.residual_rms - 1.0).abs() < 0.1,
        "{}",
        report.residual_rms
    );
    // The fitted file reads back with the estimates.
    let back = Params::from_toml_str(&report.fitted.to_toml_string("test")).expect("valid");
    assert_eq!(back.get("d_ak"), Some(report.parameters[1].estimate));
}

#[test]
fn line_volume_and_bulk_modulus_cannot_be_told_apart() {
    // Only V_sum / E_red enters the equations (the line's compliance, eq. 1).
    let truth = Params::lv184a10().expect("default");
    let cycles = recorded_cycles(&truth, 2, 11);
    let start = perturbed(&truth, &[("E_red", 1.2e9), ("V_sum", 0.009)]);
    let report = fit(
        &start,
        &cycles,
        &FitOptions::new(&["E_red", "V_sum"]),
        &mut |_| {},
    )
    .expect("fits");
    assert!(
        report.is_unidentifiable("E_red") && report.is_unidentifiable("V_sum"),
        "{:?}",
        report.unidentifiable
    );
    assert!(report.parameters.iter().all(|p| p.standard_error.is_none()));
}
