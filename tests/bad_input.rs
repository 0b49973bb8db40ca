//! The bad-input catalogue of docs/bad-input.md for the `hydrobench` commands: one test
//! per row, each asserting the exit code and that the message names the file and the
//! place (key, column). The rows for `hydrobench-acquire` are in
//! acquire/tests/bad_input.rs.

use std::path::Path;
use std::process::Command;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Runs `hydrobench args...` in `dir`; returns (exit code, stderr + stdout).
fn run_in(dir: &Path, args: &[&str]) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .current_dir(dir)
        .args(args)
        .output()?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!text.contains("panicked"), "{args:?} panicked: {text}");
    Ok((o.status.code().ok_or("killed by a signal")?, text))
}

/// Asserts exit `code` and that every `needle` is in the message.
fn expect(got: (i32, String), code: i32, needles: &[&str]) {
    let (c, text) = got;
    assert_eq!(c, code, "exit code; message: {text}");
    for n in needles {
        assert!(text.contains(n), "message lacks {n:?}: {text}");
    }
}

/// Asserts that the message names `file` exactly once (layers of context each adding the
/// path made it three times).
fn names_once(text: &str, file: &str) {
    assert_eq!(
        text.matches(file).count(),
        1,
        "{file:?} not named once: {text}"
    );
}

/// A folder with `name` holding `text`.
fn with_file(name: &str, text: &[u8]) -> Result<tempfile::TempDir, Box<dyn std::error::Error>> {
    let dir = tempfile::tempdir()?;
    std::fs::write(dir.path().join(name), text)?;
    Ok(dir)
}

#[test]
fn table1_of_a_missing_file_names_it() -> TestResult {
    let dir = tempfile::tempdir()?;
    let got = run_in(dir.path(), &["table1", "none.csv"])?;
    names_once(&got.1, "none.csv");
    expect(got, 2, &["reading none.csv", "No such file or directory"]);
    Ok(())
}

const PNG: &[u8] = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";

#[test]
fn analyse_of_a_png_names_it_once_and_is_exit_2() -> TestResult {
    let dir = with_file("photo.png", PNG)?;
    let got = run_in(dir.path(), &["analyse", "photo.png"])?;
    names_once(&got.1, "photo.png");
    expect(
        got,
        2,
        &[
            "error: recording: photo.png: not an MCAP file: starts with [89, 50, 4E, 47",
            "no recording could be read (1 failed)",
        ],
    );
    Ok(())
}

#[test]
fn analyse_of_a_missing_recording_names_it_once() -> TestResult {
    let dir = tempfile::tempdir()?;
    let got = run_in(dir.path(), &["analyse", "none.mcap"])?;
    names_once(&got.1, "none.mcap");
    expect(
        got,
        2,
        &["error: reading none.mcap: No such file or directory"],
    );
    Ok(())
}

#[test]
fn report_of_a_png_names_it_once_and_is_exit_2() -> TestResult {
    let dir = with_file("photo.png", PNG)?;
    let got = run_in(dir.path(), &["report", "photo.png", "--out", "rep"])?;
    names_once(&got.1, "photo.png");
    expect(
        got,
        2,
        &["no recording could be read: recording: photo.png: not an MCAP file"],
    );
    assert!(
        !dir.path().join("rep").exists(),
        "no report without a recording"
    );
    Ok(())
}

#[test]
fn table1_of_an_empty_csv_names_it() -> TestResult {
    let dir = with_file("empty.csv", b"")?;
    let got = run_in(dir.path(), &["table1", "empty.csv"])?;
    expect(got, 2, &["reading empty.csv", "empty CSV"]);
    Ok(())
}

#[test]
fn table1_of_a_png_names_the_extension() -> TestResult {
    let dir = with_file("photo.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR")?;
    let got = run_in(dir.path(), &["table1", "photo.png"])?;
    expect(
        got,
        2,
        &[
            "reading photo.png",
            "unsupported table file extension \"png\"",
        ],
    );
    Ok(())
}

#[test]
fn table1_non_numeric_cell_names_the_column() -> TestResult {
    let dir = with_file("text.csv", b"a,b\n1,2\n3,x\n5,6\n")?;
    let got = run_in(dir.path(), &["table1", "text.csv", "--column", "b"])?;
    expect(
        got,
        2,
        &["reading text.csv", "column \"b\" is not numeric (type str)"],
    );
    Ok(())
}

#[test]
fn table1_unknown_column_lists_the_columns() -> TestResult {
    let dir = with_file("two.csv", b"a,b\n1,2\n2,3\n")?;
    let got = run_in(dir.path(), &["table1", "two.csv", "--column", "c"])?;
    expect(
        got,
        2,
        &[
            "reading two.csv",
            "no column \"c\"; the table has [\"a\", \"b\"]",
        ],
    );
    Ok(())
}

