//! `hydrobench analyse --json-out FILE` (the benchmark harness's machine-readable output) on a
//! virtual-stand recording: the file holds exactly the JSON `--json` prints, and a file that
//! cannot be written is an error naming it (exit 2), not a lost analysis; `analyse` and
//! `report` of a batch with an unreadable file go on with the others and exit 1.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

/// The first two cycles of the bench series with the accumulator, through the virtual stand.
fn record(dir: &Path) -> PathBuf {
    common::record_two_cycles(dir, "with.mcap")
}

fn analyse(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("analyse")
        .args(args)
        .output()
        .expect("the hydrobench binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn json_out_writes_what_json_prints() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path());
    let rec = rec.to_str().expect("UTF-8 path");
    let file = dir.path().join("analysis.json");
    let (code, _, err) = analyse(&[rec, "--json-out", file.to_str().expect("UTF-8")]);
    assert_eq!(code, 0, "{err}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).expect("written")).expect("JSON");
    let (code, printed, err) = analyse(&[rec, "--json"]);
    assert_eq!(code, 0, "{err}");
    let printed: serde_json::Value = serde_json::from_str(&printed).expect("JSON on stdout");
    assert_eq!(written, printed);
    // and it is the analysis of this recording: one run, the bench series' two cycles
    let runs = written["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["name"], rec);
    assert_eq!(runs[0]["cycles"].as_array().expect("cycles").len(), 2);
}

#[test]
fn json_out_that_cannot_be_written_names_the_file_with_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path());
    let target = dir.path().join("nodir").join("analysis.json");
    let (code, _, err) = analyse(&[
        rec.to_str().expect("UTF-8"),
        "--json-out",
        target.to_str().expect("UTF-8"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nodir/analysis.json"), "{err}");
    assert!(err.contains("No such file or directory"), "{err}");
}

#[test]
fn a_batch_with_an_unreadable_file_analyses_the_others_and_exits_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path());
    let png = dir.path().join("photo.png");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").expect("written");
    let (rec, png) = (rec.to_str().expect("UTF-8"), png.to_str().expect("UTF-8"));
    let (code, out, err) = analyse(&[rec, png, "--json"]);
    assert_eq!(code, 1, "{err}");
    assert_eq!(err.matches(png).count(), 1, "the PNG named once: {err}");
    assert!(err.contains("not an MCAP file"), "{err}");
    let a: serde_json::Value = serde_json::from_str(&out).expect("JSON on stdout");
    assert_eq!(a["runs"].as_array().expect("runs").len(), 1);
    assert_eq!(a["runs"][0]["cycles"].as_array().expect("cycles").len(), 2);
    assert_eq!(a["failed"][0][0], png);
}

/// `report` as `analyse`: a batch with a file that cannot be read reports the others (the
/// report is written, its summary holds the good run's cycles), names the bad file once and
/// exits 1 (2 is for a report that cannot be made at all: every file failed).
#[test]
fn a_report_of_a_batch_with_an_unreadable_file_covers_the_others_and_exits_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let rec = record(dir.path());
    let png = dir.path().join("photo.png");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").expect("written");
    let report = dir.path().join("report");
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("report")
        .args([&rec, &png])
        .arg("--out")
        .arg(&report)
        .output()
        .expect("the hydrobench binary runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let png = png.to_str().expect("UTF-8");
    assert_eq!(err.matches(png).count(), 1, "the PNG named once: {err}");
    assert!(err.contains("not an MCAP file"), "{err}");
    assert!(report.join("index.html").is_file(), "the report is written");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("summary.json")).expect("summary"))
            .expect("JSON");
    assert_eq!(
        summary["cycles"].as_array().map(Vec::len),
        Some(2),
        "{summary:#}"
    );
}
