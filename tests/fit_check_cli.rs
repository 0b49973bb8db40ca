//! End-to-end: the bench series simulated with known parameters, sent through the virtual
//! stand (0.02 MPa sensor noise, the DBC's 0.001 MPa quantisation, CAN frames at the DBC's
//! rates) into an MCAP recording by the acquisition path; then `hydrobench fit` recovers
//! the parameters and `hydrobench check` passes with them and fails (exit 1) with a
//! perturbed one.

use std::path::{Path, PathBuf};
use std::process::Command;

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::P_ACCUMULATOR_MPA;
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};

fn hydrobench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
}

/// Records the first `cycles` cycles of the bench series with the default parameters.
fn record(dir: &Path, cycles: usize) -> PathBuf {
    record_config(dir, cycles, true)
}

/// As [`record`], with or without the accumulator.
fn record_config(dir: &Path, cycles: usize, accumulator: bool) -> PathBuf {
    let params = Params::lv184a10().expect("default parameters");
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = cycles;
    bench.loads_kg.truncate(cycles);
    let run =
        scenario::run(&params, &bench, accumulator, SolverChoice::default()).expect("simulates");
    let options = VirtualStandOptions {
        seed: 42,
        ..VirtualStandOptions::default()
    };
    let meta = virtual_stand::run_metadata(&bench, accumulator, &options);
    let path = dir.join(if accumulator {
        "with.mcap"
    } else {
        "without.mcap"
    });
    virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
    path
}

/// Records `cycles` cycles simulated with the accumulator, its pressure sensor stuck at
/// the start value (so the data says "not connected"), while the run metadata says
/// `accumulator = value`.
fn record_claiming(dir: &Path, cycles: usize, value: &str) -> PathBuf {
    let params = Params::lv184a10().expect("default parameters");
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = cycles;
    bench.loads_kg.truncate(cycles);
    let mut run = scenario::run(&params, &bench, true, SolverChoice::default()).expect("simulates");
    let pa = run.trace.column(P_ACCUMULATOR_MPA).expect("P_A")[0];
    run.trace
        .set_column(P_ACCUMULATOR_MPA, vec![pa; run.trace.len()]);
    let options = VirtualStandOptions::default();
    let mut meta = virtual_stand::run_metadata(&bench, true, &options);
    meta.insert(key::ACCUMULATOR.to_owned(), value.to_owned());
    let path = dir.join(format!("claims-{value}.mcap"));
    virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
    path
}

/// The default parameter file with `key` set to `value`.
fn params_with(dir: &Path, key: &str, value: f64) -> PathBuf {
    let mut p = Params::lv184a10().expect("default");
    p.set(key, value).expect("inside bounds");
    let path = dir.join(format!("{key}.toml"));
    std::fs::write(&path, p.to_toml_string("test")).expect("writes");
    path
}

