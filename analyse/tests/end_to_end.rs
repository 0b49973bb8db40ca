//! Simulate -> record -> analyse: the model's bench series goes through the virtual stand
//! (frames encoded from the DBC, the recorder's own sink) into MCAP files, and the analysis
//! must find the series' cycles and the peaks the simulated trace contains.

use std::collections::BTreeMap;

use hydrobench_analyse::analysis::{Options, analyse_runs};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};
use hydrobench_model::trace::P_PISTON_MPA;
use hydrobench_stand::virtual_stand::{VirtualStandOptions, record_run, run_metadata};

#[test]
fn bench_series_through_mcap_gives_its_cycles_and_peaks() -> Result<(), Box<dyn std::error::Error>>
{
    let params = Params::lv184a10()?;
    let scenario = Scenario::bench_series()?;
    let dir = tempfile::tempdir()?;
    let options = VirtualStandOptions {
        noise: BTreeMap::new(),
        ..VirtualStandOptions::default()
    };
    let mut simulated = Vec::new();
    for accumulator in [false, true] {
        let sim = run(&params, &scenario, accumulator, SolverChoice::default())?;
        let out = dir.path().join(format!("run-{accumulator}.mcap"));
        let meta = run_metadata(&scenario, accumulator, &options);
        record_run(&sim.trace, &options, meta, &out, None)?;
        simulated.push(sim);
    }
    let analysis = analyse_runs(
        &[dir.path().to_path_buf()],
        &Options::new(vec![key::ACCUMULATOR.into()])?,
    )?;
    assert!(analysis.failed.is_empty(), "{:?}", analysis.failed);
    assert_eq!(analysis.runs.len(), 2);
    for (run, sim) in analysis.runs.iter().zip(&simulated) {
        assert_eq!(run.damage, None);
        assert!(run.flagged.is_empty(), "{:?}", run.flagged);
        assert_eq!(
            run.cycles.len(),
            sim.summary.cycles.len(),
            "{}: cycles found at {:?}",
            run.name,
            run.cycles
                .iter()
                .map(|c| c.t_lift_start_s)
                .collect::<Vec<_>>()
        );
        let p = sim.trace.column(P_PISTON_MPA).expect("simulated pressure");
        for (found, expected) in run.cycles.iter().zip(&sim.summary.cycles) {
            // The recorded peak is the simulated trace's at the frame times (DBC resolution
            // 0.001 MPa, frames every few ms): between the lift's peak and the cycle's peak.
            let lo = expected.peak_lift_mpa.min(expected.peak_pressure_mpa) - 0.05;
            let hi = expected.peak_pressure_mpa.max(expected.peak_lift_mpa) + 0.01;
            assert!(
                found.peak_piston_mpa >= lo && found.peak_piston_mpa <= hi,
                "{} cycle {}: peak {} outside [{lo}, {hi}]",
                run.name,
                found.cycle,
                found.peak_piston_mpa
            );
        }
        let max_trace = p.iter().copied().fold(f64::MIN, f64::max);
        let max_found = run
            .cycles
            .iter()
            .map(|c| c.peak_piston_mpa)
            .fold(f64::MIN, f64::max);
        assert!(
            (max_trace - max_found).abs() < 0.05,
            "{max_trace} vs {max_found}"
        );
    }
    let cmp = analysis.comparison.expect("both series present");
    assert_eq!(cmp.without.to_string(), "accumulator=off");
    assert!(cmp.peaks.ratio_of_means > 1.0, "{:?}", cmp.peaks);
    Ok(())
}

