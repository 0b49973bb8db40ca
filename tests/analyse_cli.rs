//! The `table1` and `table2` commands run as a user runs them (the built binary).

use std::process::Command;

use hydrobench_model::bench::key;

fn hydrobench(args: &[&str]) -> (String, String, bool) {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the hydrobench binary runs");
    (
        String::from_utf8(out.stdout).expect("stdout is UTF-8"),
        String::from_utf8(out.stderr).expect("stderr is UTF-8"),
        out.status.success(),
    )
}

/// The paper's Table 1 peaks (tests/data/README.md).
const FIXTURE: &str = "tests/data/table1-peaks.csv";

/// Table 2 of the fixture: the "with" peaks against the "without" peaks.
const TABLE2: [&str; 6] = [
    "table2",
    FIXTURE,
    "--x",
    "without_accumulator_mpa",
    "--y",
    "with_accumulator_mpa",
];

/// The JSON a command prints with `--json` (it must succeed).
fn json_of(args: &[&str]) -> serde_json::Value {
    let (out, err, ok) = hydrobench(&[args, &["--json"]].concat());
    assert!(ok, "{args:?} --json failed: {err}");
    serde_json::from_str(&out).expect("valid JSON")
}

/// The value cells of the printed row `name` (the last `ncols` whitespace-separated tokens).
fn row<'a>(text: &'a str, name: &str, ncols: usize) -> Vec<&'a str> {
    let line = text
        .lines()
        .find(|l| l.starts_with(name) && l[name.len()..].starts_with("  "))
        .unwrap_or_else(|| panic!("no row {name:?} in\n{text}"));
    let tokens: Vec<&str> = line.split_whitespace().collect();
    tokens[tokens.len() - ncols..].to_vec()
}

fn rounded(cell: &str, decimals: usize) -> String {
    let v: f64 = cell
        .replace(',', ".")
        .parse()
        .unwrap_or_else(|_| panic!("{cell:?} is a number"));
    format!("{v:.decimals$}")
}

/// Every value of the paper's Table 1 at its printed precision, from the fixture
/// (tests/data/README.md). Columns: cycle, without, with. The "without" standard deviation
/// prints 1.0256 (the paper's 1.0255 contradicts its own variance, see the notes).
const PAPER_TABLE1: [(&str, &str, usize, &str, usize, &str); 7] = [
    ("Mean", "Среднее", 3, "17.933", 3, "10.460"),
    (
        "Standard Error",
        "Стандартная ошибка",
        4,
        "0.3092",
        4,
        "0.3199",
    ),
    ("Median", "Медиана", 1, "17.5", 3, "10.235"),
    (
        "Standard Deviation",
        "Стандартное отклонение",
        4,
        "1.0256",
        3,
        "1.061",
    ),
    (
        "Sample Variance",
        "Дисперсия выборки",
        4,
        "1.0518",
        4,
        "1.1259",
    ),
    ("Kurtosis", "Эксцесс", 5, "0.09976", 4, "-0.3240"),
    ("Skewness", "Асимметричность", 5, "0.96401", 4, "0.5128"),
];

#[test]
fn table1_prints_every_value_of_the_papers_table1() {
    let (out, err, ok) = hydrobench(&["table1", FIXTURE]);
    assert!(ok, "table1 failed: {err}");
    for (en, _, dw, without, da, with) in PAPER_TABLE1 {
        let cells = row(&out, en, 3);
        assert_eq!(rounded(cells[1], dw), without, "{en} without accumulator");
        assert_eq!(rounded(cells[2], da), with, "{en} with accumulator");
    }
    assert_eq!(row(&out, "Count", 3), ["11", "11", "11"]);
    assert_eq!(row(&out, "Mode", 3)[1], "n/a", "no peak repeats");
}

#[test]
fn table1_in_russian_uses_the_papers_row_names_and_decimal_comma() {
    let (out, err, ok) = hydrobench(&[
        "table1",
        FIXTURE,
        "--column",
        "without_accumulator_mpa",
        "--column",
        "with_accumulator_mpa",
        "--lang",
        "ru",
    ]);
    assert!(ok, "table1 --lang ru failed: {err}");
    for (_, ru, dw, without, da, with) in PAPER_TABLE1 {
        let cells = row(&out, ru, 2);
        assert!(cells[0].contains(','), "decimal comma in {cells:?}");
        assert_eq!(rounded(cells[0], dw), without, "{ru}");
        assert_eq!(rounded(cells[1], da), with, "{ru}");
    }
}