#[test]
fn table1_of_one_row_leaves_the_undefined_statistics_empty() -> TestResult {
    // n = 1: the mean is the value; the standard deviation (n - 1 in the denominator)
    // and Excel's KURT (n >= 4) are undefined, shown as n/a (Excel: #DIV/0!).
    let dir = with_file("one.csv", b"a\n7.5\n")?;
    let got = run_in(dir.path(), &["table1", "one.csv", "--json"])?;
    let (code, text) = &got;
    assert_eq!(*code, 0, "{text}");
    let v: serde_json::Value = serde_json::from_str(text)?;
    assert_eq!(v["a"]["count"], 1);
    assert_eq!(v["a"]["mean"], 7.5);
    assert!(v["a"]["standard_deviation"].is_null(), "{text}");
    assert!(v["a"]["kurtosis"].is_null(), "{text}");
    Ok(())
}

#[test]
fn table1_blank_cells_are_counted_in_a_warning() -> TestResult {
    let dir = with_file("short.csv", b"a,b\n1,2\n3,\n5,6\n")?;
    let got = run_in(dir.path(), &["table1", "short.csv"])?;
    expect(got, 0, &["warning: column b: 1 blank cells left out"]);
    Ok(())
}

#[test]
fn table2_of_too_few_rows_names_the_columns_and_file() -> TestResult {
    let dir = with_file("two.csv", b"a,b\n1,2\n2,3\n")?;
    let got = run_in(dir.path(), &["table2", "two.csv", "--x", "a", "--y", "b"])?;
    expect(
        got,
        2,
        &[
            "b against a in two.csv",
            "regression needs at least 3 values, found 2",
        ],
    );
    Ok(())
}

#[test]
fn table2_non_numeric_cell_names_the_column() -> TestResult {
    let dir = with_file("text.csv", b"a,b\n1,2\n3,x\n5,6\n")?;
    let got = run_in(dir.path(), &["table2", "text.csv", "--x", "a", "--y", "b"])?;
    expect(got, 2, &["reading text.csv", "column \"b\" is not numeric"]);
    Ok(())
}

/// The repository's parameter file with `from` replaced by `to` (one occurrence).
fn params_with(from: &str, to: &str) -> Vec<u8> {
    let text = hydrobench_model::params::LV184A10_TOML;
    assert!(text.contains(from), "{from:?} not in lv184a10.toml");
    text.replacen(from, to, 1).into_bytes()
}

fn simulate_with(params: &[u8]) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let dir = with_file("p.toml", params)?;
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenarios/paper-lift.toml"
    );
    run_in(
        dir.path(),
        &[
            "simulate",
            "--params",
            "p.toml",
            "--scenario",
            scenario,
            "--out",
            "o.csv",
        ],
    )
}

#[test]
fn params_missing_key_is_named_with_its_unit() -> TestResult {
    let text = String::from_utf8(params_with("", ""))?;
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("V0 "))
        .map(|l| format!("{l}\n"))
        .collect();
    let got = simulate_with(without.as_bytes())?;
    expect(
        got,
        2,
        &[
            "parameters p.toml",
            "parameter \"V0\" is missing (expected unit \"m^3\"",
        ],
    );
    Ok(())
}

#[test]
fn params_negative_volume_is_non_physical() -> TestResult {
    let got = simulate_with(&params_with(
        "V0 = { value = 0.010",
        "V0 = { value = -0.010",
    ))?;
    expect(
        got,
        2,
        &[
            "parameters p.toml",
            "parameter \"V0\" = -0.01: must be positive",
        ],
    );
    Ok(())
}

#[test]
fn params_value_outside_its_bounds_is_named() -> TestResult {
    let got = simulate_with(&params_with("V0 = { value = 0.010", "V0 = { value = 0.030"))?;
    expect(
        got,
        2,
        &["parameter \"V0\" = 0.03: outside its bounds [0.002, 0.02]"],
    );
    Ok(())
}

#[test]
fn params_wrong_unit_is_named() -> TestResult {
    let got = simulate_with(&params_with(
        "V0 = { value = 0.010, unit = \"m^3\"",
        "V0 = { value = 10.0, unit = \"L\"",
    ))?;
    expect(
        got,
        2,
        &["parameter \"V0\" has unit \"L\", expected \"m^3\""],
    );
    Ok(())
}

#[test]
fn params_unknown_key_is_named() -> TestResult {
    let mut text = params_with("", "");
    text.extend_from_slice(
        b"V_0 = { value = 0.01, unit = \"m^3\", min = 0.0, max = 1.0, calibrated = false, source = \"typo\" }\n",
    );
    let got = simulate_with(&text)?;
    expect(got, 2, &["unknown parameter \"V_0\"; known keys are"]);
    Ok(())
}

#[test]
fn params_syntax_error_names_the_line() -> TestResult {
    let got = simulate_with(&params_with("V0 = { value = 0.010,", "V0 = { value = ,"))?;
    let (code, text) = &got;
    assert_eq!(*code, 2, "{text}");
    let line = hydrobench_model::params::LV184A10_TOML
        .lines()
        .position(|l| l.starts_with("V0 "))
        .ok_or("no V0 line")?
        + 1;
    expect(
        got,
        2,
        &[
            "parameters p.toml",
            &format!("line {line}"),
            "expected value",
        ],
    );
    Ok(())
}

