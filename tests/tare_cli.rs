//! The tare end to end: the virtual stand with a known transducer zero error of +0.15 MPa on
//! p_piston and p_rod, recorded with and without `--tare` (the recorder's tare on the
//! sink, as `hydrobench-acquire sim/record --tare` does), analysed by `hydrobench analyse
//! --json`:
//!
//! - run A: no offset; run B: the same seed with the offsets, tared; run C: B without tare;
//! - B's per-cycle peaks and energies equal A's within the tare's own error, C's peaks are
//!   0.15 MPa higher and C's cylinder energy is higher by 0.15 MPa x the lift's swept volume.
//!
//! All three runs start with the same 2.5 s depressurised window (`pre_run_ms`), so their
//! noise is the same draw: the offset changes no random number, and 0.15 MPa is 150 steps of
//! the DBC's 0.001 MPa, so B's and C's decoded pressures are A's plus 0.15 exactly.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use hydrobench_analyse::load::{LoadOptions, load_recording};
use hydrobench_can::stand::Role;
use hydrobench_model::params::Params;
use hydrobench_model::physics;
use hydrobench_model::trace::PHI_RAD;
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
use hydrobench_store::reader::Recording;
use hydrobench_store::tare::TareSpec;

mod common;

const OFFSET_MPA: f64 = 0.15;

const CERTIFICATE: &str = "\n[calibration.p_piston]\nserial = \"S20-1A2B3C\"\ncalibration_date = \"2026-11-03\"\ngain = 1.0\n";

/// Two cycles of the bench series (the paper's model as the plant), through the virtual
/// stand with a 2.5 s depressurised start, `offset` on p_piston and p_rod, and a 2 s tare
/// of both when `tare`.
fn record(dir: &Path, name: &str, offset: f64, tare: bool) -> PathBuf {
    let (bench, trace) = common::two_cycles();
    let mut options = VirtualStandOptions {
        pre_run_ms: 2500,
        ..VirtualStandOptions::default()
    };
    if tare {
        // B's transducer has a certificate (gain 1: the values stay comparable with A's)
        options.stand_toml = format!("{}{CERTIFICATE}", options.stand_toml);
    }
    if offset != 0.0 {
        options.sensor_offset = BTreeMap::from([(Role::PPiston, offset), (Role::PRod, offset)]);
    }
    let spec = TareSpec::parse("p_piston,p_rod", 2000).expect("tare spec");
    let meta = virtual_stand::run_metadata(&bench, true, &options);
    let path = dir.join(name);
    let how = virtual_stand::RecordOptions {
        tare: tare.then_some(spec),
        overwrite: false,
    };
    virtual_stand::record_run_with(&trace, &options, meta, &path, &how, None).expect("records");
    path
}

/// `hydrobench analyse --json` of one recording: its run.
fn analysed(path: &Path) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("analyse")
        .arg(path)
        .arg("--json")
        .output()
        .expect("the hydrobench binary runs");
    let v: serde_json::Value = serde_json::from_slice(common::succeeded(&out)).expect("JSON");
    v["runs"][0].clone()
}

