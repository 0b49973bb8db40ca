//! Opens the report in Debian's headless Chromium (Selenium + chromedriver, see
//! `browser_check.py`): every image loads, the tables are there, the hostile note in the
//! metadata shows as text and no script runs. Fails (does not skip) when Python, Selenium,
//! chromium or chromedriver is missing, saying what to install.
//!
//! Python: env `HYDROBENCH_PYTHON`, else `<workspace>/.venv/bin/python`.

mod common;

use std::path::PathBuf;
use std::process::Command;

use hydrobench_reports::{Lang, write_report};

fn python() -> PathBuf {
    match std::env::var_os("HYDROBENCH_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"),
    }
}

#[test]
fn report_opens_in_headless_chromium_with_all_images_and_no_script() {
    let py = python();
    assert!(
        py.exists(),
        "Python not found at {}: set HYDROBENCH_PYTHON or create the workspace venv \
         (python3 -m venv .venv && .venv/bin/pip install selenium)",
        py.display()
    );
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/browser_check.py");
    for lang in [Lang::Ru, Lang::En] {
        let dir = tempfile::tempdir().expect("tempdir");
        let input = dir.path().join("run.mcap");
        std::fs::write(&input, b"abc").expect("fixture input");
        let report = common::sample_report(lang, &input);
        let index = write_report(&dir.path().join("report"), &report).expect("write report");
        let out = Command::new(&py)
            .arg(&script)
            .arg(&index)
            .arg(report.figures.len().to_string())
            .arg(common::HOSTILE_NOTE)
            .output()
            .unwrap_or_else(|e| panic!("running {} failed: {e}", py.display()));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "browser check ({lang}) failed with {}:\n{stdout}\n{stderr}",
            out.status
        );
        println!("{lang}: {stdout}");
    }
}
