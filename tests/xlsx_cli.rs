//! `hydrobench analyse --xlsx FILE` and `hydrobench report --xlsx FILE` on virtual-stand
//! recordings (two cycles without and two with the accumulator), the workbook read back by
//! an independent reader, openpyxl (`HYDROBENCH_PYTHON`, tests/requirements.txt): every
//! number, error value and yes/no in it is compared with `analyse --json` of the same
//! recordings (and, for the report's, with its summary.json), and no other such cell may
//! exist. Then the bad inputs of docs/bad-input.md: an existing file without `--force`, a
//! name not ending in .xlsx, a folder that is not one, a file that cannot be written.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
use serde_json::Value;

mod common;

fn python() -> PathBuf {
    std::env::var_os("HYDROBENCH_PYTHON").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
        PathBuf::from,
    )
}

/// Every sheet of a workbook, in order: its name and each cell that holds something
/// (row and column from 0), as openpyxl reads it with the cached values of formulas.
const DUMP: &str = r#"
import json, sys, openpyxl
wb = openpyxl.load_workbook(sys.argv[1], data_only=True)
out = []
for ws in wb.worksheets:
    cells = []
    for row in ws.iter_rows():
        for c in row:
            if c.value is None:
                continue
            cells.append([c.row - 1, c.column - 1, c.data_type, c.value, c.number_format])
    out.append([ws.title, cells])
json.dump(out, sys.stdout)
"#;

/// A cell as openpyxl reads it.
#[derive(Debug)]
struct Cell {
    /// openpyxl's data type: `n` number, `s` text, `b` yes/no, `e` Excel error value.
    kind: String,
    value: Value,
    format: String,
}

type Sheet = BTreeMap<(u64, u64), Cell>;

