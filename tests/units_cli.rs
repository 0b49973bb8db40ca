//! `--units bar|MPa|psi`: the printed pressures in the lab's unit, by hand from the MPa
//! the analysis computes (1 MPa = 10 bar; 1 psi = 6894.757293168 Pa, so 1 MPa =
//! 145.0377377 psi), while `--json` stays in MPa.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

fn hydrobench(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(args)
        .output()
        .expect("the hydrobench binary runs");
    String::from_utf8(common::succeeded(&out).to_vec()).expect("UTF-8")
}

/// A two-cycle recording in `dir` and its per-cycle peaks as `analyse --json` gives them
/// [MPa].
fn recorded_peaks(dir: &Path) -> (PathBuf, Vec<f64>) {
    let rec = common::record_two_cycles(dir, "run.mcap");
    let json: serde_json::Value = serde_json::from_str(&hydrobench(&[
        "analyse",
        rec.to_str().expect("UTF-8"),
        "--json",
    ]))
    .expect("JSON");
    let peaks = json["runs"][0]["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .map(|c| c["peak_piston_mpa"].as_f64().expect("peak"))
        .collect();
    (rec, peaks)
}

/// The cycle table's column `name` (by its header) and the Table 1 row `row`.
fn printed(text: &str, name: &str, row: &str) -> (Vec<f64>, f64) {
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .find(|l| l.starts_with("run  cycle"))
        .expect("cycle table")
        .split("  ")
        .collect();
    let col = header.iter().position(|h| *h == name).expect(name);
    let cells: Vec<f64> = lines
        .by_ref()
        .take_while(|l| !l.is_empty())
        .map(|l| {
            l.split("  ")
                .nth(col)
                .expect("cell")
                .parse()
                .expect("number")
        })
        .collect();
    let stat = text
        .lines()
        .find(|l| l.starts_with(row))
        .expect(row)
        .split_whitespace()
        .last()
        .expect("value")
        .parse()
        .expect("number");
    (cells, stat)
}

#[test]
fn analyse_prints_pressures_in_the_unit_asked_for() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, peaks) = recorded_peaks(dir.path());
    let rec = rec.to_str().expect("UTF-8");
    assert_eq!(peaks.len(), 2);
    // Table 1's sample variance of two peaks: (a - b)^2 / 2 in MPa^2
    let var_mpa = (peaks[0] - peaks[1]).powi(2) / 2.0;
    for (unit, column, per_mpa) in [
        ("MPa", "peak_mpa", 1.0),
        ("bar", "peak_bar", 10.0),
        ("psi", "peak_psi", 1e6 / 6894.757293168),
    ] {
        let text = hydrobench(&["analyse", rec, "--units", unit]);
        assert!(
            text.contains(&format!("Table 1: peak piston-side pressure [{unit}]")),
            "{text}"
        );
        let (cells, var) = printed(&text, column, "Sample Variance");
        for (got, mpa) in cells.iter().zip(&peaks) {
            // 7 significant digits printed
            assert!(
                (got / (mpa * per_mpa) - 1.0).abs() < 1e-6,
                "{unit}: {got} vs {mpa}"
            );
        }
        // a variance carries the unit squared
        assert!(
            (var / (var_mpa * per_mpa * per_mpa) - 1.0).abs() < 1e-5,
            "{unit}: variance {var}, {var_mpa} MPa^2"
        );
    }
    // 1 MPa = 145.0377377 psi (the factor above, by hand: 1e6 / 6894.757293168)
    assert!((1e6_f64 / 6894.757293168 - 145.037_737_7).abs() < 1e-7);
}

#[test]
fn report_tables_and_figures_follow_the_unit() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (rec, peaks) = recorded_peaks(dir.path());
    let rec = rec.to_str().expect("UTF-8");
    for (unit, per_mpa) in [("psi", 1e6 / 6894.757293168), ("bar", 10.0)] {
        let out = dir.path().join(unit);
        hydrobench(&[
            "report",
            rec,
            "--out",
            out.to_str().expect("UTF-8"),
            "--units",
            unit,
        ]);
        let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
        // the peaks table: its header and each cycle's peak to 3 decimals, in the unit
        assert!(html.contains(&format!("peak, {unit}</th>")), "{unit}");
        for (i, p) in peaks.iter().enumerate() {
            let cell = format!(
                "<tr><th>{}</th><td class=\"num\">{:.3}</td>",
                i + 1,
                p * per_mpa
            );
            assert!(html.contains(&cell), "{cell} not in the {unit} report");
        }
        // the residuals' columns and the figures' axes say the unit (the figure of the run
        // is drawn: its PNG differs from the MPa one's)
        assert!(html.contains(&format!("<th>RMS, {unit}</th>")), "{unit}");
        assert!(!html.contains("<th>RMS, MPa</th>"), "{unit}");
    }
    let mpa = dir.path().join("mpa");
    hydrobench(&["report", rec, "--out", mpa.to_str().expect("UTF-8")]);
    let fig = |d: &str| std::fs::read(dir.path().join(d).join("figure-1.png")).expect("figure");
    assert_ne!(
        fig("bar"),
        fig("mpa"),
        "the run's figure is drawn in the unit"
    );
    // summary.json stays in MPa
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("bar").join("summary.json")).expect("summary"),
    )
    .expect("JSON");
    let first = summary["cycles"][0]["peak_mpa"].as_f64().expect("peak_mpa");
    assert!((first - peaks[0]).abs() < 1e-12, "{first}");
}

#[test]
fn an_unknown_unit_is_refused_with_the_choices() {
    for args in [
        &["analyse", "x.mcap"][..],
        &["report", "x.mcap", "--out", "unused"][..],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
            .args(args)
            .args(["--units", "kPa"])
            .output()
            .expect("the hydrobench binary runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("invalid value 'kPa' for '--units <UNITS>'")
                && err.contains("[possible values: bar, MPa, psi]"),
            "{err}"
        );
    }
}