#[test]
fn fit_recovers_and_check_gates_on_a_virtual_stand_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path(), 3);

    // Fit from perturbed values (E_red +30 %, d_ak +25 %, c_visc +50 %).
    let mut start = Params::lv184a10().expect("default");
    for (k, v) in [("E_red", 1.3e9), ("d_ak", 0.005), ("c_visc", 3.0e4)] {
        start.set(k, v).expect("inside bounds");
    }
    let start_path = dir.path().join("start.toml");
    std::fs::write(&start_path, start.to_toml_string("start")).expect("writes");
    let fitted = dir.path().join("fitted.toml");
    let o = hydrobench()
        .arg("fit")
        .arg(&rec)
        .arg("--params")
        .arg(&start_path)
        .args(["--free", "e_red,d_ak,c_visc", "--json", "--out"])
        .arg(&fitted)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let truth = Params::lv184a10().expect("default");
    let params = v["fit"]["parameters"].as_array().expect("parameters");
    assert_eq!(params.len(), 3);
    for p in params {
        let name = p["name"].as_str().expect("name");
        let true_value = truth.get(name).expect("known");
        let lo = p["lower_95"].as_f64().expect("identifiable");
        let hi = p["upper_95"].as_f64().expect("identifiable");
        assert!(
            lo <= true_value && true_value <= hi,
            "{name}: true {true_value} outside [{lo}, {hi}]: {p}"
        );
    }
    // The written file is a parameter file with the estimates.
    let back = Params::load(&fitted).expect("fitted file loads");
    assert_eq!(back.get("d_ak"), params[1]["estimate"].as_f64());

    // check: passes with the parameters that made the recording (and with the fitted ones).
    for p in [None, Some(&fitted)] {
        let mut cmd = hydrobench();
        cmd.arg("check").arg(&rec).arg("--json");
        if let Some(p) = p {
            cmd.arg("--params").arg(p);
        }
        let o = cmd.output().expect("runs");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        assert_eq!(o.status.code(), Some(0), "{v:#}");
        let r2 = v["files"][0]["comparison"]["overall"]["table2"]["r_squared"]
            .as_f64()
            .expect("R^2");
        assert!(r2 >= 0.948, "the paper's Table 2 level: R^2 {r2}");
    }

    // check: a damper bore of 8 mm instead of 4 mm (four times the throttle area) changes
    // the lift's pressure enough to fail the default R^2 >= 0.9 (R^2 ~0.81), with exit 1
    // and the failing threshold named.
    let bad = params_with(dir.path(), "d_ak", 0.008);
    let o = hydrobench()
        .arg("check")
        .arg(&rec)
        .arg("--params")
        .arg(&bad)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("FAIL") && stdout.contains("(min-r2)"),
        "{stdout}"
    );
}

#[test]
fn check_reports_a_missing_recording_with_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = hydrobench()
        .arg("check")
        .arg(dir.path().join("missing.mcap"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("missing.mcap"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn fit_rejects_an_unknown_free_parameter() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path(), 1);
    let o = hydrobench()
        .arg("fit")
        .arg(&rec)
        .args(["--free", "e_red,bogus", "--out"])
        .arg(dir.path().join("f.toml"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown parameter \"bogus\""), "{err}");
}

#[test]
fn check_passes_without_the_accumulator_where_the_boom_swings_between_moves() {
    // Without the accumulator the stop transient rings through the holds, so each cycle
    // starts with the boom moving: its start speed and angle are fitted with the load.
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record_config(dir.path(), 3, false);
    let o = hydrobench()
        .arg("check")
        .arg(&rec)
        .arg("--json")
        .output()
        .expect("runs");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(o.status.code(), Some(0), "{v:#}");
    let overall = &v["files"][0]["comparison"]["overall"];
    // 0.02 MPa noise on a ~15 MPa range: R^2 near 1, RMSE near the noise.
    assert!(
        overall["table2"]["r_squared"].as_f64().expect("R^2") > 0.999,
        "{overall:#}"
    );
    assert!(
        overall["rmse_mpa"].as_f64().expect("rmse") < 0.03,
        "{overall:#}"
    );
}

/// `check` decided the accumulator from `--accumulator` or the metadata and rejected a
/// metadata value other than on/off; `report` took on/off from the metadata and anything
/// else from the data, silently, and neither said when metadata and data disagree. One
/// decision now: both take the metadata over the data and say so in one warning, and both
/// reject the bad value.
#[test]
fn check_and_report_decide_the_accumulator_alike_when_metadata_and_data_disagree() {
    let dir = tempfile::tempdir().expect("temp dir");
    // The metadata says on; the stuck accumulator pressure says not connected.
    let rec = record_claiming(dir.path(), 2, "on");
    let warning = format!(
        "warning: {}: accumulator on from the run metadata, but the accumulator pressure says not connected (P_A spans ",
        rec.display()
    );
    let check = hydrobench()
        .arg("check")
        .arg(&rec)
        .arg("--json")
        .output()
        .expect("runs");
    let v: serde_json::Value = serde_json::from_slice(&check.stdout).expect("json");
    let decision = &v["files"][0]["accumulator"];
    assert_eq!(decision["accumulator"], "on", "{v:#}");
    assert_eq!(decision["source"], "metadata", "{v:#}");
    let check_err = String::from_utf8_lossy(&check.stderr);
    assert!(check_err.contains(&warning), "{check_err}");
    let report = hydrobench()
        .arg("report")
        .arg(&rec)
        .arg("--out")
        .arg(dir.path().join("report"))
        .output()
        .expect("runs");
    let report_err = String::from_utf8_lossy(&report.stderr);
    assert!(report.status.success(), "{report_err}");
    assert!(report_err.contains(&warning), "{report_err}");
    let line = |text: &str| {
        text.lines()
            .find(|l| l.starts_with(&warning))
            .map(str::to_owned)
    };
    assert_eq!(line(&check_err), line(&report_err), "the same words");

    // A value that is neither on nor off: both refuse the file, with the same message.
    let bad = record_claiming(dir.path(), 1, "yes");
    let needle = "run metadata accumulator = \"yes\", expected on or off";
    let check = hydrobench().arg("check").arg(&bad).output().expect("runs");
    let check_err = String::from_utf8_lossy(&check.stderr);
    assert_eq!(check.status.code(), Some(2), "{check_err}");
    assert!(check_err.contains(needle), "{check_err}");
    let report = hydrobench()
        .arg("report")
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("bad-report"))
        .output()
        .expect("runs");
    let report_err = String::from_utf8_lossy(&report.stderr);
    assert!(!report.status.success(), "{report_err}");
    assert!(report_err.contains(needle), "{report_err}");
}