/// A sensor fault on the accumulator pressure for 1 s: its samples are flagged, counted and
/// never used (NaN cells, not the last good value); a file cut in half loads with a damage
/// note and keeps the rows before the cut.
#[test]
fn flagged_samples_are_counted_and_a_cut_file_is_reported() -> Result<(), Box<dyn std::error::Error>>
{
    use hydrobench_analyse::load::{LoadOptions, load_recording};
    use hydrobench_can::encode::Marker;
    use hydrobench_can::stand::Role;
    use hydrobench_model::trace::{P_ACCUMULATOR_MPA, PHI_RAD, Trace, VALVE_PCT};
    use hydrobench_stand::virtual_stand::InjectedFault;

    let t: Vec<f64> = (0..4000).map(|i| i as f64 * 0.001).collect();
    let mut trace = Trace::new(t.clone());
    trace.set_column(PHI_RAD, vec![0.3; t.len()]);
    trace.set_column(P_PISTON_MPA, t.iter().map(|x| 8.0 + x).collect());
    trace.set_column(P_ACCUMULATOR_MPA, vec![11.0; t.len()]);
    trace.set_column(VALVE_PCT, vec![0.0; t.len()]);
    let options = VirtualStandOptions {
        noise: BTreeMap::new(),
        faults: vec![InjectedFault {
            role: Role::PAccumulator,
            from_s: 1.0,
            to_s: 2.0,
            marker: Marker::Error,
        }],
        ..VirtualStandOptions::default()
    };
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("fault.mcap");
    record_run(&trace, &options, BTreeMap::new(), &path, None)?;
    let run = load_recording(&path, &LoadOptions::default())?;
    assert_eq!(run.damage, None);
    let flagged = run
        .flagged
        .get(P_ACCUMULATOR_MPA)
        .expect("flagged accumulator samples");
    // 1 s of a 1 ms message: 1000 frames (one either side of the edges at most).
    assert!((999..=1001).contains(&flagged.error), "{flagged:?}");
    let tt = run.trace.t_s();
    let pa = run.trace.column(P_ACCUMULATOR_MPA).expect("column");
    for (ti, v) in tt.iter().zip(pa) {
        if (1.002..1.998).contains(ti) {
            assert!(v.is_nan(), "t = {ti}: flagged sample used as {v}");
        } else if *ti > 0.01 && !(0.998..2.002).contains(ti) {
            assert!((v - 11.0).abs() < 1e-3, "t = {ti}: {v}");
        }
    }
    let bytes = std::fs::read(&path)?;
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2])?;
    let part = load_recording(&cut, &LoadOptions::default())?;
    assert!(part.damage.is_some(), "a cut file must say so");
    assert!(part.trace.len() < run.trace.len());
    Ok(())
}

/// The workspace venv's Python (tests/run creates it), or `HYDROBENCH_PYTHON`.
fn python() -> std::path::PathBuf {
    std::env::var_os("HYDROBENCH_PYTHON").map_or_else(
        || std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.venv/bin/python")),
        std::path::PathBuf::from,
    )
}

#[test]
fn lz4_twin_of_a_stand_recording_analyses_the_same() -> Result<(), Box<dyn std::error::Error>> {
    // one accumulator run recorded by the virtual stand (zstd chunks), rewritten chunk for
    // chunk with lz4 by the official Python writer (acquire/tests/mcap_lz4_twin.py)
    let params = Params::lv184a10()?;
    let scenario = Scenario::bench_series()?;
    let options = VirtualStandOptions::default();
    let sim = run(&params, &scenario, true, SolverChoice::default())?;
    let (zstd, lz4) = (tempfile::tempdir()?, tempfile::tempdir()?);
    let original = zstd.path().join("run.mcap");
    record_run(
        &sim.trace,
        &options,
        run_metadata(&scenario, true, &options),
        &original,
        None,
    )?;
    let twin = lz4.path().join("run.mcap");
    let o = std::process::Command::new(python())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../acquire/tests/mcap_lz4_twin.py"
        ))
        .args([&original, &twin])
        .output()?;
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(&twin)?.windows(3).any(|w| w == b"lz4"));
    let opts = Options::new(vec![key::ACCUMULATOR.into()])?;
    let a = analyse_runs(&[zstd.path().to_path_buf()], &opts)?;
    let b = analyse_runs(&[lz4.path().to_path_buf()], &opts)?;
    assert!(
        a.failed.is_empty() && b.failed.is_empty(),
        "{:?} {:?}",
        a.failed,
        b.failed
    );
    let (a, b) = (&a.runs[0], &b.runs[0]);
    assert_eq!(b.damage, None);
    assert!(!a.cycles.is_empty());
    // every per-cycle figure, the flags and the samples used, to the last bit
    assert_eq!(a.rows, b.rows);
    assert_eq!(format!("{:?}", a.cycles), format!("{:?}", b.cycles));
    assert_eq!(format!("{:?}", a.flagged), format!("{:?}", b.flagged));
    Ok(())
}
