//! `hydrobench catalog` on a folder of virtual-stand recordings (two stands, three dates, both
//! series, one unfinished file, one file that is no MCAP), queried with DuckDB from the
//! tests' venv (`read_parquet(..., hive_partitioning = true)`): the run counts, cycle counts
//! and mean peaks are those of `hydrobench analyse --json` on the same files; a second run
//! adds nothing, one new file (recorded through another stand's DBC) adds its rows only, a
//! changed file replaces its rows; the trend report reads the catalog alone. Two runs into
//! one LAKE at once wait for its lock and keep each other's entries, `--no-wait` fails, and a
//! run killed with SIGKILL half-way is repaired by the next. Fails (does not skip) without
//! the venv's duckdb: `bash tests/run` installs it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::Trace;
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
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
    // the incremental test records a4-off.mcap again on purpose (a changed file)
    let how = virtual_stand::RecordOptions {
        tare: None,
        overwrite: true,
    };
    virtual_stand::record_run_with(trace, options, meta, path, &how, None).expect("records");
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

/// `LAKE/.catalog.lock` (the file `catalog` locks; docs/catalog.md) locked by the test, as a
/// script would with flock(1): std's `File::lock` is the same flock(2) as fs4's. The test's
/// process id is written into it, as a catalog run writes its own.
fn hold_lake_lock(lake: &Path) -> std::fs::File {
    use std::io::Write;
    std::fs::create_dir_all(lake).expect("lake dir");
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(lake.join(".catalog.lock"))
        .expect("lock file");
    file.try_lock().expect("nobody holds the new LAKE's lock");
    writeln!(file, "{}", std::process::id()).expect("pid");
    file
}

fn spawn_hydrobench(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the hydrobench binary runs")
}

/// Reads `child`'s stderr up to the line that contains `want` (the child blocks after
/// saying it, so this waits for no clock); the lines read and the rest of the stream.
fn stderr_until(
    child: &mut std::process::Child,
    want: &str,
) -> (String, std::io::BufReader<std::process::ChildStderr>) {
    use std::io::BufRead;
    let mut err = std::io::BufReader::new(child.stderr.take().expect("piped stderr"));
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        let n = err.read_line(&mut line).expect("stderr");
        assert!(n > 0, "stderr ended before {want:?}: {seen}");
        seen.push_str(&line);
        if line.contains(want) {
            return (seen, err);
        }
    }
}

/// Exit code, stdout and the whole stderr of a child whose stderr was read up to `seen`.
fn finish(
    mut child: std::process::Child,
    seen: String,
    mut rest: impl std::io::Read,
) -> (i32, String, String) {
    use std::io::Read;
    let mut err = seen;
    rest.read_to_string(&mut err).expect("stderr");
    let mut out = String::new();
    child
        .stdout
        .take()
        .expect("piped stdout")
        .read_to_string(&mut out)
        .expect("stdout");
    let code = child.wait().expect("waits").code().unwrap_or(-1);
    assert!(!err.contains("panicked"), "panicked: {err}");
    (code, out, err)
}

/// catalog.json's entries: file name -> (SHA-256, stand, status).
fn manifest(lake: &Path) -> BTreeMap<String, (String, String, String)> {
    let text = std::fs::read_to_string(lake.join("catalog.json")).expect("catalog.json");
    let m: Value = serde_json::from_str(&text).expect("manifest JSON");
    m["runs"]
        .as_object()
        .expect("runs")
        .iter()
        .map(|(sha, e)| {
            let name = Path::new(e["path"].as_str().expect("path"))
                .file_name()
                .expect("file name")
                .to_string_lossy()
                .into_owned();
            let text = |k: &str| e[k].as_str().expect(k).to_owned();
            (name, (sha.clone(), text("stand"), text("status")))
        })
        .collect()
}

/// The parts' places below LAKE (`runs/stand=S/date=D/<sha>.parquet`), sorted.
fn part_names(lake: &Path) -> Vec<String> {
    parts(lake)
        .iter()
        .map(|p| {
            p.strip_prefix(lake)
                .expect("below LAKE")
                .to_string_lossy()
                .into_owned()
        })
        .collect()
}