fn read_workbook(path: &Path) -> Vec<(String, Sheet)> {
    let o = Command::new(python())
        .args(["-c", DUMP])
        .arg(path)
        .output()
        .expect("the tests' python runs (bash tests/run creates .venv)");
    assert!(
        o.status.success(),
        "openpyxl could not read {} (is openpyxl in the venv? bash tests/run installs it): {}",
        path.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let sheets: Value = serde_json::from_slice(&o.stdout).expect("JSON from the dump");
    sheets
        .as_array()
        .expect("sheets")
        .iter()
        .map(|s| {
            let cells = s[1]
                .as_array()
                .expect("cells")
                .iter()
                .map(|c| {
                    let at = (c[0].as_u64().expect("row"), c[1].as_u64().expect("col"));
                    let cell = Cell {
                        kind: c[2].as_str().expect("type").to_owned(),
                        value: c[3].clone(),
                        format: c[4].as_str().expect("format").to_owned(),
                    };
                    (at, cell)
                })
                .collect();
            (s[0].as_str().expect("title").to_owned(), cells)
        })
        .collect()
}

/// What a cell must hold.
#[derive(Debug, Clone, PartialEq)]
enum Want {
    Num(f64),
    Error(&'static str),
    Bool(bool),
}

/// A JSON number, or Excel's error value `undefined` for a null (an undefined statistic).
fn stat(v: &Value, undefined: &'static str) -> Want {
    match v.as_f64() {
        Some(x) => Want::Num(x),
        None => {
            assert!(v.is_null(), "{v} is neither a number nor null");
            Want::Error(undefined)
        }
    }
}

/// The expected non-text cells of each sheet by (row, column).
#[derive(Default)]
struct Expected(BTreeMap<String, BTreeMap<(u64, u64), Want>>);

impl Expected {
    fn set(&mut self, sheet: &str, at: (u64, u64), want: Want) {
        self.0.entry(sheet.to_owned()).or_default().insert(at, want);
    }

    /// A JSON number, nothing (an empty cell) for a null.
    fn value(&mut self, sheet: &str, at: (u64, u64), v: &Value) {
        if let Some(x) = v.as_f64() {
            self.set(sheet, at, Want::Num(x));
        } else {
            assert!(v.is_null(), "{v} is neither a number nor null");
        }
    }
}

/// The sheet names of `--lang en` and `--lang ru`, in the workbook's order.
const EN_SHEETS: [&str; 7] = [
    "Table 1",
    "Table 2",
    "Cycles",
    "Energy",
    "Runs",
    "Run metadata",
    "Diagnosis",
];
const RU_SHEETS: [&str; 7] = [
    "Таблица 1",
    "Таблица 2",
    "Циклы",
    "Энергия",
    "Прогоны",
    "Метаданные прогонов",
    "Диагностика",
];

/// Table 1's rows in Excel's order (rows 4-17 of its sheet): the `analyse --json` key and
/// the error value Excel shows when the statistic is undefined.
const TABLE1: [(&str, &str); 14] = [
    ("mean", "#DIV/0!"),
    ("standard_error", "#DIV/0!"),
    ("median", "#N/A"),
    ("mode", "#N/A"),
    ("standard_deviation", "#DIV/0!"),
    ("sample_variance", "#DIV/0!"),
    ("kurtosis", "#DIV/0!"),
    ("skewness", "#DIV/0!"),
    ("range", "#N/A"),
    ("minimum", "#N/A"),
    ("maximum", "#N/A"),
    ("sum", "#N/A"),
    ("count", "#N/A"),
    ("confidence_level_95", "#DIV/0!"),
];

/// The per-cycle keys of `analyse --json` from the Cycles sheet's column D on (column Q,
/// seal wear, is a yes/no).
const CYCLE: [&str; 20] = [
    "t_lift_start_s",
    "t_lift_end_s",
    "lift_duration_s",
    "angle_range_rad",
    "peak_piston_mpa",
    "t_peak_s",
    "steady_lift_mpa",
    "overshoot_mpa",
    "overshoot_pct",
    "rise_time_s",
    "peak_accumulator_mpa",
    "log_decrement",
    "ringing_period_s",
    "seal_wear",
    "pump_energy_kj",
    "cylinder_energy_kj",
    "accumulator_stored_kj",
    "accumulator_returned_kj",
    "accumulator_delivered_kj",
    "accumulator_share",
];

/// Every non-text cell the analysis' sheets must hold, from `analyse --json`'s `a`.
fn analysis_cells(a: &Value, names: &[&str; 7], e: &mut Expected) {
    let [t1, _, cycles, energy, runs, _, _] = *names;
    let series = a["series"].as_array().expect("series");
    let with_table1: Vec<&Value> = series.iter().filter(|s| !s["table1"].is_null()).collect();
    for (i, s) in with_table1.iter().enumerate() {
        for (r, (key, undefined)) in TABLE1.iter().enumerate() {
            e.set(
                t1,
                (3 + r as u64, 1 + i as u64),
                stat(&s["table1"][key], undefined),
            );
        }
    }
    if let Some(c) = a["comparison"].as_object() {
        let p = &c["peaks"];
        let rows = [
            stat(&p["ratio_of_means"], "#DIV/0!"),
            stat(&p["ratio_lower_95"], "#NUM!"),
            stat(&p["ratio_upper_95"], "#NUM!"),
            stat(&p["welch_t"], "#DIV/0!"),
            stat(&p["welch_df"], "#DIV/0!"),
            stat(&p["welch_p"], "#DIV/0!"),
            stat(&p["anova_f"], "#DIV/0!"),
            stat(&p["anova_p"], "#DIV/0!"),
            stat(&c["pump_energy_saved_pct"], "#DIV/0!"),
        ];
        for (i, want) in rows.into_iter().enumerate() {
            e.set(t1, (19 + i as u64, 1), want);
        }
    }
    let mut row = 1;
    for run in a["runs"].as_array().expect("runs") {
        for c in run["cycles"].as_array().expect("cycles") {
            e.value(cycles, (row, 2), &c["cycle"]);
            for (i, key) in CYCLE.iter().enumerate() {
                let at = (row, 3 + i as u64);
                match c[key].as_bool() {
                    Some(b) => e.set(cycles, at, Want::Bool(b)),
                    None => e.value(cycles, at, &c[key]),
                }
            }
            row += 1;
        }
    }
    for (i, s) in series.iter().enumerate() {
        let keys = [
            "runs",
            "cycles",
            "mean_pump_energy_kj",
            "mean_accumulator_stored_kj",
            "mean_accumulator_returned_kj",
            "mean_accumulator_delivered_kj",
            "mean_accumulator_share",
            "seal_wear_cycles",
        ];
        for (k, key) in keys.iter().enumerate() {
            e.value(energy, (3 + i as u64, 1 + k as u64), &s[key]);
        }
    }
    for (i, r) in a["runs"].as_array().expect("runs").iter().enumerate() {
        e.value(runs, (1 + i as u64, 2), &r["rows"]);
        let n = r["cycles"].as_array().expect("cycles").len();
        e.set(runs, (1 + i as u64, 3), Want::Num(n as f64));
    }
}

/// Every number, error value and yes/no of `book` is the one `expected` names at its
/// place, and every expected one is there (metadata aside, see [`check_metadata`]);
/// numbers carry a number format. Returns how many cells were compared.
fn check_cells(book: &[(String, Sheet)], expected: &Expected, skip: &str) -> usize {
    let mut compared = 0;
    for (name, sheet) in book {
        if name == skip {
            continue;
        }
        let want = expected.0.get(name).cloned().unwrap_or_default();
        for (at, cell) in sheet {
            let got = match cell.kind.as_str() {
                "n" => Want::Num(cell.value.as_f64().expect("a number")),
                "b" => Want::Bool(cell.value.as_bool().expect("a yes/no")),
                "e" => {
                    let text = cell.value.as_str().expect("an error's text");
                    let known = ["#N/A", "#DIV/0!", "#NUM!"];
                    Want::Error(known.into_iter().find(|k| *k == text).unwrap_or("?"))
                }
                "s" => continue,
                other => panic!("{name} {at:?}: unexpected cell type {other}: {cell:?}"),
            };
            let Some(w) = want.get(at) else {
                panic!("{name} {at:?}: {got:?}, where analyse --json has no value");
            };
            assert_eq!(&got, w, "{name} {at:?}");
            if cell.kind == "n" {
                assert_ne!(cell.format, "General", "{name} {at:?}: a number format");
            }
            compared += 1;
        }
        for at in want.keys() {
            assert!(
                sheet.contains_key(at),
                "{name} {at:?}: missing {:?}",
                want[at]
            );
        }
    }
    for name in expected.0.keys() {
        assert!(book.iter().any(|(n, _)| n == name), "no sheet {name}");
    }
    compared
}

/// The run metadata sheet: one row per run and key in `analyse --json`'s order, the value
/// a number exactly when the cell is one (and then equal to the recorded text's number).
fn check_metadata(sheet: &Sheet, a: &Value) -> usize {
    let mut row = 1;
    let mut numbers = 0;
    for run in a["runs"].as_array().expect("runs") {
        for (key, text) in run["metadata"].as_object().expect("metadata") {
            let text = text.as_str().expect("metadata text");
            assert_eq!(sheet[&(row, 0)].value, run["name"], "row {row}");
            assert_eq!(sheet[&(row, 1)].value, key.as_str(), "row {row}");
            let cell = &sheet[&(row, 2)];
            if cell.kind == "n" {
                let x: f64 = text.parse().expect("a number cell's text is a number");
                assert_eq!(cell.value.as_f64(), Some(x), "{key}");
                numbers += 1;
            } else {
                assert_eq!(cell.value, text, "{key}");
            }
            row += 1;
        }
    }
    assert_eq!(
        sheet.len() as u64,
        3 + 3 * (row - 1),
        "heads and one row per key"
    );
    numbers
}

fn sheet<'b>(book: &'b [(String, Sheet)], name: &str) -> &'b Sheet {
    &book
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no sheet {name}"))
        .1
}

