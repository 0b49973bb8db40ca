//! End-to-end: `hydrobench demo` records the virtual stand (the stand twin), analyses the
//! recordings and writes the report. The peaks in `summary.json` are checked against the
//! twin's own per-cycle peaks (simulated here without the transducers, the CAN/MCAP path, noise
//! or quantisation), an independent computation of the same peaks; the rest against the
//! calibration targets of docs/twin.md.

use std::process::Command;

use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_stand::twin::{self, Condition, TwinParams};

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
    // The demo's stand is the twin (acquire::twin), seeds 1 (without) and 2 (with): its own
    // per-cycle peaks, before the transducers, are an independent computation of the peaks
    // the analysis finds in the recordings.
    let params = Params::lv184a10().expect("params");
    let bench = Scenario::bench_series().expect("scenario");
    let tw = TwinParams::lv184a10_stand().expect("twin");
    let stand = |acc: bool| {
        twin::run(
            &params,
            &tw,
            &Condition::Healthy,
            &bench,
            acc,
            1 + u64::from(acc),
        )
        .expect("run")
    };
    let (without, with) = (stand(false), stand(true));

    let mut means = Vec::new();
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
        // Recorded = the twin's peak through a 1 ms transducer lag (a spike of ~20 ms loses a
        // little), plus sensor noise (0.02 MPa sigma: the maximum of a noisy transient is biased
        // up by a few sigma) and 0.001 MPa quantisation.
        for (k, (rec, sim)) in recorded.iter().zip(&run.cycles).enumerate() {
            let d = rec - sim.peak_mpa;
            assert!(
                (-0.2..=0.15).contains(&d),
                "{series} cycle {}: recorded {rec} vs twin {}",
                k + 1,
                sim.peak_mpa
            );
        }
        means.push(t1["mean"].as_f64().expect("mean"));
    }
    // docs/twin.md: the healthy twin's Table 1 next to the paper's bench (17.933 MPa without
    // the accumulator, SD 1.03; skewness and kurtosis of no single outlier).
    let t1 = &summary["table1"]["without"];
    assert!(
        (means[0] / 17.933 - 1.0).abs() < 0.05,
        "mean without {}",
        means[0]
    );
    for series in ["without", "with"] {
        let t = &summary["table1"][series];
        let (skew, kurt) = (
            t["skewness"].as_f64().expect("skew"),
            t["kurtosis"].as_f64().expect("kurt"),
        );
        assert!(
            skew.abs() < 1.5 && kurt < 3.0,
            "{series}: skewness {skew}, kurtosis {kurt}"
        );
    }
    let sd = t1["standard_deviation"].as_f64().expect("sd");
    assert!((0.7..=1.4).contains(&sd), "SD without {sd}");
    let ratio = summary["peak_ratio"].as_f64().expect("peak_ratio");
    assert!(
        (ratio / (means[0] / means[1]) - 1.0).abs() < 1e-9,
        "ratio {ratio}"
    );
    // The accumulator returns 25-35 % of the lift's energy (paper: about 30 %).
    let share = summary["accumulator_energy_share"].as_f64().expect("share");
    assert!((0.25..=0.35).contains(&share), "share {share}");
    // The paper's model against a plant richer than it: the paper's level of model vs
    // experiment (R^2 0.948), neither the model against itself (0.9999) nor a broken fit.
    let r2 = summary["table2"]["r_squared"].as_f64().expect("r2");
    assert!((0.90..=0.99).contains(&r2), "R^2 {r2}");
    // A healthy stand: no seal alarm.
    let alarms = summary["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .filter(|c| c["seal_wear"] == true)
        .count();
    assert_eq!(alarms, 0, "healthy stand with seal alarms");
    // Its condition (hydrobench diagnose, in the report): both runs, every judged quantity OK,
    // the precharge within 5 % of the twin's 8 MPa (docs/diagnose.md).
    let diagnosis = summary["diagnosis"].as_array().expect("diagnosis");
    for acc in [false, true] {
        assert!(
            diagnosis.iter().any(|d| d["accumulator"] == acc),
            "accumulator {acc}: {diagnosis:?}"
        );
    }
    for d in diagnosis {
        let v = d["verdict"].as_str().expect("verdict");
        assert!(matches!(v, "OK" | "INFO"), "healthy stand: {d}");
    }
    let p0 = diagnosis
        .iter()
        .find(|d| d["quantity"] == "P0")
        .and_then(|d| d["estimate"].as_f64())
        .expect("P0");
    assert!((p0 - 8e6).abs() < 0.05 * 8e6, "P0 {p0}");
}
