//! `hydrobench catalog` on a folder of virtual-stand recordings (two stands, three dates, both
//! series, one unfinished file, one file that is no MCAP), queried with DuckDB from the
//! tests' venv (`read_parquet(..., hive_partitioning = true)`): the run counts, cycle counts
//! and mean peaks are those of `hydrobench analyse --json` on the same files; a second run
//! adds nothing, one new file (recorded through another stand's DBC) adds its rows only, a
//! changed file replaces its rows; the trend report reads the catalog alone. Fails (does not
//! skip) without the venv's duckdb: `bash tests/run` installs it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use hydrobench_acquire::virtual_stand::{self, VirtualStandOptions};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::Trace;
use serde_json::Value;

fn python() -> PathBuf {
    std::env::var_os("HYDROBENCH_PYTHON").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
        PathBuf::from,
    )
}

/// Noon UTC of `date` (YYYY-MM-DD) as Unix ns: `date -u -d "$date 12:00" +%s`, pasted.
fn noon_ns(date: &str) -> u64 {
    let s: u64 = match date {
        "2026-11-02" => 1_793_620_800,
        "2026-11-03" => 1_793_707_200,
        "2026-12-01" => 1_796_126_400,
        "2026-12-02" => 1_796_212_800,
        other => panic!("no pasted time for {other}"),
    };
    s * 1_000_000_000
}

/// The two simulated runs (off, on), two cycles each, simulated once.
fn traces() -> [Trace; 2] {
    let params = Params::lv184a10().expect("default parameters");
    let bench = scenario();
    [false, true].map(|acc| {
        scenario::run(&params, &bench, acc, SolverChoice::default())
            .expect("simulates")
            .trace
    })
}

fn scenario() -> Scenario {
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = 2;
    bench.loads_kg.truncate(2);
    bench
}

/// Records `trace` on `stand` at noon of `date` with noise `seed` into `path`.
fn record(trace: &Trace, accumulator: bool, stand: &str, date: &str, seed: u64, path: &Path) {
    let options = VirtualStandOptions {
        seed,
        ..VirtualStandOptions::default()
    };
    record_with(trace, accumulator, stand, date, &options, path);
}

/// The same through another stand's bus: its DBC sends the boom pressures as message 769
/// (not 257) with the piston signal named `P_Cylinder`, and its stand.toml maps that signal
/// (the recording carries both, as every recording does).
fn record_other_dbc(
    trace: &Trace,
    accumulator: bool,
    stand: &str,
    date: &str,
    seed: u64,
    path: &Path,
) {
    let base = VirtualStandOptions::default();
    assert!(base.dbc.contains("BO_ 257 PressuresBoom") && base.dbc.contains("P_Piston"));
    let options = VirtualStandOptions {
        seed,
        dbc: base
            .dbc
            .replace(" 257 ", " 769 ")
            .replace("P_Piston", "P_Cylinder"),
        stand_toml: base
            .stand_toml
            .replace("\"P_Piston\"", "\"P_Cylinder\"")
            .replace("crane-boom stand 1", "crane-boom stand B"),
        ..base
    };
    record_with(trace, accumulator, stand, date, &options, path);
}

fn record_with(
    trace: &Trace,
    accumulator: bool,
    stand: &str,
    date: &str,
    options: &VirtualStandOptions,
    path: &Path,
) {
    let mut meta = virtual_stand::run_metadata(&scenario(), accumulator, options);
    meta.insert(key::STAND.into(), stand.into());
    meta.insert(key::OPERATOR.into(), "test".into());
    meta.insert(
        key::RECORDING_STARTED_UNIX_NS.into(),
        noon_ns(date).to_string(),
    );
    virtual_stand::record_run(trace, options, meta, path, None).expect("records");
}

fn hydrobench(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(args)
        .output()
        .expect("the hydrobench binary runs");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        err,
    )
}

/// What DuckDB says of LAKE: runs, per-run cycle counts and mean peaks (joined on the hash),
/// runs per stand and date, sample rows.
const QUERY: &str = r#"
import json, sys, duckdb
lake = sys.argv[1]
con = duckdb.connect()
runs = f"read_parquet('{lake}/runs/*/*/*.parquet', hive_partitioning = true)"
cycles = f"read_parquet('{lake}/cycles/*/*/*.parquet', hive_partitioning = true)"
samples = f"read_parquet('{lake}/samples/*/*/*.parquet', hive_partitioning = true)"
def rows(sql):
    cur = con.execute(sql)
    names = [d[0] for d in cur.description]
    return [dict(zip(names, r)) for r in cur.fetchall()]
