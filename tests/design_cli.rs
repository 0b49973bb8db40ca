//! End-to-end: `hydrobench design` on the stand twin (the plant richer than the paper's
//! model: friction, spool, air, temperature). The twin records the bench series, `fit`
//! fits the model's lumped constants (c_visc, E_red), `design` chooses V0, P0 and d_ak for
//! the least peak with an energy share of at least 0.25, and the twin runs again with the
//! chosen design: its measured peak falls and lies in the reported interval, and its
//! measured share keeps the constraint. Independent of the design code: the twin's own
//! physics and the analysis's cycle measures. The report's Design section is opened in
//! headless Chromium (tests/design_browser_check.py, Selenium), in English and Russian.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use hydrobench_analyse::cycles::{CycleOptions, EnergyParams, cycles, segment};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_stand::twin::{self, Condition, TwinParams};
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
use serde_json::Value;

fn hydrobench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
}

/// Cycles of the bench series the tests run.
const CYCLES: usize = 6;
/// The operator's variation (the same on every run, so the twin's runs differ only by
/// the design).
const SEED: u64 = 11;

fn bench() -> Scenario {
    let mut b = Scenario::bench_series().expect("bench scenario");
    b.cycles = CYCLES;
    b.loads_kg.truncate(CYCLES);
    b
}

/// The healthy twin with `params` (with the accumulator): its mean cycle peak and mean
/// energy share as the analysis measures them from the twin's own trace, and the run
/// recorded through the virtual stand as `name` when given.
fn twin_run(params: &Params, dir: &Path, name: Option<&str>) -> (f64, f64, Option<PathBuf>) {
    let tw = TwinParams::lv184a10_stand().expect("twin");
    let run = twin::run(params, &tw, &Condition::Healthy, &bench(), true, SEED).expect("twin");
    let opts = CycleOptions::default();
    let segs = segment(&run.trace, &opts).expect("segments");
    let cs = cycles(&run.trace, &segs, &opts, &EnergyParams::from_params(params)).expect("cycles");
    assert_eq!(cs.len(), CYCLES);
    let n = cs.len() as f64;
    let peak = cs.iter().map(|c| c.peak_piston_mpa).sum::<f64>() / n;
    let share = cs
        .iter()
        .map(|c| c.accumulator_share.expect("accumulator column"))
        .sum::<f64>()
        / n;
    let path = name.map(|name| {
        let options = VirtualStandOptions {
            seed: SEED,
            ..VirtualStandOptions::default()
        };
        let meta = virtual_stand::run_metadata(&bench(), true, &options);
        let path = dir.join(name);
        virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
        path
    });
    (peak, share, path)
}