/// A cylinder bore of 0.10 m instead of 0.12 m drives the boom into its end stops: the
/// model rests there (no error) and fits the data badly, which a gate reports as failed
/// thresholds (exit 1), each named, not as bad input.
#[test]
fn check_with_a_wrong_bore_fails_its_thresholds_instead_of_refusing_the_input() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path(), 2);
    let params = params_with(dir.path(), "d_c", 0.10);
    // The threshold: R^2 0.948 (the fitted loads absorb part of the bore, R^2 0.935).
    let o = hydrobench()
        .arg("check")
        .arg(&rec)
        .arg("--params")
        .arg(&params)
        .args(["--min-r2", "0.948"])
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stdout.contains("FAIL"), "{stdout}");
    assert!(
        stdout.contains("R^2") || stdout.contains("peak") || stdout.contains("NRMSE"),
        "the failing thresholds are named: {stdout}"
    );
    assert!(stdout.contains("check failed"), "{stdout}");
}

/// A model that cannot replay a run (a precharge P0 of 15 MPa above the recorded
/// accumulator pressure: the gas law has no state to start from) costs the report its model
/// vs experiment for that run, not the report: Table 1, the figures and the flags are
/// written, the missing comparison is a warning (stderr and a flag), and the exit code is 0.
#[test]
fn report_keeps_what_needs_no_model_when_the_model_cannot_replay_a_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path(), 2);
    let params = params_with(dir.path(), "P0", 1.5e7);
    let out = dir.path().join("report");
    let o = hydrobench()
        .arg("report")
        .arg(&rec)
        .arg("--params")
        .arg(&params)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("model vs experiment left out"), "{err}");
    assert!(err.contains("below the precharge"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["table2"], serde_json::Value::Null, "{summary:#}");
    assert_eq!(summary["cycles"].as_array().map(Vec::len), Some(2));
    let flag = summary["flags"]
        .as_array()
        .expect("flags")
        .iter()
        .find(|f| {
            f["quantity"]
                .as_str()
                .is_some_and(|q| q.starts_with("Model vs experiment"))
        })
        .expect("a flag for the missing comparison");
    assert_eq!(flag["status"], "warning");
    assert!(std::fs::metadata(out.join("index.html")).is_ok_and(|m| m.len() > 1000));
}

/// Records the first `cycles` cycles of the bench series simulated with `params` (with the
/// accumulator) as `name`.
fn record_params(dir: &Path, params: &Params, cycles: usize, name: &str) -> PathBuf {
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = cycles;
    bench.loads_kg.truncate(cycles);
    let run = scenario::run(params, &bench, true, SolverChoice::default()).expect("simulates");
    let options = VirtualStandOptions {
        seed: 7,
        ..VirtualStandOptions::default()
    };
    let meta = virtual_stand::run_metadata(&bench, true, &options);
    let path = dir.join(name);
    virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
    path
}

