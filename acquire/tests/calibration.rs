//! Calibration and tare through `hydrobench-acquire`: a `[calibration.p_piston]` of
//! stand.toml is applied to the decoded values and recorded in the run metadata while the
//! raw frames keep the transmitter's value; `sim --tare` writes a `tare` record, `info`
//! prints both; a tare on a signal that is not still is refused (exit 2) and leaves no file;
//! a bad `[calibration]` is a stand.toml error naming the key (exit 2).

mod common;

use std::path::Path;

use common::bin;
use hydrobench_acquire::decode::{Decoder, SampleStatus};
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::stand::{Role, StandConfig};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn run(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = bin()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const CALIBRATION: &str = "\n[calibration.p_piston]\nserial = \"S20-1A2B3C\"\ncalibration_date = \"2026-11-03\"\ngain = 1.002\noffset = -0.013\n";

#[test]
fn a_calibration_is_applied_recorded_and_the_raw_value_stays_recoverable() -> TestResult {
    let dir = tempfile::tempdir()?;
    let stand = dir.path().join("stand.toml");
    std::fs::write(
        &stand,
        format!("{}{CALIBRATION}", hydrobench_acquire::STAND_TOML),
    )?;
    let (code, _, err) = run(
        &[
            "sim",
            "--out",
            "cal.mcap",
            "--cycles",
            "1",
            "--stand",
            "stand.toml",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let rec = Recording::open(dir.path().join("cal.mcap"))?;
    let run_meta = &rec.metadata["run"];
    assert_eq!(run_meta["calibration.p_piston.serial"], "S20-1A2B3C");
    assert_eq!(
        run_meta["calibration.p_piston.calibration_date"],
        "2026-11-03"
    );
    assert_eq!(
        run_meta["calibration.p_piston.conversion"],
        "linear: out = 1.002 * in + -0.013 MPa"
    );
    // The recording's decoder (its own stand.toml) calibrates; the plain stand.toml gives
    // the transmitter's value from the same raw frames: calibrated = 1.002 * raw - 0.013.
    let calibrated = rec.decoder()?;
    let plain = Decoder::new(
        hydrobench_acquire::STAND_DBC,
        &StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?,
    )?;
    let piston = |d: &Decoder, f| {
        let mut v = None;
        d.decode(f, &mut |s| {
            if s.role == Some(Role::PPiston) && s.status == SampleStatus::Valid {
                v = Some(s.value);
            }
        });
        v
    };
    let mut checked = 0;
    for f in rec.frames.iter().step_by(97) {
        if let (Some(c), Some(p)) = (piston(&calibrated, f), piston(&plain, f)) {
            assert!((c - (1.002 * p - 0.013)).abs() < 1e-9, "{c} vs {p}");
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked}");
    let (code, out, err) = run(&["info", "cal.mcap"], dir.path());
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains(
            "calibration:\n  p_piston       serial S20-1A2B3C, calibrated 2026-11-03, linear: out = 1.002 * in + -0.013 MPa\n"
        ),
        "{out}"
    );
    Ok(())
}

#[test]
fn sim_tare_is_recorded_and_shown_by_info() -> TestResult {
    let dir = tempfile::tempdir()?;
    let (code, _, err) = run(
        &[
            "sim",
            "--out",
            "t.mcap",
            "--cycles",
            "1",
            "--sensor-offset",
            "p_piston=0.15",
            "--pre-run-ms",
            "2500",
            "--tare",
            "p_piston",
            "--tare-ms",
            "1500",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let rec = Recording::open(dir.path().join("t.mcap"))?;
    let tare = &rec.metadata["tare"];
    assert_eq!(tare["tare.window_ms"], "1500");
    assert_eq!(tare["tare.p_piston_mpa.samples"], "1500");
    let zero: f64 = tare["tare.p_piston_mpa"].parse()?;
    // 1500 samples with the default 0.02 MPa noise: 5 SD / sqrt(n) = 0.0026 MPa
    assert!((zero - 0.15).abs() < 0.0026, "{zero}");
    assert_eq!(rec.metadata["run"]["sensor_offset.p_piston"], "0.15");
    assert_eq!(rec.metadata["run"]["pre_run_ms"], "2500");
    let (code, out, err) = run(&["info", "t.mcap"], dir.path());
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("tare (first 1500 ms, subtracted by the analysis")
            && out.contains(&format!(
                "  p_piston       {zero:.4} MPa (1500 samples, SD 0.0"
            )),
        "{out}"
    );
    Ok(())
}

#[test]
fn a_tare_of_a_signal_that_is_not_still_is_refused_and_leaves_no_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    // no depressurised start: the bench run's pressures move by MPa in the window
    let (code, _, err) = run(
        &[
            "sim",
            "--out",
            "moving.mcap",
            "--cycles",
            "1",
            "--tare",
            "p_piston,p_rod",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("error: tare refused: p_piston is not still: SD ")
            && err.contains("limit 0.05 MPa")
            && err.contains("nothing is kept: moving.mcap removed"),
        "{err}"
    );
    assert!(!dir.path().join("moving.mcap").exists());
    // a window longer than the run: the recording ends inside it
    let (code, _, err) = run(
        &[
            "sim",
            "--out",
            "short.mcap",
            "--cycles",
            "1",
            "--pre-run-ms",
            "500",
            "--tare",
            "p_rod",
            "--tare-ms",
            "100000000",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("ended inside the 100000000 ms tare window"),
        "{err}"
    );
    assert!(!dir.path().join("short.mcap").exists());
    // a role that is no pressure
    let (code, _, err) = run(
        &["sim", "--out", "phi.mcap", "--cycles", "1", "--tare", "phi"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("phi is not a pressure"), "{err}");
    Ok(())
}

#[test]
fn a_bad_calibration_is_a_stand_error_naming_the_key() -> TestResult {
    let dir = tempfile::tempdir()?;
    for (section, needle) in [
        (
            CALIBRATION.replace("gain = 1.002", "gain = 0"),
            "stand.toml: [calibration.p_piston] gain = 0: expected a finite number, not 0",
        ),
        (
            CALIBRATION.replace(
                "gain = 1.002\noffset = -0.013",
                "table = [[0, 0], [10, 10], [5, 20]]",
            ),
            "[calibration.p_piston] table is not monotonic at point 3",
        ),
        (
            CALIBRATION.replace("p_piston", "p_tank"),
            "[calibration.p_tank] unknown role",
        ),
    ] {
        std::fs::write(
            dir.path().join("bad.toml"),
            format!("{}{section}", hydrobench_acquire::STAND_TOML),
        )?;
        let (code, _, err) = run(
            &[
                "sim", "--out", "x.mcap", "--cycles", "1", "--stand", "bad.toml",
            ],
            dir.path(),
        );
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("stand file bad.toml") && err.contains(needle),
            "{err}"
        );
        assert!(!dir.path().join("x.mcap").exists());
    }
    Ok(())
}

#[test]
fn import_tare_goes_into_every_file_of_a_rotation() -> TestResult {
    let dir = tempfile::tempdir()?;
    let (code, _, err) = run(
        &[
            "sim",
            "--candump",
            "run.log",
            "--cycles",
            "1",
            "--sensor-offset",
            "p_rod=0.1",
            "--pre-run-ms",
            "2500",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(
        &[
            "import",
            "run.log",
            "--out",
            "r.mcap",
            "--rotate-duration",
            "5s",
            "--tare",
            "p_rod",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let mut files: Vec<_> = std::fs::read_dir(dir.path())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    let zeros: Vec<String> = files
        .iter()
        .map(|f| {
            Recording::open(f).expect("a rotated file").metadata["tare"]["tare.p_rod_mpa"].clone()
        })
        .collect();
    // the same record in each: 2000 samples with 0.02 MPa noise, within 5 SD / sqrt(n) =
    // 0.0022 of the 0.1 MPa zero error
    assert!(zeros.iter().all(|z| *z == zeros[0]), "{zeros:?}");
    let zero: f64 = zeros[0].parse()?;
    assert!((zero - 0.1).abs() < 0.0022, "{zero}");
    // refused (the window is the bench run, not a depressurised start): every file removed
    let (code, _, err) = run(
        &[
            "import",
            "run.log",
            "--out",
            "bad.mcap",
            "--rotate-duration",
            "1s",
            "--tare",
            "p_piston",
            "--tare-ms",
            "4000",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("p_piston is not still") && err.contains("bad-000.mcap, bad-001.mcap"),
        "{err}"
    );
    assert!(!dir.path().join("bad-000.mcap").exists());
    assert!(!dir.path().join("bad-003.mcap").exists());
    // a negative zero error: stand.dbc's pressures are unsigned, so the transmitter clips
    // at 0 and the tare sees a frozen 0 (refused rather than a zero of 0)
    let (code, _, err) = run(
        &[
            "sim",
            "--out",
            "neg.mcap",
            "--cycles",
            "1",
            "--sensor-offset",
            "p_rod=-0.1",
            "--pre-run-ms",
            "2500",
            "--tare",
            "p_rod",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("p_rod does not change at all over 2000 ms (0 MPa in all 2000 samples)"),
        "{err}"
    );
    Ok(())
}