fn succeeded(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Records the twin and fits the lumped constants: (recording, fitted file).
fn recorded_and_fitted(dir: &Path) -> (PathBuf, PathBuf) {
    let base = Params::lv184a10().expect("parameters");
    let (_, _, rec) = twin_run(&base, dir, Some("twin.mcap"));
    let rec = rec.expect("recorded");
    let fitted = dir.join("fitted.toml");
    let o = hydrobench()
        .arg("fit")
        .arg(&rec)
        .args(["--free", "c_visc,E_red", "--out"])
        .arg(&fitted)
        .output()
        .expect("runs");
    succeeded(&o);
    (rec, fitted)
}

fn design(rec: &Path, fitted: &Path, out: &Path, extra: &[&str]) -> (Output, Value) {
    let o = hydrobench()
        .arg("design")
        .arg(rec)
        .arg("--params")
        .arg(fitted)
        .args(["--free", "V0,P0,d_ak", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("runs");
    let v = std::fs::read(out.join("design.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    (o, v)
}

#[test]
fn a_design_for_the_least_peak_lowers_the_twins_peak_inside_its_interval() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, fitted) = recorded_and_fitted(dir.path());
    let out = dir.path().join("design");
    let (o, v) = design(
        &rec,
        &fitted,
        &out,
        &[
            "--objective",
            "peak",
            "--constraint",
            "energy_share>=0.25",
            "--samples",
            "64",
        ],
    );
    succeeded(&o);
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    assert_eq!(v["feasible"], true, "{v}");
    // design.toml is a complete parameter file with the chosen values.
    let chosen = Params::load(&out.join("design.toml")).expect("design.toml loads");
    for key in ["V0", "P0", "d_ak"] {
        let x = v["chosen"][key].as_f64().expect("chosen value");
        assert_eq!(chosen.get(key), Some(x), "{key}");
    }
    let base = Params::lv184a10().expect("parameters");
    let (peak_base, _, _) = twin_run(&base, dir.path(), None);
    let (peak, share, _) = twin_run(&chosen, dir.path(), None);
    let p = &v["prediction"]["peak_mpa"];
    let (lo, hi) = (
        p["lower_95"].as_f64().expect("lower"),
        p["upper_95"].as_f64().expect("upper"),
    );
    eprintln!(
        "twin: baseline {peak_base:.3} MPa, design {peak:.3} MPa (interval [{lo:.3}, {hi:.3}]), share {share:.3}"
    );
    assert!(peak < peak_base, "{peak} vs {peak_base}");
    assert!(lo <= peak && peak <= hi, "{peak} outside [{lo}, {hi}]");
    assert!(share >= 0.25, "twin's share {share}");
    // The constraint is named, with its status.
    let c = v["constraints"]
        .as_array()
        .expect("constraints")
        .iter()
        .find(|c| c["name"] == "energy_share>=0.25")
        .expect("the given constraint");
    assert_eq!(c["satisfied"], true, "{c}");
}

#[test]
fn the_pareto_front_has_ten_points_and_dominates_the_baseline() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, fitted) = recorded_and_fitted(dir.path());
    let out = dir.path().join("pareto");
    let (o, v) = design(
        &rec,
        &fitted,
        &out,
        &["--objective", "pareto", "--samples", "16"],
    );
    succeeded(&o);
    let front: Vec<(f64, f64)> = v["pareto"]
        .as_array()
        .expect("front")
        .iter()
        .map(|p| {
            (
                p["peak_mpa"].as_f64().expect("peak"),
                p["energy_share"].as_f64().expect("share"),
            )
        })
        .collect();
    assert!(front.len() >= 10, "{} points: {front:?}", front.len());
    // Non-dominated among themselves: by rising peak, the share rises strictly.
    for w in front.windows(2) {
        assert!(w[0].0 < w[1].0 && w[0].1 < w[1].1, "{w:?}");
    }
    let b = &v["baseline"]["figures"];
    let base = (
        b["peak_mpa"].as_f64().expect("peak"),
        b["energy_share"].as_f64().expect("share"),
    );
    assert!(
        front.iter().any(|p| p.0 <= base.0 && p.1 >= base.1),
        "baseline {base:?} neither dominated by nor on {front:?}"
    );
    let png = std::fs::read(out.join("pareto.png")).expect("pareto.png");
    assert_eq!(&png[1..4], b"PNG");
    // The report's Design section, in both languages.
    for (lang, heading, kept) in [
        ("en", "Design", "kept"),
        ("ru", "Выбор параметров", "выполнено"),
    ] {
        let report = dir.path().join(format!("report-{lang}"));
        let o = hydrobench()
            .arg("report")
            .arg(&rec)
            .arg("--params")
            .arg(&fitted)
            .arg("--design")
            .arg(&out)
            .args(["--lang", lang, "--out"])
            .arg(&report)
            .output()
            .expect("runs");
        succeeded(&o);
        let html = std::fs::read_to_string(report.join("index.html")).expect("index.html");
        assert!(
            html.contains(&format!("<h2 id=\"design\">{heading}</h2>")),
            "{lang}"
        );
        assert!(
            html.contains("id=\"design-constraints\"") && html.contains(kept),
            "{lang}"
        );
        assert!(html.contains("<figure id=\"design-pareto\"><img src=\"data:image/png;base64,"));
        // Rendered in Chromium: 3 free parameters, the 4 default constraints.
        let check = Command::new(python())
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/design_browser_check.py"))
            .arg(report.join("index.html"))
            .args([heading, "3", "4"])
            .output()
            .expect("browser check runs");
        assert!(
            check.status.success(),
            "browser check ({lang}) failed:\n{}\n{}",
            String::from_utf8_lossy(&check.stdout),
            String::from_utf8_lossy(&check.stderr)
        );
    }
}

/// The tests' Python (HYDROBENCH_PYTHON, else the repository's .venv).
fn python() -> PathBuf {
    std::env::var_os("HYDROBENCH_PYTHON").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
        PathBuf::from,
    )
}