/// `hydrobench fit <args> --free P0,V0 --json`: the exit code and the JSON on stdout (the
/// stderr as a string when stdout is no JSON).
fn fit_json(args: &[&std::ffi::OsStr]) -> (Option<i32>, serde_json::Value) {
    let o = hydrobench()
        .arg("fit")
        .args(args)
        .args(["--free", "P0,V0", "--json"])
        .output()
        .expect("runs");
    let v = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|_| String::from_utf8_lossy(&o.stderr).into_owned().into());
    (o.status.code(), v)
}

#[test]
fn fit_of_precharge_and_volume_says_they_are_not_identifiable_with_exit_3() {
    // The default P0 = 8 MPa: the recorded accumulator pressure stays above 10.8 MPa, where
    // the gas law (eq. 1) sees V0 P0^(1/K) only.
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path(), 2);
    let out = dir.path().join("f.toml");
    let (code, v) = fit_json(&[rec.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(code, Some(3), "{v}");
    assert!(!out.exists(), "no parameter file with an arbitrary P0");
    assert_eq!(v["verdict"], "not_identifiable");
    assert!(v["out"].is_null());
    let n = &v["not_identifiable"];
    assert_eq!(n["parameters"], serde_json::json!(["V0", "P0"]));
    assert!(n["correlation"].as_f64().expect("number") < -0.99, "{n}");
    let c = &n["combination"];
    assert_eq!(c["expression"], "V0 * P0^(1/K)");
    // 0.010 m^3 * (8e6 Pa)^(1/1.41) = 780.03 (python3), P0 held at the file's 8 MPa.
    let value = c["value"].as_f64().expect("number");
    assert!((value / 780.03 - 1.0).abs() < 0.01, "{c}");
    assert!(c["standard_error"].as_f64().expect("se") > 0.0, "{c}");
    assert!(
        n["separate_with"]
            .as_str()
            .expect("text")
            .contains("empties the accumulator below its precharge"),
        "{n}"
    );
    // The text report says the same.
    let o = hydrobench()
        .arg("fit")
        .arg(&rec)
        .args(["--free", "p0,v0", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(3));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("not identifiable: V0 and P0") && text.contains("V0 * P0^(1/K) = 7.8"),
        "{text}"
    );
    assert!(!out.exists());
}

#[test]
fn fit_estimates_precharge_and_volume_from_a_run_that_empties_the_accumulator() {
    // P0 = 11.3 MPa: every lift draws the accumulator down to its precharge (hydrobench
    // simulate of bench-series.toml with this P0: P_A 11.31-11.34 MPa at the lifts' ends).
    let dir = tempfile::tempdir().expect("temp dir");
    let mut truth = Params::lv184a10().expect("default");
    truth.set("P0", 11.3e6).expect("inside the bounds");
    let rec = record_params(dir.path(), &truth, 3, "empties.mcap");
    let mut start = truth.clone();
    start.set("P0", 11.0e6).expect("inside the bounds");
    start.set("V0", 0.011).expect("inside the bounds");
    let params = dir.path().join("start.toml");
    std::fs::write(&params, start.to_toml_string("start")).expect("writes");
    let out = dir.path().join("f.toml");
    let (code, v) = fit_json(&[
        rec.as_os_str(),
        "--params".as_ref(),
        params.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["verdict"], "fitted");
    // Both estimated, with their standard errors: P0 to 0.1 % and V0 to 1 % of the truth
    // (the intervals of a model fitted to its own trace are tighter than the transducer
    // path's quantisation bias: P0 came out 11.3011 +- 0.0004 MPa).
    for (p, (truth, tol)) in v["fit"]["parameters"]
        .as_array()
        .expect("list")
        .iter()
        .zip([(11.3e6, 1e-3), (0.010, 1e-2)])
    {
        let estimate = p["estimate"].as_f64().expect("number");
        assert!((estimate / truth - 1.0).abs() < tol, "{p}");
        assert!(p["standard_error"].as_f64().is_some(), "{p}");
    }
    let fitted =
        Params::from_toml_str(&std::fs::read_to_string(&out).expect("written")).expect("valid");
    let (written, printed) = (
        fitted.get("P0").expect("P0"),
        v["fit"]["parameters"][0]["estimate"].as_f64().expect("P0"),
    );
    assert!(
        (written / printed - 1.0).abs() < 1e-12,
        "{written} vs {printed}"
    );
}