fn text(sheet: &Sheet, at: (u64, u64)) -> &str {
    sheet
        .get(&at)
        .and_then(|c| c.value.as_str())
        .unwrap_or_else(|| panic!("no text at {at:?}"))
}

/// The first two cycles of the bench series without the accumulator through the virtual
/// stand (as `common::record_two_cycles` does with it).
fn record_without(dir: &Path) -> PathBuf {
    let params = Params::lv184a10().expect("default parameters");
    let mut bench = Scenario::bench_series().expect("bench scenario");
    bench.cycles = 2;
    bench.loads_kg.truncate(2);
    let run = scenario::run(&params, &bench, false, SolverChoice::default()).expect("simulates");
    let options = VirtualStandOptions::default();
    let meta = virtual_stand::run_metadata(&bench, false, &options);
    let path = dir.join("without.mcap");
    virtual_stand::record_run(&run.trace, &options, meta, &path, None).expect("records");
    path
}

/// Both recordings in `dir`: without, then with the accumulator.
fn recordings(dir: &Path) -> [String; 2] {
    let without = record_without(dir);
    let with = common::record_two_cycles(dir, "with.mcap");
    [without, with].map(|p| p.to_str().expect("UTF-8 path").to_owned())
}

fn hydrobench(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(args)
        .output()
        .expect("the hydrobench binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn analyse_json(recs: &[String; 2]) -> Value {
    let (code, out, err) = hydrobench(&[
        "analyse",
        &recs[0],
        &recs[1],
        "--by",
        "accumulator",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).expect("JSON on stdout")
}

#[test]
fn analyse_workbook_holds_every_number_of_analyse_json() {
    let dir = tempfile::tempdir().expect("temp dir");
    let recs = recordings(dir.path());
    let xlsx = dir.path().join("analysis.xlsx");
    let xlsx_arg = xlsx.to_str().expect("UTF-8");
    // One run prints the JSON and writes the workbook: the same analysis.
    let (code, out, err) = hydrobench(&[
        "analyse",
        &recs[0],
        &recs[1],
        "--by",
        "accumulator",
        "--json",
        "--xlsx",
        xlsx_arg,
    ]);
    assert_eq!(code, 0, "{err}");
    let a: Value = serde_json::from_str(&out).expect("JSON on stdout");
    assert_eq!(a["runs"][0]["cycles"].as_array().expect("cycles").len(), 2);
    let book = read_workbook(&xlsx);
    let names: Vec<&str> = book.iter().map(|(n, _)| n.as_str()).collect();
    // No model comparison and no diagnosis in `analyse`: no Table 2, no Diagnosis.
    assert_eq!(
        names,
        ["Table 1", "Cycles", "Energy", "Runs", "Run metadata"],
        "sheets"
    );
    let mut e = Expected::default();
    analysis_cells(&a, &EN_SHEETS, &mut e);
    let compared = check_cells(&book, &e, "Run metadata");
    let metadata = check_metadata(sheet(&book, "Run metadata"), &a);
    // 2 series x 14 statistics, 9 comparison rows, 4 cycles x (1 + 20 at most), 2 x 8, 2 x 2.
    assert!(compared >= 28 + 9 + 4 * 15 + 16 + 4, "compared {compared}");
    assert!(metadata > 0, "some metadata is numeric");
    // Excel's labels and layout, the units in the heads.
    let t1 = sheet(&book, "Table 1");
    assert_eq!(text(t1, (2, 1)), "Without accumulator");
    assert_eq!(text(t1, (2, 2)), "With accumulator");
    for (r, name) in [
        "Mean",
        "Standard Error",
        "Median",
        "Mode",
        "Standard Deviation",
        "Sample Variance",
        "Kurtosis",
        "Skewness",
        "Range",
        "Minimum",
        "Maximum",
        "Sum",
        "Count",
        "Confidence Level(95.0%)",
    ]
    .iter()
    .enumerate()
    {
        assert_eq!(text(t1, (3 + r as u64, 0)), *name);
    }
    assert_eq!(text(t1, (3, 3)), "MPa");
    assert_eq!(text(t1, (8, 3)), "MPa²");
    // Two cycles per series: no value repeats (Excel MODE is #N/A) and the kurtosis needs 4.
    assert_eq!(t1[&(6, 1)].value, "#N/A");
    assert_eq!(t1[&(9, 2)].value, "#DIV/0!");
    let cycles = sheet(&book, "Cycles");
    assert_eq!(text(cycles, (0, 7)), "Peak piston-side pressure [MPa]");
    assert_eq!(text(cycles, (0, 21)), "Delivered into the line [kJ]");
}

#[test]
fn report_workbook_holds_every_number_of_summary_json_in_russian() {
    let dir = tempfile::tempdir().expect("temp dir");
    let recs = recordings(dir.path());
    let out = dir.path().join("report");
    let xlsx = dir.path().join("отчёт.xlsx");
    let (code, _, err) = hydrobench(&[
        "report",
        &recs[0],
        &recs[1],
        "--out",
        out.to_str().expect("UTF-8"),
        "--lang",
        "ru",
        "--xlsx",
        xlsx.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    let a = analyse_json(&recs);
    let book = read_workbook(&xlsx);
    let names: Vec<&str> = book.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, RU_SHEETS, "sheets");

    let [t1, t2, cycles, _, _, metadata, diagnosis] = RU_SHEETS;
    let mut e = Expected::default();
    analysis_cells(&a, &RU_SHEETS, &mut e);
    // Table 1's columns are summary.json's without and with.
    for (col, side) in [(1, "without"), (2, "with")] {
        for (r, (key, undefined)) in TABLE1.iter().enumerate() {
            let want = stat(&summary["table1"][side][key], undefined);
            assert_eq!(e.0[t1][&(3 + r as u64, col)], want, "{side} {key}");
        }
    }
    assert_eq!(
        e.0[t1][&(19, 1)],
        stat(&summary["peak_ratio"], "#DIV/0!"),
        "the ratio of means is summary.json's peak ratio"
    );
    // Table 2: Excel's Regression output of summary.json's table2.
    let r = &summary["table2"];
    assert!(
        r.is_object(),
        "the report compared model and experiment: {r}"
    );
    let f = |k: &str| r[k].clone();
    let df = r["df_residual"].as_f64().expect("df");
    let rows: Vec<((u64, u64), Want)> = vec![
        ((5, 1), stat(&f("multiple_r"), "?")),
        ((6, 1), stat(&f("r_squared"), "?")),
        ((7, 1), stat(&f("adjusted_r_squared"), "?")),
        ((8, 1), stat(&f("standard_error"), "?")),
        ((9, 1), stat(&f("observations"), "?")),
        ((13, 1), Want::Num(1.0)),
        ((13, 2), stat(&f("ss_regression"), "?")),
        // MS = SS / df (1 for the regression)
        ((13, 3), stat(&f("ss_regression"), "?")),
        ((13, 4), stat(&f("f"), "#NUM!")),
        ((13, 5), stat(&f("significance_f"), "#NUM!")),
        ((14, 1), Want::Num(df)),
        ((14, 2), stat(&f("ss_residual"), "?")),
        (
            (14, 3),
            Want::Num(r["ss_residual"].as_f64().expect("SS") / df),
        ),
        ((15, 1), Want::Num(df + 1.0)),
        ((15, 2), stat(&f("ss_total"), "?")),
        ((22, 1), stat(&f("pearson"), "?")),
        ((23, 1), stat(&f("pearson_p"), "#DIV/0!")),
        ((24, 1), stat(&f("spearman"), "?")),
        ((25, 1), stat(&f("spearman_p"), "#DIV/0!")),
    ];
    for (at, want) in rows {
        e.set(t2, at, want);
    }
    for (row, name) in [(18, "intercept"), (19, "slope")] {
        let keys = [
            (name.to_owned(), "?"),
            (format!("{name}_standard_error"), "?"),
            (format!("{name}_t"), "#DIV/0!"),
            (format!("{name}_p"), "#DIV/0!"),
            (format!("{name}_lower_95"), "?"),
            (format!("{name}_upper_95"), "?"),
        ];
        for (i, (key, undefined)) in keys.iter().enumerate() {
            e.set(t2, (row, 1 + i as u64), stat(&r[key], undefined));
        }
    }
    // Diagnosis: summary.json's rows.
    let diag = summary["diagnosis"].as_array().expect("diagnosis");
    assert!(!diag.is_empty(), "the report diagnosed the runs");
    for (i, d) in diag.iter().enumerate() {
        let row = 1 + i as u64;
        for (col, key) in [(3, "estimate"), (4, "se"), (5, "nominal")] {
            e.value(diagnosis, (row, col), &d[key]);
        }
    }
    let compared = check_cells(&book, &e, metadata);
    check_metadata(sheet(&book, metadata), &a);
    assert!(compared > 100, "compared {compared}");
    let d = sheet(&book, diagnosis);
    for (i, row) in diag.iter().enumerate() {
        let r = 1 + i as u64;
        assert_eq!(d[&(r, 2)].value, row["quantity"]);
        assert_eq!(d[&(r, 7)].value, row["verdict"]);
    }
    // summary.json's per-cycle energies [J] are the Cycles sheet's [kJ] of the series with
    // the accumulator, in order.
    let c = sheet(&book, cycles);
    let with_rows: Vec<u64> = (1..)
        .take_while(|row| c.contains_key(&(*row, 0)))
        .filter(|row| c[&(*row, 1)].value == "accumulator=on")
        .collect();
    let energy = summary["energy"].as_array().expect("energy");
    assert_eq!(with_rows.len(), energy.len());
    for (row, en) in with_rows.iter().zip(energy) {
        for (col, key) in [
            (18, "lift_j"),
            (19, "stored_j"),
            (20, "returned_j"),
            (21, "delivered_j"),
        ] {
            let Some(j) = en[key].as_f64() else {
                // Not measured (a first cycle has no lowering before it): an empty cell.
                assert!(en[key].is_null() && !c.contains_key(&(*row, col)), "{key}");
                continue;
            };
            let kj = c[&(*row, col)].value.as_f64().expect("kJ");
            assert!(
                (kj * 1e3 - j).abs() <= 1e-9 * j.abs().max(1.0),
                "{key}: {kj} kJ, {j} J"
            );
        }
    }
    // Russian: Excel's Russian names.
    let s1 = sheet(&book, t1);
    assert_eq!(text(s1, (3, 0)), "Среднее");
    assert_eq!(text(s1, (2, 1)), "Без аккумулятора");
    assert_eq!(text(s1, (3, 3)), "МПа");
    let s2 = sheet(&book, t2);
    assert_eq!(text(s2, (2, 0)), "ВЫВОД ИТОГОВ");
    assert_eq!(text(s2, (4, 0)), "Регрессионная статистика");
    assert_eq!(text(s2, (17, 4)), "P-Значение");
    assert_eq!(text(s2, (19, 0)), "Переменная X 1");
}

#[test]
fn an_existing_workbook_is_refused_without_force_and_left_byte_for_byte() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = common::record_two_cycles(dir.path(), "with.mcap");
    let rec = rec.to_str().expect("UTF-8");
    let xlsx = dir.path().join("lab.xlsx");
    let xlsx_arg = xlsx.to_str().expect("UTF-8");
    std::fs::write(&xlsx, b"yesterday's workbook").expect("written");
    let (code, _, err) = hydrobench(&["analyse", rec, "--xlsx", xlsx_arg]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!(
            "{xlsx_arg} exists: refusing to overwrite it (--force overwrites it)"
        )),
        "{err}"
    );
    assert_eq!(std::fs::read(&xlsx).expect("kept"), b"yesterday's workbook");
    // The report refuses it before any work: no report folder.
    let out = dir.path().join("report");
    let (code, _, err) = hydrobench(&[
        "report",
        rec,
        "--out",
        out.to_str().expect("UTF-8"),
        "--xlsx",
        xlsx_arg,
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("exists: refusing to overwrite it"), "{err}");
    assert!(!out.exists(), "nothing written");
    assert_eq!(std::fs::read(&xlsx).expect("kept"), b"yesterday's workbook");
    // --force replaces it with the workbook.
    let (code, _, err) = hydrobench(&["analyse", rec, "--xlsx", xlsx_arg, "--force"]);
    assert_eq!(code, 0, "{err}");
    let book = read_workbook(&xlsx);
    assert_eq!(book[0].0, "Table 1");
}

#[test]
fn a_workbook_name_or_folder_that_cannot_be_one_is_refused_before_the_analysis() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = common::record_two_cycles(dir.path(), "with.mcap");
    let rec = rec.to_str().expect("UTF-8");
    let csv = dir.path().join("lab.csv");
    let (code, out, err) = hydrobench(&["analyse", rec, "--xlsx", csv.to_str().expect("UTF-8")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("lab.csv: an Excel workbook's name must end in .xlsx"),
        "{err}"
    );
    assert!(!csv.exists());
    assert!(out.is_empty(), "refused before the analysis: {out}");
    let file = dir.path().join("file.txt");
    std::fs::write(&file, b"x").expect("written");
    for below in [dir.path().join("nodir"), file] {
        let xlsx = below.join("lab.xlsx");
        let (code, _, err) = hydrobench(&["analyse", rec, "--xlsx", xlsx.to_str().expect("UTF-8")]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(&format!(
                "lab.xlsx: {} is not a folder (it does not exist, or it is a file)",
                below.display()
            )),
            "{err}"
        );
    }
    // A catalog's trend report has no workbook.
    let lake = dir.path().join("lake");
    std::fs::create_dir(&lake).expect("lake");
    std::fs::write(lake.join("catalog.json"), b"{}").expect("manifest");
    let xlsx = dir.path().join("trends.xlsx");
    let (code, _, err) = hydrobench(&[
        "report",
        lake.to_str().expect("UTF-8"),
        "--out",
        dir.path().join("t").to_str().expect("UTF-8"),
        "--xlsx",
        xlsx.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--xlsx needs recordings"), "{err}");
    assert!(!xlsx.exists());
}

#[test]
fn a_workbook_that_cannot_be_written_names_the_file_and_the_cause() {
    // A full disk, without filling one: the workbook's name links to /dev/full.
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = common::record_two_cycles(dir.path(), "with.mcap");
    let xlsx = dir.path().join("full.xlsx");
    std::os::unix::fs::symlink("/dev/full", &xlsx).expect("symlink");
    let (code, _, err) = hydrobench(&[
        "analyse",
        rec.to_str().expect("UTF-8"),
        "--xlsx",
        xlsx.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!(
            "writing {}: No space left on device",
            xlsx.display()
        )),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
