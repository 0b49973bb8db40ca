//! End-to-end: `hydrobench diagnose` and `hydrobench check --baseline` on recordings of the
//! stand twin in each of its conditions (acquire's `twin`, the plant the virtual stand runs:
//! richer than the paper's model, which diagnose fits). The true values are the twin's:
//! P0 8 MPa (gas-leak=0.35: 5.2 MPa), d_ak 4 mm (clogged-damper=0.5: 2 mm), a_y 1e-12 at
//! 40 degC (internal-leak=0.5: 5.5 x), worn seals 0.15 x the Coulomb friction.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_stand::twin::{self, Condition, TwinParams};
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
use serde_json::Value;

fn hydrobench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
}

/// Records 6 cycles of the bench series on the twin in `condition`, with and without the
/// accumulator (seeds `seed` and `seed + 1`): the pair `diagnose` is given.
fn record_pair(dir: &Path, condition: &str, seed: u64) -> [PathBuf; 2] {
    let params = Params::lv184a10().expect("parameters");
    let tw = TwinParams::lv184a10_stand().expect("twin");
    let cond: Condition = condition.parse().expect("condition");
    let mut bench = Scenario::bench_series().expect("scenario");
    bench.cycles = 6;
    bench.loads_kg.truncate(6);
    [false, true].map(|acc| {
        let seed = seed + u64::from(acc);
        let run = twin::run(&params, &tw, &cond, &bench, acc, seed).expect("twin run");
        let options = VirtualStandOptions {
            seed,
            ..VirtualStandOptions::default()
        };
        let mut meta = virtual_stand::run_metadata(&bench, acc, &options);
        meta.insert(key::CONDITION.into(), condition.into());
        let name = condition.replace('=', "-");
        let path = dir.join(format!(
            "{name}-{seed}-{}.mcap",
            if acc { "on" } else { "off" }
        ));
        virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
        path
    })
}

fn diagnose(files: &[PathBuf]) -> (Output, Value) {
    let o = hydrobench()
        .arg("diagnose")
        .args(files)
        .arg("--json")
        .output()
        .expect("runs");
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (o, v)
}

/// `diagnose --save-baseline` of `files` into `dir/base.toml` (it must succeed): the file.
fn save_baseline(files: &[PathBuf], dir: &Path) -> PathBuf {
    let base = dir.join("base.toml");
    let o = hydrobench()
        .arg("diagnose")
        .args(files)
        .arg("--save-baseline")
        .arg(&base)
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    base
}

