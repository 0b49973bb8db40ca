//! End-to-end: `hydrobench simulate` and `hydrobench sweep` write their tables and summary.

use std::process::Command;

fn hydrobench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
}

fn scenario(name: &str) -> String {
    format!("{}/data/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn simulate_runs_both_configurations_and_prints_the_headline_json() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("lift.csv");
    let o = hydrobench()
        .args([
            "simulate",
            "--scenario",
            &scenario("paper-lift"),
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let ratio = v["peak_ratio"].as_f64().expect("peak_ratio");
    assert!((1.5..=1.6).contains(&ratio), "paper's 1.5-1.6x: {ratio}");
    assert!(v["peak_pressure_mpa"]["with"].as_f64().is_some());
    assert!(v["with"]["solver"]["steps"].as_u64().expect("steps") > 0);
    for name in ["lift-with.csv", "lift-without.csv"] {
        let text = std::fs::read_to_string(dir.path().join(name)).expect("trace written");
        let header = text.lines().next().expect("header");
        assert!(
            header.starts_with("t_s,phi_rad,p_piston_mpa,p_rod_mpa,p_accumulator_mpa"),
            "{header}"
        );
        // 10 s at 2 ms: 5001 rows + header.
        assert_eq!(text.lines().count(), 5002, "{name}");
    }
    // --json alone: the same figures, no trace written (the ratio is deterministic).
    let o = hydrobench()
        .current_dir(dir.path())
        .args(["simulate", "--scenario", &scenario("paper-lift"), "--json"])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let alone: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(alone["peak_ratio"], v["peak_ratio"]);
    assert_eq!(alone["with"]["out"], serde_json::Value::Null);
    let files = std::fs::read_dir(dir.path()).expect("lists").count();
    assert_eq!(files, 2, "only the two traces of the first run");
    // Neither --out nor --json: refused by the argument parser.
    let o = hydrobench()
        .args(["simulate", "--scenario", &scenario("paper-lift")])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
}

#[test]
fn simulate_reports_a_diverging_paper_step() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = hydrobench()
        .args([
            "simulate",
            "--scenario",
            &scenario("paper-lift"),
            "--accumulator",
            "on",
        ])
        .args(["--solver", "paper", "--step", "0.02", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("diverged"), "{err}");
}

#[test]
fn sweep_writes_one_row_per_design_point() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("sweep.csv");
    let o = hydrobench()
        .args([
            "sweep",
            "--scenario",
            &scenario("paper-lift"),
            "--v0-l",
            "6,10",
            "--p0-mpa",
            "7,8",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("table");
    assert_eq!(
        text.lines().next(),
        Some(
            "v0_l,p0_mpa,d_ak_mm,peak_pressure_mpa,stored_kj,returned_kj,energy_share,lift_time_s"
        )
    );
    assert_eq!(text.lines().count(), 5);
}

#[test]
fn simulate_names_the_bad_parameter() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = std::fs::read_to_string(format!(
        "{}/data/params/lv184a10.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("default parameters")
    .replace("V0 = { value = 0.010,", "V0 = { value = -0.010,");
    let params = dir.path().join("bad.toml");
    std::fs::write(&params, text).expect("write");
    let o = hydrobench()
        .args([
            "simulate",
            "--scenario",
            &scenario("paper-lift"),
            "--params",
        ])
        .arg(&params)
        .arg("--out")
        .arg(dir.path().join("x.csv"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("\"V0\" = -0.01: must be positive"), "{err}");
}
