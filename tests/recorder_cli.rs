//! The recorder's analysis at the stand, end to end with the binaries (`hydrobench-sim`, the
//! virtual stand that drives the recorder's sink, and `hydrobench`):
//!
//! - `live_cycles`: the `/cycles` messages written while recording equal `hydrobench analyse
//!   --json` of the finished file (read by the official Python `mcap` reader), to 1e-9;
//! - `report_on_stop`: `--report-on-stop DIR [--baseline B]` after the file is closed, and
//!   what fails there without costing the recording.
//!
//! `hydrobench-sim` is looked for beside `hydrobench` (`cargo test --workspace` builds both;
//! `cargo build --release -p hydrobench-stand` builds it alone).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

mod common;

/// The virtual stand's binary, beside the `hydrobench` under test.
fn sim_binary() -> PathBuf {
    let p = Path::new(env!("CARGO_BIN_EXE_hydrobench")).with_file_name("hydrobench-sim");
    assert!(
        p.is_file(),
        "{} is not built: run the tests with --workspace, or `cargo build --release -p hydrobench-stand` first",
        p.display()
    );
    p
}

/// `hydrobench-sim ARGS` in `dir`.
fn sim(dir: &Path, args: &[&str]) -> Output {
    let o = Command::new(sim_binary())
        .current_dir(dir)
        .args(args)
        .output()
        .expect("hydrobench-sim runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    o
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `hydrobench analyse --json FILE`.
fn analyse(file: &Path) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(["analyse", "--json"])
        .arg(file)
        .output()
        .expect("hydrobench runs");
    serde_json::from_slice(common::succeeded(&o)).expect("analyse --json is JSON")
}

/// The `/cycles` channel (its schema) and messages (log time, JSON) of a recording.
const FILE_CYCLES: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    ch = [c for c in s.channels.values() if c.topic == "/cycles"]
    schema = s.schemas[ch[0].schema_id] if ch else None
    out = {"channels": len(ch), "encoding": ch[0].message_encoding if ch else None,
           "schema_encoding": schema.encoding if schema else None,
           "schema": json.loads(schema.data) if schema else None,
           "start_ns": dict(next(m for m in r.iter_metadata() if m.name == "run").metadata).get("start_ns"),
           "messages": [{"log_time": m.log_time, "cycle": json.loads(m.data)}
                        for _, _, m in r.iter_messages(topics=["/cycles"])]}
print(json.dumps(out))
"#;

fn file_cycles(file: &Path) -> Value {
    let python = std::env::var_os("HYDROBENCH_PYTHON").unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(".venv/bin/python")
            .into()
    });
    let o = Command::new(python)
        .arg("-c")
        .arg(FILE_CYCLES)
        .arg(file)
        .output()
        .expect("python with the mcap reader (HYDROBENCH_PYTHON)");
    serde_json::from_slice(common::succeeded(&o)).expect("JSON")
}

/// Asserts `live` equals `want` field by field: numbers to 1e-9, the rest exactly.
fn assert_same(what: &str, live: &Value, want: &Value) {
    let want = want.as_object().expect("an object");
    for (k, w) in want {
        let l = &live[k];
        match (w.as_f64(), l.as_f64()) {
            (Some(w), Some(l)) => {
                assert!((w - l).abs() <= 1e-9, "{what} {k}: live {l}, analyse {w}")
            }
            _ => assert_eq!(l, w, "{what} {k}"),
        }
    }
}

mod live_cycles {
    use super::*;