/// The finding `key` of the run with (`true`) or without the accumulator.
fn finding(v: &Value, accumulator: bool, key: &str) -> Value {
    v["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .find(|r| r["accumulator"] == accumulator)
        .and_then(|r| r["findings"].as_array())
        .and_then(|f| f.iter().find(|f| f["key"] == key))
        .cloned()
        .unwrap_or(Value::Null)
}

fn verdicts(v: &Value) -> Vec<(bool, String, String)> {
    let mut out = Vec::new();
    for r in v["runs"].as_array().into_iter().flatten() {
        for f in r["findings"].as_array().into_iter().flatten() {
            out.push((
                r["accumulator"] == true,
                f["key"].as_str().unwrap_or_default().to_owned(),
                f["verdict"].as_str().unwrap_or_default().to_owned(),
            ));
        }
    }
    out
}

#[test]
fn diagnose_tells_each_condition_of_the_twin_and_the_baseline_gate_catches_each() {
    let dir = tempfile::tempdir().expect("temp dir");
    let healthy = record_pair(dir.path(), "healthy", 21);

    // Healthy: exit 0, every judged quantity OK (the decrement with the accumulator and the
    // friction are evidence only: INFO).
    let (o, v) = diagnose(&healthy);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{v:#}{err}");
    for (acc, key, verdict) in verdicts(&v) {
        let expected = if key == "c_visc" || (acc && key == "log_decrement") {
            "INFO"
        } else {
            "OK"
        };
        assert_eq!(
            verdict, expected,
            "healthy, accumulator {acc}: {key}: {v:#}"
        );
    }
    let p0 = finding(&v, true, "P0")["estimate"].as_f64().expect("P0");
    assert!((p0 - 8e6).abs() < 0.05 * 8e6, "healthy P0 {p0}");
    let d_ak = finding(&v, true, "d_ak")["estimate"]
        .as_f64()
        .expect("d_ak");

    // A baseline of the healthy pair.
    let base = save_baseline(&healthy, dir.path());
    let check = |files: &[PathBuf]| {
        // Loose model thresholds: this test is about the baseline's drift gate.
        let o = hydrobench()
            .arg("check")
            .args(files)
            .arg("--baseline")
            .arg(&base)
            .args([
                "--min-r2",
                "0",
                "--max-nrmse",
                "10",
                "--max-peak-error-pct",
                "1000",
            ])
            .output()
            .expect("runs");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        (o.status.code(), text)
    };
    // New healthy runs (other seeds) pass the gate.
    let (code, text) = check(&record_pair(dir.path(), "healthy", 31));
    assert_eq!(code, Some(0), "{text}");

    // Each condition: diagnose's verdict, and the gate names the quantity that moved.
    let cases: [(&str, &str, &[&str]); 4] = [
        ("worn-seals", "log_decrement", &["log_decrement", "c_visc"]),
        ("gas-leak=0.35", "P0", &["P0"]),
        ("internal-leak", "a_y", &["a_y"]),
        ("clogged-damper", "d_ak", &["d_ak"]),
    ];
    for (condition, key, moved) in cases {
        let files = record_pair(dir.path(), condition, 41);
        let (o, v) = diagnose(&files);
        assert_eq!(o.status.code(), Some(1), "{condition}: {v:#}");
        let judged = |acc: bool| finding(&v, acc, key)["verdict"].as_str().map(str::to_owned);
        match condition {
            "worn-seals" => assert_eq!(judged(false).as_deref(), Some("ALARM"), "{v:#}"),
            "gas-leak=0.35" => {
                assert_eq!(judged(true).as_deref(), Some("ALARM"), "{v:#}");
                // True precharge 8 x (1 - 0.35) = 5.2 MPa.
                let est = finding(&v, true, "P0")["estimate"].as_f64().expect("P0");
                assert!((est - 5.2e6).abs() < 0.05 * 5.2e6, "P0 {est}");
            }
            "internal-leak" => {
                for acc in [false, true] {
                    let j = judged(acc);
                    assert!(
                        matches!(j.as_deref(), Some("WARN" | "ALARM")),
                        "accumulator {acc}: {j:?} {v:#}"
                    );
                }
            }
            _ => {
                // Half the bore (the twin's clogged-damper=0.5): the estimate moves with it.
                let est = finding(&v, true, "d_ak")["estimate"]
                    .as_f64()
                    .expect("d_ak");
                assert!(est < 0.7 * d_ak, "d_ak {est} vs healthy {d_ak}: {v:#}");
                assert_eq!(judged(true).as_deref(), Some("ALARM"), "{v:#}");
            }
        }
        let (code, text) = check(&files);
        assert_eq!(code, Some(1), "{condition}: {text}");
        assert!(
            moved
                .iter()
                .any(|q| text.contains(&format!("baseline: {q} "))),
            "{condition}: the gate names {moved:?}: {text}"
        );
    }
}

#[test]
fn diagnose_refuses_what_it_cannot_judge_naming_the_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let [off, on] = record_pair(dir.path(), "healthy", 51);
    // A damaged (cut) recording: exit 2, the file named, no verdict.
    let bytes = std::fs::read(&on).expect("reads");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).expect("writes");
    let (o, _) = diagnose(std::slice::from_ref(&cut));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cut.mcap") && err.contains("damaged"), "{err}");
    // A baseline diagnosed with another parameter file: exit 2, saying which.
    let base = save_baseline(std::slice::from_ref(&off), dir.path());
    let mut p = Params::lv184a10().expect("params");
    p.set("V0", 0.008).expect("inside bounds");
    let params = dir.path().join("v0.toml");
    std::fs::write(&params, p.to_toml_string("test")).expect("writes");
    let o = hydrobench()
        .arg("diagnose")
        .arg(&off)
        .arg("--baseline")
        .arg(&base)
        .arg("--params")
        .arg(&params)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another parameter file"), "{err}");
    // Not a baseline file at all.
    let o = hydrobench()
        .arg("diagnose")
        .arg(&off)
        .arg("--baseline")
        .arg(&off)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not a baseline file") || err.contains("stream did not contain valid UTF-8"),
        "{err}"
    );
}