/// Rows of LAKE's three tables by DuckDB, and the `runs` rows' (file name, SHA-256).
fn table_counts(lake: &Path) -> Value {
    let q = r#"
import json, sys, duckdb
lake = sys.argv[1]
con = duckdb.connect()
t = lambda n: f"read_parquet('{lake}/{n}/*/*/*.parquet', hive_partitioning = true)"
count = lambda n: con.execute(f"SELECT count(*) FROM {t(n)}").fetchone()[0]
print(json.dumps({
    "runs": count("runs"), "cycles": count("cycles"), "samples": count("samples"),
    "files": [list(r) for r in con.execute(
        f"SELECT file_name, sha256 FROM {t('runs')} ORDER BY 1").fetchall()],
}))
"#;
    let o = Command::new(python())
        .args(["-c", q])
        .arg(lake)
        .output()
        .expect("the tests' python runs (bash tests/run creates .venv)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON from the query")
}

/// Two catalogs of different recordings into one LAKE at once (a scheduled job and a
/// technician): both wait while the LAKE is locked, then run one after the other, and
/// catalog.json ends with every recording of both and its three parts (before the lock,
/// each reported its own three and the manifest kept the last writer's).
#[test]
fn two_catalogs_at_once_into_one_lake_keep_every_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let [off, on] = traces();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for d in [&a, &b] {
        std::fs::create_dir_all(d).expect("dir");
    }
    record(
        &off,
        false,
        "stand-a",
        "2026-11-02",
        1,
        &a.join("a1-off.mcap"),
    );
    record(&on, true, "stand-a", "2026-11-02", 2, &a.join("a2-on.mcap"));
    record(&on, true, "stand-a", "2026-12-01", 3, &a.join("a3-on.mcap"));
    record(
        &off,
        false,
        "stand-b",
        "2026-11-03",
        4,
        &b.join("b1-off.mcap"),
    );
    record(&on, true, "stand-b", "2026-11-03", 5, &b.join("b2-on.mcap"));
    record(&on, true, "stand-b", "2026-12-02", 6, &b.join("b3-on.mcap"));
    let lake = dir.path().join("lake");
    let lake_s = lake.to_str().expect("UTF-8");

    // Both start while the LAKE is locked, so both are in before either reads the manifest.
    let held = hold_lake_lock(&lake);
    let mut first = spawn_hydrobench(&["catalog", a.to_str().expect("UTF-8"), "--out", lake_s]);
    let mut second = spawn_hydrobench(&["catalog", b.to_str().expect("UTF-8"), "--out", lake_s]);
    let waiting = format!(
        "waiting for another catalog run on {lake_s} (pid {}) to finish",
        std::process::id()
    );
    let (seen1, rest1) = stderr_until(&mut first, &waiting);
    let (seen2, rest2) = stderr_until(&mut second, &waiting);
    drop(held);
    let (code1, out1, err1) = finish(first, seen1, rest1);
    let (code2, out2, err2) = finish(second, seen2, rest2);
    assert_eq!((code1, code2), (0, 0), "{out1}\n{err1}\n{out2}\n{err2}");
    for out in [&out1, &out2] {
        assert!(
            out.contains("3 added (0 damaged, 0 failed), 0 replaced, 0 unchanged"),
            "{out}"
        );
    }
    // The one that ran second saw the first's three.
    let mut totals = [&out1, &out2].map(|o| {
        ["3 recordings in the catalog", "6 recordings in the catalog"]
            .iter()
            .position(|t| o.contains(t))
            .unwrap_or_else(|| panic!("{o}"))
    });
    totals.sort();
    assert_eq!(totals, [0, 1], "{out1}\n{out2}");

    let m = manifest(&lake);
    let names: Vec<&str> = m.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "a1-off.mcap",
            "a2-on.mcap",
            "a3-on.mcap",
            "b1-off.mcap",
            "b2-on.mcap",
            "b3-on.mcap"
        ]
    );
    for (name, (_, stand, status)) in &m {
        assert_eq!(status, "ok", "{name}");
        assert_eq!(
            stand,
            if name.starts_with('a') {
                "stand-a"
            } else {
                "stand-b"
            }
        );
    }
    // Every entry's three parts, and no other part.
    let mut want: Vec<String> = Vec::new();
    for table in ["runs", "cycles", "samples"] {
        for (sha, _, _) in m.values() {
            want.push(format!("{table}/{sha}"));
        }
    }
    want.sort();
    let mut got: Vec<String> = part_names(&lake)
        .iter()
        .map(|p| {
            let table = p.split('/').next().expect("table");
            let sha = Path::new(p).file_stem().expect("stem").to_string_lossy();
            format!("{table}/{sha}")
        })
        .collect();
    got.sort();
    assert_eq!(got, want);
    let q = table_counts(&lake);
    assert_eq!(q["runs"].as_u64(), Some(6), "{q}");
    assert_eq!(q["cycles"].as_u64(), Some(12), "two cycles a run: {q}");
}