    /// The cycles of `file` live (its `/cycles`) against `analyse --json` of the file; the
    /// count of cycles.
    fn check(file: &Path) -> usize {
        let a = analyse(file);
        let want = a["runs"][0]["cycles"].as_array().expect("cycles").clone();
        let f = file_cycles(file);
        assert_eq!(f["channels"], 1, "one /cycles channel");
        assert_eq!(f["encoding"], "json");
        assert_eq!(f["schema_encoding"], "jsonschema");
        let props = f["schema"]["properties"]
            .as_object()
            .expect("schema properties");
        let live = f["messages"].as_array().expect("messages");
        let name = file.display();
        assert_eq!(live.len(), want.len(), "{name}: cycles live vs analyse");
        let start_ns: u64 = f["start_ns"]
            .as_str()
            .expect("start_ns")
            .parse()
            .expect("ns");
        let (mut worn, mut relief, mut peaks) = (0, 0, Vec::new());
        for (k, (m, w)) in live.iter().zip(&want).enumerate() {
            let c = &m["cycle"];
            assert_same(&format!("{name} cycle {}", k + 1), c, w);
            for key in c.as_object().expect("object").keys() {
                assert!(props.contains_key(key), "{key} is not in the schema");
            }
            // the alarms are the analysis's seal-wear flag and the report's relief rule
            // (the built-in parameters' p_relief, 20 MPa)
            let peak = w["peak_piston_mpa"].as_f64().expect("peak");
            peaks.push(peak);
            let seal = w["seal_wear"] == true;
            worn += usize::from(seal);
            relief += usize::from(peak >= 20.0);
            let mut alarms = Vec::new();
            if seal {
                alarms.push("seal_wear");
            }
            if peak >= 20.0 {
                alarms.push("relief_valve");
            }
            assert_eq!(
                c["alarms"],
                serde_json::json!(alarms),
                "{name} cycle {}",
                k + 1
            );
            assert_eq!(c["seal_wear_cycles"], worn);
            assert_eq!(c["relief_valve_cycles"], relief);
            assert_eq!(c["relief_mpa"], 20.0);
            assert_eq!(c["seal_wear_decrement"], 0.533);
            // Table 1 of the peaks so far: the count and the mean by hand
            assert_eq!(c["table1"]["count"], k + 1);
            let mean = peaks.iter().sum::<f64>() / peaks.len() as f64;
            let m_live = c["table1"]["mean"].as_f64().expect("mean");
            assert!((m_live - mean).abs() < 1e-9, "{m_live} vs {mean}");
            // written once it had ended: 3.1 s after the lift with the defaults (the last
            // ones when the recording ended)
            let t_end = w["t_lift_end_s"].as_f64().expect("t_lift_end_s");
            let log_s = (m["log_time"].as_u64().expect("log time") - start_ns) as f64 / 1e9;
            if k + 1 < live.len() {
                assert!(
                    (t_end + 3.1..t_end + 3.3).contains(&log_s),
                    "{name} cycle {}: written at {log_s} s, its lift ended at {t_end} s",
                    k + 1
                );
            } else {
                assert!(log_s >= t_end, "{name}: the last cycle at {log_s} s");
            }
        }
        // the last message's Table 1 is the file's, the series of every cycle
        let last = &live.last().expect("a cycle")["cycle"]["table1"];
        assert_same(&format!("{name} Table 1"), last, &a["series"][0]["table1"]);
        want.len()
    }

    #[test]
    fn live_cycles_equal_analyse_of_the_finished_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        // the stand without its valve role: the phases follow the boom rate
        let stand = include_str!("../data/stand.toml");
        let (a, b) = (
            stand.find("[roles.valve]").expect("valve role"),
            stand.find("[roles.t_oil]").expect("t_oil role"),
        );
        std::fs::write(
            d.join("no-valve.toml"),
            format!("{}{}", &stand[..a], &stand[b..]),
        )
        .expect("stand file");
        let runs: [(&str, &[&str]); 5] = [
            ("with.mcap", &["--cycles", "4", "--seed", "3"]),
            (
                "worn.mcap",
                &[
                    "--cycles",
                    "4",
                    "--seed",
                    "1",
                    "--accumulator",
                    "off",
                    "--condition",
                    "worn-seals",
                ],
            ),
            (
                "rate.mcap",
                &["--cycles", "4", "--seed", "5", "--stand", "no-valve.toml"],
            ),
            (
                "tared.mcap",
                &[
                    "--cycles",
                    "3",
                    "--seed",
                    "5",
                    "--pre-run-ms",
                    "2500",
                    "--sensor-offset",
                    "p_piston=0.15",
                    "--tare",
                    "p_piston",
                ],
            ),
            (
                "faults.mcap",
                &[
                    "--cycles",
                    "3",
                    "--seed",
                    "2",
                    "--fault",
                    "p_piston:10..12:error",
                    "--fault",
                    "phi:30..31:na",
                ],
            ),
        ];
        for (name, args) in runs {
            let o = sim(d, &[args, &["--out", name]].concat());
            assert!(o.status.success(), "{name}: {}", stderr(&o));
            let n = check(&d.join(name));
            assert!(n >= 3, "{name}: {n} cycles");
            // each cycle said on stderr as it was written
            assert_eq!(
                stderr(&o)
                    .lines()
                    .filter(|l| l.starts_with("cycle "))
                    .count(),
                n
            );
        }
        // worn seals without the accumulator ring below the limit: alarms (and the peaks
        // reach the relief valve's 20 MPa)
        let worn = file_cycles(&d.join("worn.mcap"));
        let last = &worn["messages"]
            .as_array()
            .expect("messages")
            .last()
            .expect("a cycle")["cycle"];
        assert!(
            last["seal_wear_cycles"].as_u64().expect("count") >= 2,
            "{last}"
        );
    }
}