fn per_cycle(run: &serde_json::Value, field: &str) -> Vec<f64> {
    run["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .map(|c| c[field].as_f64().expect(field))
        .collect()
}

#[test]
fn a_tare_removes_a_known_offset_from_the_peaks_and_the_energy() {
    let dir = tempfile::tempdir().expect("temp dir");
    let a = record(dir.path(), "a.mcap", 0.0, false);
    let b = record(dir.path(), "b.mcap", OFFSET_MPA, true);
    let c = record(dir.path(), "c.mcap", OFFSET_MPA, false);
    let (ra, rb, rc) = (analysed(&a), analysed(&b), analysed(&c));

    // the tare record: 2000 samples of 1 kHz, SD of the sensor noise (0.02 MPa)
    let rec = Recording::open(&b).expect("B opens");
    let tare = &rec.metadata["tare"];
    let zero: f64 = tare["tare.p_piston_mpa"].parse().expect("zero");
    let n: f64 = tare["tare.p_piston_mpa.samples"].parse().expect("samples");
    let sd: f64 = tare["tare.p_piston_mpa.sd"].parse().expect("sd");
    assert_eq!(n, 2000.0);
    assert!((sd - 0.02).abs() < 0.002, "SD {sd}");
    // the zero's error is the mean of n noise samples: 5 standard errors, 5 SD / sqrt(n)
    // = 5 * 0.02 / 44.7 = 0.0022 MPa
    let tol = 5.0 * sd / n.sqrt();
    assert!((zero - OFFSET_MPA).abs() < tol, "zero {zero}");
    assert!(!rec.metadata["run"].contains_key("tare.p_piston_mpa"));
    assert!(
        !Recording::open(&c)
            .expect("C")
            .metadata
            .contains_key("tare")
    );

    let (pa, pb, pc) = (
        per_cycle(&ra, "peak_piston_mpa"),
        per_cycle(&rb, "peak_piston_mpa"),
        per_cycle(&rc, "peak_piston_mpa"),
    );
    assert_eq!(pa.len(), 2);
    assert_eq!((pb.len(), pc.len()), (2, 2));
    for i in 0..2 {
        // B = A + 0.15 - zero: the tare subtracted once, exactly
        assert!(
            (pb[i] - (pa[i] + OFFSET_MPA - zero)).abs() < 1e-9,
            "cycle {i}: {} {} {zero}",
            pa[i],
            pb[i]
        );
        assert!(
            (pb[i] - pa[i]).abs() < tol,
            "cycle {i}: {} {}",
            pa[i],
            pb[i]
        );
        // C = A + 0.15: the offset is in every sample, so in the peak
        assert!(
            (pc[i] - pa[i] - OFFSET_MPA).abs() < 1e-9,
            "cycle {i}: {} {}",
            pa[i],
            pc[i]
        );
    }

    // Energy: the cylinder energy of a lift is E = integral p dV with dV = A r(phi) phi' dt
    // (analyse::cycles; r = ds/dphi, s the cylinder length of eq. 3). A constant offset d
    // adds d * integral dV = d * A * (s(phi_end) - s(phi_start)) = d * dV_lift. With d =
    // 0.15 MPa = 1.5e5 Pa and the lift's phi from A's trace at its start and end:
    let params = Params::lv184a10().expect("default parameters");
    let area = physics::piston_area(params.d_c);
    let s = |phi: f64| physics::cylinder_length(params.l, params.b1, params.gamma, phi);
    let trace = load_recording(&a, &LoadOptions::default())
        .expect("A loads")
        .trace;
    let phi_at = |t: f64| {
        let i = trace
            .t_s()
            .iter()
            .position(|&x| x >= t - 1e-9)
            .expect("t in the trace");
        trace.column(PHI_RAD).expect("phi")[i]
    };
    let (ea, eb, ec) = (
        per_cycle(&ra, "cylinder_energy_kj"),
        per_cycle(&rb, "cylinder_energy_kj"),
        per_cycle(&rc, "cylinder_energy_kj"),
    );
    let (t0, t1) = (
        per_cycle(&ra, "t_lift_start_s"),
        per_cycle(&ra, "t_lift_end_s"),
    );
    for i in 0..2 {
        let dv = area * (s(phi_at(t1[i])) - s(phi_at(t0[i])));
        let expected_kj = OFFSET_MPA * 1e6 * dv / 1e3;
        // the analysis integrates the boom rate (a centred difference over 0.1 s) over the lift's
        // samples, not phi's end points: 1 % of the shift covers that (the noise is the same
        // in A and C, so it cancels)
        let shift = ec[i] - ea[i];
        assert!(
            (shift - expected_kj).abs() < 0.01 * expected_kj.abs(),
            "cycle {i}: C - A = {shift} kJ, 0.15 MPa x {dv} m^3 = {expected_kj} kJ"
        );
        // and B is A within the tare's error times the same volume
        assert!(
            (eb[i] - ea[i]).abs() <= tol * 1e6 * dv.abs() / 1e3 * 1.01,
            "cycle {i}: B {} A {}",
            eb[i],
            ea[i]
        );
    }
    // the analysis says it applied the tare: in its text (the zero in the unit asked for:
    // 10 bar per MPa) and in its metadata in the JSON
    let text = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("analyse")
        .arg(&b)
        .args(["--units", "bar"])
        .output()
        .expect("the hydrobench binary runs");
    let text = String::from_utf8_lossy(&text.stdout);
    let head = format!(
        "{}: tare subtracted (zero of the first 2000 ms): p_piston ",
        b.display()
    );
    let printed: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix(&head))
        .and_then(|rest| rest.split(' ').next())
        .unwrap_or_else(|| panic!("{head} not in {text}"))
        .parse()
        .expect("a number");
    // 7 significant digits printed
    assert!(
        (printed / (zero * 10.0) - 1.0).abs() < 1e-6,
        "{printed} vs {zero} MPa"
    );
    assert_eq!(
        rb["metadata"]["tare.applied"], "p_piston_mpa,p_rod_mpa",
        "{}",
        rb["metadata"]
    );
    assert!(rc["metadata"].get("tare.applied").is_none());
}

#[test]
fn the_reports_run_table_shows_the_calibration_and_the_tare() {
    let dir = tempfile::tempdir().expect("temp dir");
    let b = record(dir.path(), "b.mcap", OFFSET_MPA, true);
    let zero: f64 = Recording::open(&b).expect("B").metadata["tare"]["tare.p_piston_mpa"]
        .parse()
        .expect("zero");
    let out = dir.path().join("report");
    let run = Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .arg("report")
        .arg(&b)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("the hydrobench binary runs");
    common::succeeded(&run);
    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
    for row in [
        "<tr><th>calibration.p_piston.serial</th><td>S20-1A2B3C</td></tr>".to_owned(),
        "<tr><th>calibration.p_piston.calibration_date</th><td>2026-11-03</td></tr>".to_owned(),
        "<tr><th>calibration.p_piston.conversion</th><td>linear: out = 1 * in + 0 MPa</td></tr>"
            .to_owned(),
        // the zero to 4 significant digits, as the run table prints long numbers
        format!("<tr><th>tare.p_piston_mpa</th><td>{zero:.4}</td></tr>"),
        "<tr><th>tare.applied</th><td>p_piston_mpa,p_rod_mpa</td></tr>".to_owned(),
        "<tr><th>tare.window_ms</th><td>2000</td></tr>".to_owned(),
    ] {
        assert!(html.contains(&row), "{row} not in the run table");
    }
}