/// `catalog --no-wait` while the LAKE is locked fails at once naming the LAKE and the
/// holder, exit 2, and writes nothing; without `--no-wait` the same run waits, and goes on
/// once the lock is released.
#[test]
fn catalog_with_no_wait_fails_while_the_lake_is_locked() {
    let dir = tempfile::tempdir().expect("temp dir");
    let [off, _] = traces();
    let run = dir.path().join("run.mcap");
    record(&off, false, "stand-a", "2026-11-02", 1, &run);
    let (run_s, lake) = (run.to_str().expect("UTF-8"), dir.path().join("lake"));
    let lake_s = lake.to_str().expect("UTF-8");
    let held = hold_lake_lock(&lake);

    let (code, out, err) = hydrobench(&["catalog", run_s, "--out", lake_s, "--no-wait"]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(out.is_empty(), "{out}");
    let want = format!(
        "error: catalog {lake_s}: another catalog run (pid {}) is writing into it (it holds \
         {lake_s}/.catalog.lock); not waiting (--no-wait)",
        std::process::id()
    );
    assert!(err.contains(&want), "{err}");
    assert_eq!(err.matches(lake_s).count(), 2, "{err}");
    assert!(!lake.join("catalog.json").exists() && !lake.join("runs").exists());

    let mut waiter = spawn_hydrobench(&["catalog", run_s, "--out", lake_s]);
    let (seen, rest) = stderr_until(&mut waiter, "waiting for another catalog run on");
    assert!(
        !lake.join("catalog.json").exists(),
        "it waits before it reads"
    );
    drop(held);
    let (code, out, err) = finish(waiter, seen, rest);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("1 added"), "{out}");
    assert_eq!(manifest(&lake).len(), 1);
    // The lock is free again: --no-wait goes through, and finds the file in.
    let (code, out, err) = hydrobench(&["catalog", run_s, "--out", lake_s, "--no-wait"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("0 added (0 damaged, 0 failed), 0 replaced, 1 unchanged"),
        "{out}"
    );
}

/// Makes a FIFO at `path`: a recording the test feeds when it chooses.
fn mkfifo(path: &Path) {
    let made = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
}

/// Waits until `ready()` and LAKE holds `n` parts (asked only once `ready()`); fails when
/// the catalog `child` ends before.
fn wait_for_parts(
    child: &mut std::process::Child,
    lake: &Path,
    n: usize,
    ready: &mut dyn FnMut() -> bool,
) {
    while !ready() || parts(lake).len() < n {
        if let Some(status) = child.try_wait().expect("try_wait") {
            panic!("the catalog ended before LAKE held {n} parts: {status}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A catalog killed with SIGKILL half-way (parts written, its manifest not) leaves a LAKE
/// whose parts the manifest does not list; the next run over the same recordings removes
/// what was left (temporary files, a part no entry names) and ends with the LAKE of a
/// clean run: the same manifest, parts and DuckDB counts.
///
/// The kill is made deterministic with a FIFO given as the last recording: the test writes
/// the recording into it and keeps it open, so the run, which reads each file once to its
/// end, blocks on it after the other files' parts are written and before its manifest is.
#[test]
fn a_catalog_killed_mid_run_is_repaired_by_the_next_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let [off, on] = traces();
    let (runs, hold) = (dir.path().join("runs"), dir.path().join("hold"));
    for d in [&runs, &hold] {
        std::fs::create_dir_all(d).expect("dir");
    }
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
        &off,
        false,
        "stand-b",
        "2026-11-03",
        3,
        &runs.join("b1-off.mcap"),
    );
    let last = dir.path().join("b2-on.mcap");
    record(&on, true, "stand-b", "2026-11-03", 4, &last);
    let last_bytes = std::fs::read(&last).expect("read");
    let fifo = hold.join("zz-b2-on.mcap");
    mkfifo(&fifo);
    let lake = dir.path().join("lake");
    let (runs_s, fifo_s, lake_s) = (
        runs.to_str().expect("UTF-8"),
        fifo.to_str().expect("UTF-8"),
        lake.to_str().expect("UTF-8"),
    );

    let mut killed = spawn_hydrobench(&["catalog", runs_s, fifo_s, "--out", lake_s]);
    let (fed_tx, fed) = std::sync::mpsc::channel();
    let (close, closed) = std::sync::mpsc::channel::<()>();
    let feeder = {
        let (fifo, bytes) = (fifo.clone(), last_bytes.clone());
        // Opening the FIFO for writing blocks until the run opens it to read it; the run
        // waits for its end (the writer closing it) once it has read the bytes.
        std::thread::spawn(move || {
            use std::io::Write;
            let mut w = std::fs::OpenOptions::new()
                .write(true)
                .open(&fifo)
                .expect("FIFO");
            w.write_all(&bytes).expect("into the FIFO");
            fed_tx.send(()).expect("fed");
            let _ = closed.recv();
        })
    };
    // Until the run has read the FIFO's bytes and written the other three files' parts
    // (runs, cycles, samples of each).
    let mut all_fed = false;
    wait_for_parts(&mut killed, &lake, 9, &mut || {
        all_fed = all_fed || fed.try_recv().is_ok();
        all_fed
    });
    killed.kill().expect("SIGKILL");
    let status = killed.wait().expect("waits");
    close.send(()).expect("close the FIFO");
    feeder.join().expect("fed");
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&status),
        Some(9),
        "{status}"
    );
    // What the kill left: parts, and a manifest that lists none of them.
    let left = part_names(&lake);
    assert!(!left.is_empty());
    assert!(manifest(&lake).is_empty(), "{:?}", manifest(&lake));
    let temporaries = |lake: &Path| -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut stack = vec![lake.to_owned()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).expect("listing").flatten() {
                let p = e.path();
                let name = e.file_name().to_string_lossy().into_owned();
                if p.is_dir() {
                    stack.push(p);
                } else if name.starts_with('.') && name.ends_with(".tmp") {
                    out.push(p);
                }
            }
        }
        out
    };
    let killed_temporaries = temporaries(&lake).len();
    // What a kill inside a part's or the manifest's write leaves (the writers' temporary
    // names, pid 4194304 above Linux's pid_max), and a part of a file catalogued by a killed
    // run and deleted since (no entry will name it).
    let day = lake.join("runs/stand=stand-a/date=2026-11-02");
    std::fs::create_dir_all(&day).expect("partition");
    std::fs::write(day.join(".deadbeef.parquet.4194304-0.tmp"), b"half a part").expect("tmp");
    std::fs::write(lake.join(".catalog.json.4194304-1.tmp"), b"{\"schema_ver").expect("tmp");
    let a_runs_part = parts(&lake)
        .into_iter()
        .find(|p| p.starts_with(lake.join("runs")))
        .expect("a runs part (each file's first)");
    std::fs::copy(a_runs_part, day.join(format!("{}.parquet", "0".repeat(64))))
        .expect("orphan part");

    // The FIFO becomes the file it stood for; the same recordings again.
    std::fs::remove_file(&fifo).expect("remove FIFO");
    std::fs::write(&fifo, &last_bytes).expect("the last recording");
    let (code, out, err) = hydrobench(&["catalog", runs_s, fifo_s, "--out", lake_s]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("4 added (0 damaged, 0 failed), 0 replaced, 0 unchanged, 0 not catalogued; 4 recordings in the catalog"),
        "{out}"
    );
    let removed = format!(
        "note: {lake_s}: removed {} temporary or unlisted files a stopped catalog run had left",
        3 + killed_temporaries
    );
    assert!(err.contains(&removed), "{err}");
    assert!(temporaries(&lake).is_empty(), "{:?}", temporaries(&lake));

    // A clean run of the same recordings into a new LAKE.
    let clean = dir.path().join("clean");
    let (code, out, err) = hydrobench(&[
        "catalog",
        runs_s,
        fifo_s,
        "--out",
        clean.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(manifest(&lake), manifest(&clean));
    assert_eq!(part_names(&lake), part_names(&clean));
    let (got, want) = (table_counts(&lake), table_counts(&clean));
    assert_eq!(got, want);
    assert_eq!(
        (got["runs"].as_u64(), got["cycles"].as_u64()),
        (Some(4), Some(8)),
        "four runs of two cycles: {got}"
    );
    assert!(got["samples"].as_u64().is_some_and(|n| n > 0), "{got}");
}

/// Of two files with the same content, the first given is the one catalogued (its path in
/// the rows and the manifest, the other a duplicate), also when the second is read first:
/// the files are read on all cores in any order. Made deterministic with a FIFO as the
/// first file, fed only once the copy's parts are written.
#[test]
fn the_first_of_two_copies_is_catalogued_when_the_copy_is_read_first() {
    let dir = tempfile::tempdir().expect("temp dir");
    let [_, on] = traces();
    let (first_dir, second_dir) = (dir.path().join("first"), dir.path().join("second"));
    for d in [&first_dir, &second_dir] {
        std::fs::create_dir_all(d).expect("dir");
    }
    let copy = second_dir.join("copy.mcap");
    record(&on, true, "stand-a", "2026-11-02", 1, &copy);
    let bytes = std::fs::read(&copy).expect("read");
    let fifo = first_dir.join("a.mcap");
    mkfifo(&fifo);
    let lake = dir.path().join("lake");
    let (fifo_s, copy_s, lake_s) = (
        fifo.to_str().expect("UTF-8"),
        copy.to_str().expect("UTF-8"),
        lake.to_str().expect("UTF-8"),
    );
    // Two workers: one waits on the FIFO while the other catalogues the copy.
    let mut child = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(["catalog", fifo_s, copy_s, "--out", lake_s])
        .env("RAYON_NUM_THREADS", "2")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the hydrobench binary runs");
    wait_for_parts(&mut child, &lake, 3, &mut || lake.is_dir());
    {
        use std::io::Write;
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(&fifo)
            .expect("FIFO");
        w.write_all(&bytes).expect("into the FIFO");
    }
    let err = child.stderr.take().expect("piped stderr");
    let (code, out, err) = finish(child, String::new(), err);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("1 added (0 damaged, 0 failed), 0 replaced, 0 unchanged, 0 not catalogued; 1 recordings in the catalog"),
        "{out}"
    );
    let canonical = |p: &Path| {
        std::fs::canonicalize(p)
            .expect("canonical")
            .display()
            .to_string()
    };
    let warning = format!(
        "warning: {}: same content as {}, catalogued once",
        canonical(&copy),
        canonical(&fifo)
    );
    assert!(err.contains(&warning), "{err}");
    let m = manifest(&lake);
    assert_eq!(m.keys().collect::<Vec<_>>(), ["a.mcap"], "{m:?}");
    assert_eq!(parts(&lake).len(), 3, "runs, cycles, samples of one file");
    let q = duckdb(&lake);
    let runs = by_name(&q["runs"]);
    assert_eq!(runs.keys().collect::<Vec<_>>(), ["a.mcap"], "{q}");
    assert_eq!(runs["a.mcap"]["status"], "ok");
    let cycles = by_name(&q["cycles"]);
    assert_eq!(cycles["a.mcap"]["n"].as_u64(), Some(2), "{q}");
}