/// `design` with `extra` arguments on a fresh twin recording: the exit code and stderr.
fn design_fails(
    dir: &Path,
    rec: &Path,
    params: &Path,
    free: &str,
    extra: &[&str],
) -> (Option<i32>, String) {
    let o = hydrobench()
        .arg("design")
        .arg(rec)
        .arg("--params")
        .arg(params)
        .args(["--free", free, "--samples", "8", "--out"])
        .arg(dir.join("bad"))
        .args(extra)
        .output()
        .expect("runs");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_design_input_says_what_is_wrong_with_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, fitted) = recorded_and_fitted(dir.path());
    let d = dir.path();
    let (code, err) = design_fails(d, &rec, &fitted, "V0,E_red", &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("\"E_red\" is not a design parameter"), "{err}");
    let (code, err) = design_fails(d, &rec, &fitted, "V0", &["--constraint", "volume<=3"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("unknown key \"volume\""), "{err}");
    // P0 >= 2 MPa (its lower bound) against 0.1 x the lowest working pressure.
    let (code, err) = design_fails(
        d,
        &rec,
        &fitted,
        "P0",
        &["--constraint", "precharge_ratio<=0.1"],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("no design can keep precharge_ratio<=0.1"),
        "{err}"
    );
    let (code, err) = design_fails(d, &rec, &fitted, "d_ak", &["--sizes", "4,6"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("V0 is not free"), "{err}");
    // A recording without the accumulator.
    let base = Params::lv184a10().expect("parameters");
    let tw = TwinParams::lv184a10_stand().expect("twin");
    let run = twin::run(&base, &tw, &Condition::Healthy, &bench(), false, SEED).expect("twin");
    let options = VirtualStandOptions::default();
    let meta = virtual_stand::run_metadata(&bench(), false, &options);
    let without = d.join("without.mcap");
    virtual_stand::record_run(&run.trace, &options, meta, &without, None).expect("records");
    let (code, err) = design_fails(d, &without, &fitted, "V0", &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("recorded without the accumulator"), "{err}");
}

#[test]
fn an_infeasible_design_exits_1_with_the_closest_and_outputs_are_not_overwritten() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, fitted) = recorded_and_fitted(dir.path());
    let out = dir.path().join("d");
    let (o, v) = design(
        &rec,
        &fitted,
        &out,
        &["--constraint", "energy_share>=0.9", "--samples", "8"],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(v["feasible"], false);
    let broken: Vec<&Value> = v["constraints"]
        .as_array()
        .expect("constraints")
        .iter()
        .filter(|c| c["satisfied"] == false)
        .collect();
    assert_eq!(broken.len(), 1, "{broken:?}");
    assert_eq!(broken[0]["name"], "energy_share>=0.9");
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("no design keeps every constraint; the closest breaks energy_share>=0.9"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        Params::load(&out.join("design.toml")).is_ok(),
        "the closest design is written"
    );
    // Again without --force: refused, the files as they were.
    let before = std::fs::read(out.join("design.json")).expect("written");
    let (o, _) = design(&rec, &fitted, &out, &["--samples", "8"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("design.toml exists: refusing to overwrite it (--force overwrites it)")
    );
    assert_eq!(
        std::fs::read(out.join("design.json")).expect("kept"),
        before
    );
    // Catalogue sizes: V0 is one of them (in m^3 in design.json and design.toml).
    let (o, v) = design(
        &rec,
        &fitted,
        &dir.path().join("sizes"),
        &["--sizes", "6,10", "--samples", "8"],
    );
    succeeded(&o);
    let v0 = v["chosen"]["V0"].as_f64().expect("V0");
    assert!(
        v0 == 0.006 || v0 == 0.01,
        "V0 = {v0} is not a catalogue size"
    );
    // The built-in parameters were never fitted: a warning, the design still runs.
    let o = hydrobench()
        .arg("design")
        .arg(&rec)
        .args(["--free", "d_ak", "--samples", "8", "--out"])
        .arg(dir.path().join("unfitted"))
        .output()
        .expect("runs");
    succeeded(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("never fitted"));
}