mod report_on_stop {
    use super::*;

    #[test]
    fn the_report_is_written_after_the_file_is_closed_and_an_old_one_is_kept() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        let o = sim(
            d,
            &[
                "--cycles",
                "3",
                "--out",
                "run.mcap",
                "--report-on-stop",
                "rep",
            ],
        );
        let err = stderr(&o);
        assert!(o.status.success(), "{err}");
        let wrote = err.find("wrote run.mcap").expect("the recording's line");
        let report = err
            .find("report: rep/index.html")
            .expect("the report's line");
        assert!(wrote < report, "the report comes after the file: {err}");
        let summary: Value = serde_json::from_str(
            &std::fs::read_to_string(d.join("rep/summary.json")).expect("summary.json"),
        )
        .expect("JSON");
        let a = analyse(&d.join("run.mcap"));
        assert_eq!(
            summary["cycles"].as_array().map(Vec::len),
            a["runs"][0]["cycles"].as_array().map(Vec::len)
        );
        let index = std::fs::read(d.join("rep/index.html")).expect("index.html");
        // a second run into the same folder is refused before it records, the report kept
        let o = sim(
            d,
            &[
                "--cycles",
                "1",
                "--out",
                "two.mcap",
                "--report-on-stop",
                "rep",
            ],
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("--report-on-stop rep: rep/index.html exists (a report is there): refusing to overwrite it (--force overwrites it)"),
            "{}",
            stderr(&o)
        );
        assert!(!d.join("two.mcap").exists(), "nothing recorded");
        assert_eq!(
            std::fs::read(d.join("rep/index.html")).expect("index"),
            index
        );
        // with --force it is written over
        let o = sim(
            d,
            &[
                "--cycles",
                "1",
                "--out",
                "two.mcap",
                "--report-on-stop",
                "rep",
                "--force",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let summary: Value = serde_json::from_str(
            &std::fs::read_to_string(d.join("rep/summary.json")).expect("summary.json"),
        )
        .expect("JSON");
        assert_eq!(summary["cycles"].as_array().map(Vec::len), Some(1));
    }

    #[test]
    fn the_drift_gate_passes_the_baselines_own_run_and_fails_a_gas_leak() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        let o = sim(d, &["--cycles", "6", "--seed", "21", "--out", "base.mcap"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
            .current_dir(d)
            .args(["diagnose", "--save-baseline", "base.toml", "base.mcap"])
            .output()
            .expect("hydrobench runs");
        assert!(d.join("base.toml").is_file(), "{}", stderr(&o));
        // the same run again: nothing moved
        let o = sim(
            d,
            &[
                "--cycles",
                "6",
                "--seed",
                "21",
                "--out",
                "same.mcap",
                "--report-on-stop",
                "same",
                "--baseline",
                "base.toml",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("drift gate (check --baseline base.toml): passed"));
        let v: Value =
            serde_json::from_slice(&std::fs::read(d.join("same/check.json")).expect("check.json"))
                .expect("JSON");
        assert_eq!(v["passed"], true, "{v}");
        // the accumulator's gas leaked: P0 moved, the gate fails (exit 1), the report is there
        let o = sim(
            d,
            &[
                "--cycles",
                "6",
                "--seed",
                "22",
                "--condition",
                "gas-leak=0.35",
                "--out",
                "leak.mcap",
                "--report-on-stop",
                "leak",
                "--baseline",
                "base.toml",
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("the recording and its report are complete; the drift gate failed"),
            "{err}"
        );
        assert!(err.contains("FAIL leak.mcap: baseline: P0"), "{err}");
        assert!(d.join("leak/index.html").is_file());
        let v: Value =
            serde_json::from_slice(&std::fs::read(d.join("leak/check.json")).expect("check.json"))
                .expect("JSON");
        assert_eq!(v["passed"], false, "{v}");
        let failures = v["files"][0]["failures"].to_string();
        assert!(failures.contains("baseline: P0"), "{failures}");
    }

    #[test]
    fn a_failed_report_keeps_the_recording_and_exits_3() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        // no hydrobench beside this copy of the virtual stand, none on PATH
        let lone = d.join("bin");
        std::fs::create_dir(&lone).expect("folder");
        std::fs::copy(sim_binary(), lone.join("hydrobench-sim")).expect("copy");
        let o = Command::new(lone.join("hydrobench-sim"))
            .current_dir(d)
            .env("PATH", d.join("nowhere"))
            .args([
                "--cycles",
                "2",
                "--out",
                "run.mcap",
                "--report-on-stop",
                "rep",
            ])
            .output()
            .expect("runs");
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(err.contains("warning: --report-on-stop rep: the hydrobench binary (the analysis) is neither beside this binary nor on PATH"), "{err}");
        assert!(
            err.contains(
                "error: the recording is complete; the report on stop failed: the hydrobench binary"
            ),
            "{err}"
        );
        // the recording is whole: analysed as any other
        let a = analyse(&d.join("run.mcap"));
        assert_eq!(a["runs"][0]["cycles"].as_array().map(Vec::len), Some(2));
        assert!(a["runs"][0]["damage"].is_null());

        // the report itself fails: p_piston's transducer is broken for the whole run, so no
        // cycle has a peak (the analysis says so, the live watch too)
        let o = sim(
            d,
            &[
                "--cycles",
                "1",
                "--fault",
                "p_piston:0..100:error",
                "--out",
                "broken.mcap",
                "--report-on-stop",
                "broken",
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(err.contains("warning: live cycles stopped (0 published): cycle peak is undefined: no valid p_piston_mpa"), "{err}");
        assert!(
            err.contains("the report on stop failed: ")
                && err.contains(
                    "report exited with exit status: 2: error: analysing: cycle peak is undefined"
                ),
            "{err}"
        );
        let info = Command::new(sim_binary().with_file_name("hydrobench-acquire"))
            .args(["info", "--json"])
            .arg(d.join("broken.mcap"))
            .output()
            .expect("info runs");
        let info: Value = serde_json::from_slice(common::succeeded(&info)).expect("JSON");
        assert!(info["damage"].is_null(), "{info}");
        assert!(
            info["frames"].as_u64().is_some_and(|n| n > 10_000),
            "{info}"
        );
    }

    #[test]
    fn bad_report_folders_and_baselines_are_refused_before_recording() {
        let dir = tempfile::tempdir().expect("temp dir");
        let d = dir.path();
        std::fs::write(d.join("notes.txt"), "x").expect("file");
        let cases: [(&[&str], &str); 4] = [
            (
                &["--report-on-stop", "notes.txt"],
                "--report-on-stop notes.txt: exists and is not a folder",
            ),
            (
                &["--report-on-stop", "notes.txt/rep"],
                "--report-on-stop notes.txt/rep: making the folder: ",
            ),
            (
                &["--report-on-stop", "rep", "--baseline", "missing.toml"],
                "--baseline missing.toml: No such file",
            ),
            (
                &["--report-on-stop", "rep", "--candump", "x.log"],
                "--report-on-stop needs --out",
            ),
        ];
        for (args, needle) in cases {
            let mut all = vec!["--cycles", "1"];
            all.extend_from_slice(args);
            if !args.contains(&"--candump") {
                all.extend(["--out", "run.mcap"]);
            }
            let o = sim(d, &all);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(needle), "{args:?}: {err}");
            assert!(
                !d.join("run.mcap").exists() && !d.join("x.log").exists(),
                "{args:?} recorded"
            );
        }
        // --baseline alone: clap's requirement
        let o = sim(
            d,
            &["--cycles", "1", "--out", "run.mcap", "--baseline", "b.toml"],
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains("--report-on-stop <DIR>"),
            "{}",
            stderr(&o)
        );
        // record checks the folder before it opens a socket (this kernel has no CAN)
        let o = Command::new(sim_binary().with_file_name("hydrobench-acquire"))
            .current_dir(d)
            .args([
                "record",
                "--iface",
                "vcan0",
                "--out",
                "live.mcap",
                "--report-on-stop",
                "notes.txt",
            ])
            .output()
            .expect("runs");
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains("--report-on-stop notes.txt: exists and is not a folder"),
            "{}",
            stderr(&o)
        );
        assert!(!d.join("live.mcap").exists());
    }
}