#[test]
fn params_file_missing_is_named() -> TestResult {
    let dir = tempfile::tempdir()?;
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenarios/paper-lift.toml"
    );
    let got = run_in(
        dir.path(),
        &[
            "simulate",
            "--params",
            "none.toml",
            "--scenario",
            scenario,
            "--out",
            "o.csv",
        ],
    )?;
    names_once(&got.1, "none.toml");
    expect(
        got,
        2,
        &["parameters none.toml: No such file or directory (os error 2)"],
    );
    Ok(())
}

#[test]
fn simulate_into_a_missing_folder_names_the_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenarios/paper-lift.toml"
    );
    let got = run_in(
        dir.path(),
        &[
            "simulate",
            "--scenario",
            scenario,
            "--accumulator",
            "on",
            "--out",
            "nodir/o.csv",
        ],
    )?;
    expect(got, 2, &["writing nodir/o", "No such file or directory"]);
    Ok(())
}

#[test]
fn simulate_below_a_regular_file_names_the_file() -> TestResult {
    let dir = with_file("plain", b"")?;
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/scenarios/paper-lift.toml"
    );
    let got = run_in(
        dir.path(),
        &[
            "simulate",
            "--scenario",
            scenario,
            "--accumulator",
            "on",
            "--out",
            "plain/o.csv",
        ],
    )?;
    expect(got, 2, &["writing plain/o", "Not a directory"]);
    Ok(())
}

#[test]
fn catalog_into_a_lake_of_an_older_schema_names_it_and_writes_nothing() -> TestResult {
    let dir = with_file("photo.mcap", b"\x89PNG\r\n\x1a\n")?;
    std::fs::create_dir_all(dir.path().join("lake"))?;
    let old = br#"{"schema_version": 0, "runs": {}}"#;
    std::fs::write(dir.path().join("lake/catalog.json"), old)?;
    let got = run_in(dir.path(), &["catalog", "photo.mcap", "--out", "lake"])?;
    names_once(&got.1, "lake/catalog.json");
    expect(
        got,
        2,
        &[
            "schema version 0, this hydrobench reads and writes version 1",
            "new folder",
        ],
    );
    assert_eq!(std::fs::read(dir.path().join("lake/catalog.json"))?, old);
    assert!(!dir.path().join("lake/runs").exists());
    Ok(())
}

#[test]
fn catalog_below_a_regular_file_names_the_folder() -> TestResult {
    let dir = with_file("photo.mcap", b"\x89PNG\r\n\x1a\n")?;
    std::fs::write(dir.path().join("file.txt"), b"x")?;
    let got = run_in(
        dir.path(),
        &["catalog", "photo.mcap", "--out", "file.txt/lake"],
    )?;
    expect(got, 2, &["file.txt/lake", "Not a directory"]);
    Ok(())
}

#[test]
fn catalog_into_a_folder_that_is_no_catalog_is_refused() -> TestResult {
    let dir = with_file("photo.mcap", b"\x89PNG\r\n\x1a\n")?;
    let got = run_in(dir.path(), &["catalog", "photo.mcap", "--out", "."])?;
    expect(got, 2, &[".: not a catalog (no catalog.json"]);
    assert!(!dir.path().join("catalog.json").exists());
    Ok(())
}

#[test]
fn catalog_of_a_png_and_a_missing_file_names_both_and_is_exit_1() -> TestResult {
    let dir = with_file("photo.mcap", b"\x89PNG\r\n\x1a\n")?;
    let got = run_in(
        dir.path(),
        &["catalog", "photo.mcap", "none.mcap", "--out", "lake"],
    )?;
    names_once(&got.1, "none.mcap");
    expect(
        got,
        1,
        &[
            "photo.mcap: not an MCAP file",
            "(catalogued as a failed run)",
            "reading none.mcap: No such file or directory",
            "1 added (0 damaged, 1 failed), 0 replaced, 0 unchanged, 1 not catalogued",
        ],
    );
    Ok(())
}

#[test]
fn report_since_needs_a_catalog_and_a_date() -> TestResult {
    let dir = with_file("photo.mcap", b"\x89PNG\r\n\x1a\n")?;
    let got = run_in(
        dir.path(),
        &[
            "report",
            "photo.mcap",
            "--since",
            "2026-12-01",
            "--out",
            "r",
        ],
    )?;
    expect(got, 2, &["--since and --stand need one catalog folder"]);
    run_in(dir.path(), &["catalog", "photo.mcap", "--out", "lake"])?;
    let got = run_in(
        dir.path(),
        &["report", "lake", "--since", "1.12.2026", "--out", "r"],
    )?;
    expect(
        got,
        2,
        &["--since \"1.12.2026\": expected a date YYYY-MM-DD"],
    );
    let got = run_in(dir.path(), &["report", "lake", "--out", "r"])?;
    expect(got, 2, &["lake: no analysed run (1 catalogued, 1 failed)"]);
    Ok(())
}
