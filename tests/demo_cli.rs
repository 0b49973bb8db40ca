//! End-to-end: `hydrobench demo` records the virtual stand, analyses the recordings and
//! writes the report. The numbers in `summary.json` are checked against the model's own
//! summary of the same bench series (simulated here without the CAN/MCAP path, noise or
//! quantisation), which is an independent computation of the same peaks.

use std::process::Command;

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};

#[test]
fn demo_writes_recordings_report_and_the_models_peaks() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("demo");
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in [
        "index.html",
        "summary.json",
        "runs/bench-off.mcap",
        "runs/bench-on.mcap",
        "figure-1.png",
    ] {
        let len = std::fs::metadata(out.join(f)).map_or(0, |m| m.len());
        assert!(len > 1000, "{f}: {len} bytes");
    }
    assert!(
        stdout.contains("peak ratio without/with accumulator"),
        "{stdout}"
    );

    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    let params = Params::lv184a10().expect("params");
    let bench = Scenario::bench_series().expect("scenario");
    let model = |acc| scenario::run(&params, &bench, acc, SolverChoice::default()).expect("run");
    let (without, with) = (model(false), model(true));

    for (series, run) in [("without", &without), ("with", &with)] {
        let t1 = &summary["table1"][series];
        assert_eq!(t1["count"].as_u64(), Some(11), "{series}: {t1}");
        let recorded: Vec<f64> = summary["cycles"]
            .as_array()
            .expect("cycles")
            .iter()
            .filter(|c| c["series"] == series)
            .map(|c| c["peak_mpa"].as_f64().expect("peak"))
            .collect();
        assert_eq!(recorded.len(), 11, "{series}");
        // Peaks of the recording = the model's peaks + sensor noise (0.02 MPa sigma: the
        // maximum of a noisy transient is biased up by a few sigma) + 0.001 MPa quantisation.
        for (k, (rec, sim)) in recorded.iter().zip(&run.summary.cycles).enumerate() {
            let d = rec - sim.peak_pressure_mpa;
            assert!(
                (-0.05..=0.15).contains(&d),
                "{series} cycle {}: recorded {rec} vs model {}",
                k + 1,
                sim.peak_pressure_mpa
            );
        }
    }
    let mean = |r: &scenario::Run| {
        r.summary
            .cycles
            .iter()
            .map(|c| c.peak_pressure_mpa)
            .sum::<f64>()
            / r.summary.cycles.len() as f64
    };
    let model_ratio = mean(&without) / mean(&with);
    let ratio = summary["peak_ratio"].as_f64().expect("peak_ratio");
    assert!(
        (ratio / model_ratio - 1.0).abs() < 0.01,
        "ratio {ratio} vs the model's {model_ratio}"
    );
    // The share measured from the recorded pressures (p C(P_A) dP_A summed over the samples)
    // is the model's share of energy delivered into the line (~0.30), up to sensor noise and
    // the boom rate's centred difference: 0.3034 vs 0.3023 when written. (Measured from the
    // gas energy released, as it was, it read 0.355: the throttle's loss included.)
    let share = summary["accumulator_energy_share"].as_f64().expect("share");
    assert!(
        (share / with.summary.accumulator_energy_share - 1.0).abs() < 0.02,
        "share {share} vs the model's {}",
        with.summary.accumulator_energy_share
    );
    // The paper's Table 2 level of model vs experiment (R^2 0.948).
    let r2 = summary["table2"]["r_squared"].as_f64().expect("r2");
    assert!(r2 >= 0.948, "R^2 {r2}");
}
