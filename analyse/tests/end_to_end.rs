//! Simulate -> record -> analyse: the model's bench series goes through the virtual stand
//! (frames encoded from the DBC, the recorder's own sink) into MCAP files, and the analysis
//! must find the series' cycles and the peaks the simulated trace contains.

use std::collections::BTreeMap;

use hydrobench_acquire::virtual_stand::{VirtualStandOptions, record_run, run_metadata};
use hydrobench_analyse::analysis::{Options, analyse_runs};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};
use hydrobench_model::trace::P_PISTON_MPA;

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
        &Options::new(vec!["accumulator".into()])?,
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
    assert_eq!(cmp.without, "accumulator=off");
    assert!(cmp.peaks.ratio_of_means > 1.0, "{:?}", cmp.peaks);
    Ok(())
}
