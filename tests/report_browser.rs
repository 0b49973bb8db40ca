//! `hydrobench report` on real recordings whose run metadata carries hostile text, opened in
//! Debian's headless Chromium (reports/tests/browser_check.py, Selenium + chromedriver):
//! every image loads, the tables are there, the hostile note shows as text, no script runs.
//! Fails (does not skip) when Python, Selenium or Chromium is missing: `bash tests/run`
//! installs them.

use std::path::PathBuf;
use std::process::Command;

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};

const HOSTILE_NOTE: &str = "<script>alert('note')</script><img src=x onerror=alert(1)>";

fn python() -> PathBuf {
    std::env::var_os("HYDROBENCH_PYTHON").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
        PathBuf::from,
    )
}

#[test]
fn report_of_recordings_with_a_hostile_note_is_inert_in_chromium() {
    let dir = tempfile::tempdir().expect("temp dir");
    let runs = dir.path().join("runs");
    std::fs::create_dir_all(&runs).expect("runs dir");
    let params = Params::lv184a10().expect("params");
    let mut bench = Scenario::bench_series().expect("scenario");
    bench.cycles = 3;
    bench.loads_kg.truncate(3);
    for accumulator in [false, true] {
        let sim =
            scenario::run(&params, &bench, accumulator, SolverChoice::default()).expect("simulate");
        let options = VirtualStandOptions::default();
        let mut meta = virtual_stand::run_metadata(&bench, accumulator, &options);
        meta.insert(key::NOTES.into(), HOSTILE_NOTE.into());
        meta.insert(key::OPERATOR.into(), "<b>bold</b> & \"quoted\"".into());
        let path = runs.join(format!("run-{accumulator}.mcap"));
        virtual_stand::record_run(&sim.trace, &options, meta, &path, None).expect("record");
    }
    let out = dir.path().join("report");
    let o = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(["report", "--lang", "ru", "--out"])
        .arg(&out)
        .arg(&runs)
        .output()
        .expect("runs");
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
    assert!(!html.contains(HOSTILE_NOTE), "the note must be escaped");
    let figures = std::fs::read_dir(&out)
        .expect("out dir")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert!(figures >= 8, "{figures} figures");

    let py = python();
    assert!(
        py.exists(),
        "Python not found at {}: run `bash tests/run` (it creates the venv)",
        py.display()
    );
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("reports/tests/browser_check.py");
    let check = Command::new(&py)
        .arg(&script)
        .arg(out.join("index.html"))
        .arg(figures.to_string())
        .arg(HOSTILE_NOTE)
        .output()
        .expect("browser check runs");
    assert!(
        check.status.success(),
        "browser check failed:\n{}\n{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
}
