//! `fit` recovers the parameters a bench series was simulated with, from noisy, quantised
//! pressures (0.02 MPa Gaussian noise as the virtual stand's default, 0.001 MPa steps as
//! the DBC's P_Piston/P_Accumulator resolution), starting from perturbed values.

mod support;

use hydrobench_model::fit::{FitOptions, FitReport, fit};
use hydrobench_model::params::Params;
use support::recorded_cycles;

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