out = {
    "date_type": rows(f"SELECT typeof(date) AS t FROM {runs} LIMIT 1")[0]["t"],
    "runs": rows(f"""SELECT file_name, status, stand, CAST(date AS VARCHAR) AS date,
        accumulator, cycles, peak_mean_mpa, error, damage FROM {runs} ORDER BY file_name"""),
    "cycles": rows(f"""SELECT r.file_name, count(*) AS n, avg(c.peak_piston_mpa) AS mean_peak
        FROM {cycles} c JOIN {runs} r USING (sha256) GROUP BY r.file_name ORDER BY 1"""),
    "per_stand": rows(f"SELECT stand, count(*) AS n FROM {runs} GROUP BY stand ORDER BY stand"),
    "per_status": rows(f"SELECT status, count(*) AS n FROM {runs} GROUP BY status ORDER BY status"),
    "per_series": rows(f"""SELECT accumulator, count(DISTINCT sha256) AS runs, count(*) AS cycles,
        avg(peak_piston_mpa) AS mean_peak FROM {cycles} GROUP BY accumulator ORDER BY 1"""),
    "samples": rows(f"SELECT count(*) AS n, count(DISTINCT sha256) AS runs FROM {samples}")[0],
}
print(json.dumps(out))
"#;

fn duckdb(lake: &Path) -> Value {
    let o = Command::new(python())
        .args(["-c", QUERY])
        .arg(lake)
        .output()
        .expect("the tests' python runs (bash tests/run creates .venv)");
    assert!(
        o.status.success(),
        "duckdb query failed (is duckdb in the venv? bash tests/run installs it): {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("JSON from the query")
}

/// Per file name: (cycles, mean peak) from `hydrobench analyse --json`.
fn analysed(json: &str) -> BTreeMap<String, (usize, f64)> {
    let a: Value = serde_json::from_str(json).expect("analyse JSON");
    a["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| {
            let name = Path::new(r["name"].as_str().expect("name"))
                .file_name()
                .expect("file name")
                .to_string_lossy()
                .into_owned();
            let peaks: Vec<f64> = r["cycles"]
                .as_array()
                .expect("cycles")
                .iter()
                .map(|c| c["peak_piston_mpa"].as_f64().expect("peak"))
                .collect();
            let mean = peaks.iter().sum::<f64>() / peaks.len() as f64;
            (name, (peaks.len(), mean))
        })
        .collect()
}

fn by_name(rows: &Value) -> BTreeMap<String, Value> {
    rows.as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            (
                r["file_name"].as_str().expect("file_name").to_owned(),
                r.clone(),
            )
        })
        .collect()
}