#[test]
fn table1_json_is_keyed_by_column_with_snake_case_fields() {
    let v = json_of(&["table1", FIXTURE, "--column", "with_accumulator_mpa"]);
    let t = &v["with_accumulator_mpa"];
    assert_eq!(t["count"], 11);
    assert_eq!(t["mode"], serde_json::Value::Null);
    let sd = t["standard_deviation"].as_f64().expect("a number");
    assert_eq!(format!("{sd:.3}"), "1.061");
    for key in [
        "mean",
        "standard_error",
        "median",
        "sample_variance",
        "kurtosis",
        "skewness",
        "range",
        "minimum",
        "maximum",
        "sum",
        "confidence_level_95",
    ] {
        assert!(t[key].is_f64(), "{key} in {t}");
    }
}

/// scipy 1.17.1: `st.linregress(without, with)` -> rvalue 0.9416521562630394,
/// slope 0.9742154877250876 (the fixture's two columns are both sorted, so Spearman is 1).
#[test]
fn table2_json_has_the_regression_of_two_columns() {
    let v = json_of(&TABLE2);
    let r = v["multiple_r"].as_f64().expect("a number");
    assert!((r - 0.9416521562630394).abs() < 1e-12, "{r}");
    let slope = v["slope"].as_f64().expect("a number");
    assert!((slope - 0.9742154877250876).abs() < 1e-12, "{slope}");
    assert_eq!(v["spearman"], 1.0);
    assert_eq!(v["spearman_p"], serde_json::Value::Null);
    assert_eq!(v["observations"], 11);
    assert_eq!(v["x"], "without_accumulator_mpa");
}

#[test]
fn table2_prints_russian_names() {
    let (out, err, ok) = hydrobench(&[&TABLE2[..], &["--lang", "ru"]].concat());
    assert!(ok, "table2 failed: {err}");
    assert_eq!(rounded(row(&out, "R-квадрат", 1)[0], 4), "0.8867");
    assert_eq!(rounded(row(&out, "Коэффициент Пирсона", 1)[0], 4), "0.9417");
    assert_eq!(row(&out, "Коэффициент Спирмена", 1)[0], "1");
}

#[test]
fn table1_of_a_missing_column_names_the_columns_there_are() {
    let (_, err, ok) = hydrobench(&["table1", FIXTURE, "--column", "peak"]);
    assert!(!ok);
    assert!(
        err.contains("\"peak\"") && err.contains("with_accumulator_mpa"),
        "{err}"
    );
}

/// `hydrobench analyse` on a folder of two virtual-stand recordings of the model's bench
/// series (11 cycles each, without and with the accumulator).
#[test]
fn analyse_groups_a_folder_by_accumulator() -> Result<(), Box<dyn std::error::Error>> {
    use hydrobench_model::params::Params;
    use hydrobench_model::scenario::{Scenario, SolverChoice, run};
    use hydrobench_stand::virtual_stand::{VirtualStandOptions, record_run, run_metadata};

    let params = Params::lv184a10()?;
    let scenario = Scenario::bench_series()?;
    let dir = tempfile::tempdir()?;
    let options = VirtualStandOptions::default();
    for accumulator in [false, true] {
        let sim = run(&params, &scenario, accumulator, SolverChoice::default())?;
        let out = dir.path().join(format!("run-{accumulator}.mcap"));
        record_run(
            &sim.trace,
            &options,
            run_metadata(&scenario, accumulator, &options),
            &out,
            None,
        )?;
    }
    let csv = dir.path().join("cycles.csv");
    let folder = dir.path().to_str().ok_or("temp path is UTF-8")?;
    let csv_arg = csv.to_str().ok_or("temp path is UTF-8")?;
    let (out, err, ok) = hydrobench(&[
        "analyse",
        folder,
        "--by",
        key::ACCUMULATOR,
        "--json",
        "--csv",
        csv_arg,
    ]);
    assert!(ok, "analyse failed: {err}");
    let v: serde_json::Value = serde_json::from_str(&out)?;
    let series = v["series"].as_array().ok_or("series is an array")?;
    assert_eq!(series.len(), 2);
    for s in series {
        assert_eq!(s["cycles"], 11, "{s}");
        assert_eq!(s["table1"]["count"], 11);
    }
    assert_eq!(v["comparison"]["without"], "accumulator=off");
    let ratio = v["comparison"]["peaks"]["ratio_of_means"]
        .as_f64()
        .ok_or("ratio is a number")?;
    assert!(ratio > 1.0, "{ratio}");
    let table = std::fs::read_to_string(&csv)?;
    assert_eq!(table.lines().count(), 1 + 22, "header + 22 cycles");
    assert!(table.starts_with("run,series,cycle,"), "{}", &table[..60]);
    Ok(())
}