fn parts(lake: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![lake.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("listing").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "parquet") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn catalog_of_simulated_runs_matches_analyse_and_is_incremental() {
    let dir = tempfile::tempdir().expect("temp dir");
    let runs = dir.path().join("runs");
    std::fs::create_dir_all(&runs).expect("runs dir");
    let [off, on] = traces();
    record(
        &off,
        false,
        "stand-a",
        "2026-11-02",
        1,
        &runs.join("a1-off.mcap"),
    );
    record(
        &on,
        true,
        "stand-a",
        "2026-11-02",
        2,
        &runs.join("a2-on.mcap"),
    );
    record(
        &on,
        true,
        "stand-a",
        "2026-12-01",
        3,
        &runs.join("a3-on.mcap"),
    );
    record(
        &off,
        false,
        "stand-b",
        "2026-11-03",
        4,
        &runs.join("b1-off.mcap"),
    );
    record(
        &on,
        true,
        "stand-b",
        "2026-11-03",
        5,
        &runs.join("b2-on.mcap"),
    );
    // An unfinished recording: the first 60 % of a finished one.
    let whole = dir.path().join("whole.mcap");
    record(&on, true, "stand-b", "2026-11-03", 6, &whole);
    let bytes = std::fs::read(&whole).expect("read");
    std::fs::write(runs.join("b3-cut.mcap"), &bytes[..bytes.len() * 6 / 10]).expect("cut");
    // A file that is no recording.
    std::fs::write(runs.join("photo.mcap"), b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").expect("png");

    let lake = dir.path().join("lake");
    let (runs_s, lake_s) = (runs.to_str().expect("UTF-8"), lake.to_str().expect("UTF-8"));
    let (code, out, err) = hydrobench(&["catalog", runs_s, "--out", lake_s]);
    assert_eq!(code, 1, "the PNG failed: exit 1\n{out}\n{err}");
    assert!(
        out.contains("7 added (1 damaged, 1 failed), 0 replaced, 0 unchanged"),
        "{out}"
    );
    assert!(
        err.contains("photo.mcap") && err.contains("not an MCAP file"),
        "{err}"
    );
    assert!(err.contains("b3-cut.mcap: damaged recording"), "{err}");

    let (code, json, err) = hydrobench(&["analyse", runs_s, "--by", "accumulator", "--json"]);
    assert_eq!(code, 1, "{err}");
    let expected = analysed(&json);
    assert_eq!(
        expected.len(),
        6,
        "analyse reads all but the PNG: {expected:?}"
    );
    let a: Value = serde_json::from_str(&json).expect("analyse JSON");

    let q = duckdb(&lake);
    assert_eq!(q["date_type"], "DATE", "the date partition reads as a date");
    let got_runs = by_name(&q["runs"]);
    assert_eq!(got_runs.len(), 7, "{q}");
    let got_cycles = by_name(&q["cycles"]);
    for (name, (n, mean)) in &expected {
        let r = &got_runs[name];
        let c = &got_cycles[name];
        assert_eq!(c["n"].as_u64(), Some(*n as u64), "{name}: cycles");
        assert_eq!(r["cycles"].as_u64(), Some(*n as u64), "{name}: runs.cycles");
        for v in [&c["mean_peak"], &r["peak_mean_mpa"]] {
            let v = v.as_f64().expect("mean peak");
            assert!((v - mean).abs() <= 1e-12 * mean, "{name}: {v} vs {mean}");
        }
    }
    assert_eq!(got_runs["a3-on.mcap"]["date"], "2026-12-01");
    assert_eq!(got_runs["b1-off.mcap"]["stand"], "stand-b");
    assert_eq!(got_runs["a1-off.mcap"]["accumulator"], "off");
    assert_eq!(got_runs["b3-cut.mcap"]["status"], "damaged");
    assert!(got_runs["b3-cut.mcap"]["damage"].is_string());
    let png = &got_runs["photo.mcap"];
    assert_eq!(png["status"], "failed");
    assert_eq!(png["stand"], "unknown");
    assert!(png["cycles"].is_null());
    assert!(
        png["error"]
            .as_str()
            .is_some_and(|e| e.contains("not an MCAP file")),
        "{png}"
    );
    let stands: Vec<(String, u64)> = q["per_stand"]
        .as_array()
        .expect("per stand")
        .iter()
        .map(|r| {
            (
                r["stand"].as_str().expect("stand").to_owned(),
                r["n"].as_u64().expect("n"),
            )
        })
        .collect();
    assert_eq!(
        stands,
        [
            ("stand-a".into(), 3),
            ("stand-b".into(), 3),
            ("unknown".into(), 1)
        ]
    );
    assert_eq!(q["samples"]["runs"].as_u64(), Some(6));
    // The run counts by status: analyse's runs are the ok and damaged rows, its failed the
    // failed ones.
    let statuses: BTreeMap<String, u64> = q["per_status"]
        .as_array()
        .expect("per status")
        .iter()
        .map(|r| {
            (
                r["status"].as_str().expect("status").to_owned(),
                r["n"].as_u64().expect("n"),
            )
        })
        .collect();
    let failed = a["failed"].as_array().expect("failed").len() as u64;
    assert_eq!(
        statuses,
        BTreeMap::from([
            ("damaged".to_owned(), 1),
            ("failed".to_owned(), failed),
            ("ok".to_owned(), expected.len() as u64 - 1)
        ])
    );
    // Per series: runs, cycles and the mean peak (Table 1's mean) of analyse --by accumulator.
    let series: Vec<(String, u64, u64, f64)> = a["series"]
        .as_array()
        .expect("series")
        .iter()
        .map(|s| {
            (
                s["name"].as_str().expect("name").to_owned(),
                s["runs"].as_u64().expect("runs"),
                s["cycles"].as_u64().expect("cycles"),
                s["table1"]["mean"].as_f64().expect("mean"),
            )
        })
        .collect();
    let sql: Vec<(String, u64, u64, f64)> = q["per_series"]
        .as_array()
        .expect("per series")
        .iter()
        .map(|s| {
            (
                format!("accumulator={}", s["accumulator"].as_str().expect("on/off")),
                s["runs"].as_u64().expect("runs"),
                s["cycles"].as_u64().expect("cycles"),
                s["mean_peak"].as_f64().expect("mean"),
            )
        })
        .collect();
    assert_eq!(series.len(), 2, "{series:?}");
    assert_eq!(sql.len(), series.len(), "{sql:?} vs {series:?}");
    for (s, q) in series.iter().zip(&sql) {
        assert_eq!(
            (&s.0, s.1, s.2),
            (&q.0, q.1, q.2),
            "runs and cycles per series"
        );
        assert!(
            (s.3 - q.3).abs() <= 1e-12 * s.3,
            "{}: {} vs {}",
            s.0,
            q.3,
            s.3
        );
    }

    // Again: nothing new, nothing written, exit 0 (the PNG is in as a failed row already).
    let before: Vec<(PathBuf, std::time::SystemTime)> = parts(&lake)
        .into_iter()
        .map(|p| {
            let t = std::fs::metadata(&p)
                .and_then(|m| m.modified())
                .expect("mtime");
            (p, t)
        })
        .collect();
    let (code, out, err) = hydrobench(&["catalog", runs_s, "--out", lake_s]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("0 added (0 damaged, 0 failed), 0 replaced, 7 unchanged"),
        "{out}"
    );
    let after: Vec<(PathBuf, std::time::SystemTime)> = parts(&lake)
        .into_iter()
        .map(|p| {
            let t = std::fs::metadata(&p)
                .and_then(|m| m.modified())
                .expect("mtime");
            (p, t)
        })
        .collect();
    assert_eq!(before, after, "a second run rewrites nothing");

    // One more file, recorded through another stand's DBC: its rows only, decoded with the
    // DBC it carries (the cycles and mean peak of analyse on that file).
    let a4 = runs.join("a4-off.mcap");
    record_other_dbc(&off, false, "stand-a", "2026-12-02", 7, &a4);
    let (code, out, err) = hydrobench(&["catalog", runs_s, "--out", lake_s]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("1 added (0 damaged, 0 failed), 0 replaced, 7 unchanged"),
        "{out}"
    );
    let (code, json, err) = hydrobench(&["analyse", a4.to_str().expect("UTF-8"), "--json"]);
    assert_eq!(code, 0, "{err}");
    let (a4_n, a4_mean) = analysed(&json)["a4-off.mcap"];
    let q2 = duckdb(&lake);
    let runs2 = by_name(&q2["runs"]);
    assert_eq!(runs2.len(), 8);
    for (name, row) in &got_runs {
        assert_eq!(&runs2[name], row, "{name} unchanged");
    }
    let cycles2 = by_name(&q2["cycles"]);
    assert_eq!(
        a4_n, 2,
        "the other DBC's recording has the bench's two cycles"
    );
    assert_eq!(runs2["a4-off.mcap"]["status"], "ok");
    assert_eq!(cycles2["a4-off.mcap"]["n"].as_u64(), Some(2));
    let got = cycles2["a4-off.mcap"]["mean_peak"]
        .as_f64()
        .expect("mean peak");
    assert!(
        (got - a4_mean).abs() <= 1e-12 * a4_mean,
        "{got} vs {a4_mean}"
    );
    for (name, row) in &got_cycles {
        assert_eq!(&cycles2[name], row, "{name} cycles unchanged");
    }
    assert_eq!(
        parts(&lake).len(),
        after.len() + 3,
        "runs, cycles, samples of one file"
    );

    // A changed file (same path, new content): its old rows go, the new ones come.
    record(
        &on,
        true,
        "stand-a",
        "2026-12-02",
        8,
        &runs.join("a4-off.mcap"),
    );
    let (code, out, err) = hydrobench(&["catalog", runs_s, "--out", lake_s]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("1 added (0 damaged, 0 failed), 1 replaced, 7 unchanged"),
        "{out}"
    );
    let runs3 = by_name(&duckdb(&lake)["runs"]);
    assert_eq!(runs3.len(), 8);
    assert_eq!(runs3["a4-off.mcap"]["accumulator"], "on");

    // The trend report from the catalog alone (the recordings moved away).
    std::fs::rename(&runs, dir.path().join("moved")).expect("move the recordings");
    let report = dir.path().join("trends");
    let (code, out, err) = hydrobench(&[
        "report",
        lake_s,
        "--since",
        "2026-11-03",
        "--stand",
        "stand-b",
        "--out",
        report.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let csv = std::fs::read_to_string(report.join("trends.csv")).expect("trends.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 2, "one day of stand-b since 2026-11-03: {csv}");
    // stand-b on 2026-11-03: b1 (off), b2 and the cut b3 (on); the ratio is the mean peak
    // of the off cycles over that of the on cycles.
    let cells: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(&cells[..2], ["2026-11-03", "3"], "{csv}");
    let (off_mean, on_n, on_sum) = {
        let b1 = expected["b1-off.mcap"];
        let (b2, b3) = (expected["b2-on.mcap"], expected["b3-cut.mcap"]);
        (b1.1, b2.0 + b3.0, b2.1 * b2.0 as f64 + b3.1 * b3.0 as f64)
    };
    let ratio: f64 = cells[5].parse().expect("ratio");
    let want = off_mean / (on_sum / on_n as f64);
    assert!((ratio - want).abs() <= 1e-12 * want, "{ratio} vs {want}");
    for f in [
        "trend-peak-ratio.png",
        "trend-peak.png",
        "trend-energy-share.png",
        "trend-decrement.png",
    ] {
        let png = std::fs::read(report.join(f)).expect(f);
        assert!(png.starts_with(b"\x89PNG"), "{f}");
    }
}

/// `catalog --diagnose`: the runs table's diag_* columns hold what `hydrobench diagnose`
/// says of the same files (the same computation: equal estimates), null where a quantity
/// does not apply (no precharge without the accumulator), and the trend report draws the
/// precharge from them.
#[test]
fn catalog_with_diagnose_holds_diagnose_figures_and_the_precharge_trend() {
    let dir = tempfile::tempdir().expect("temp dir");
    let runs = dir.path().join("runs");
    std::fs::create_dir_all(&runs).expect("runs dir");
    let [off, on] = traces();
    record(
        &off,
        false,
        "stand-a",
        "2026-12-01",
        1,
        &runs.join("d-off.mcap"),
    );
    record(
        &on,
        true,
        "stand-a",
        "2026-12-01",
        2,
        &runs.join("d-on.mcap"),
    );
    let lake = dir.path().join("lake");
    let (runs_s, lake_s) = (runs.to_str().expect("UTF-8"), lake.to_str().expect("UTF-8"));
    let (code, out, err) = hydrobench(&["catalog", runs_s, "--out", lake_s, "--diagnose"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let (code, diag, err) = hydrobench(&["diagnose", runs_s, "--json"]);
    assert!(code == 0 || code == 1, "{diag}\n{err}");
    let diag: Value = serde_json::from_str(&diag).expect("diagnose JSON");
    let q = r#"
import json, sys, duckdb
lake = sys.argv[1]
runs = f"read_parquet('{lake}/runs/*/*/*.parquet', hive_partitioning = true)"
cur = duckdb.connect().execute(f"""SELECT file_name, diag_worst, diag_P0_estimate, diag_P0_verdict,
    diag_a_y_estimate, diag_log_decrement_estimate FROM {runs} ORDER BY file_name""")
names = [d[0] for d in cur.description]
print(json.dumps([dict(zip(names, r)) for r in cur.fetchall()]))
"#;
    let o = Command::new(python())
        .args(["-c", q])
        .arg(&lake)
        .output()
        .expect("python runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let rows = by_name(&rows);
    for run in diag["runs"].as_array().expect("runs") {
        let name = Path::new(run["path"].as_str().expect("path"))
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        let row = &rows[&name];
        for f in run["findings"].as_array().expect("findings") {
            let key = f["key"].as_str().expect("key");
            if !["P0", "a_y", "log_decrement"].contains(&key) {
                continue;
            }
            let col = &row[format!("diag_{key}_estimate").as_str()];
            match (f["estimate"].as_f64(), col.as_f64()) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() <= 1e-9 * a.abs(), "{name} {key}: {a} vs {b}")
                }
                (None, None) => {}
                other => panic!("{name} {key}: diagnose vs catalog {other:?}"),
            }
        }
    }
    assert_eq!(rows["d-off.mcap"]["diag_P0_estimate"], Value::Null);
    let p0 = rows["d-on.mcap"]["diag_P0_estimate"].as_f64().expect("P0");
    // The recordings are of the paper's model with the built-in P0 = 8 MPa.
    assert!((p0 - 8e6).abs() < 0.02 * 8e6, "P0 {p0}");
    assert!(rows["d-on.mcap"]["diag_worst"].is_string());

    let report = dir.path().join("trends");
    let (code, out, err) =
        hydrobench(&["report", lake_s, "--out", report.to_str().expect("UTF-8")]);
    assert_eq!(code, 0, "{out}\n{err}");
    let png = std::fs::read(report.join("trend-precharge.png")).expect("precharge trend");
    assert!(png.starts_with(b"\x89PNG"));
}
