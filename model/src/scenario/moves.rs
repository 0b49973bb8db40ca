//! A scenario's run: its moves and bench cycles on one [`Runner`], the load exchanged
//! between cycles, and the summary of every cycle and of the run.

use crate::error::Result;
use crate::params::Params;
use crate::system::{Dynamics, P, PA, PHI};

use super::energy::Energies;
use super::record::Recorder;
use super::runner::Runner;
use super::{
    CycleSummary, Kind, MPA, Run, RunOptions, RunSummary, Scenario, SolverChoice, below_precharge,
};

/// Simulates `scenario` with or without the accumulator, recording every column
/// ([`super::Output::Full`]): shorthand for [`super::run_with`].
pub fn run(
    params: &Params,
    scenario: &Scenario,
    accumulator: bool,
    solver: SolverChoice,
) -> Result<Run> {
    run_with(
        params,
        scenario,
        &RunOptions::new(accumulator).solver(solver),
    )
}

/// Simulates `scenario` as `options` say (accumulator, solver, recorded columns); the
/// summary is the same whatever the columns.
pub fn run_with(params: &Params, scenario: &Scenario, options: &RunOptions) -> Result<Run> {
    let RunOptions {
        accumulator,
        solver,
        output,
    } = *options;
    solver.check()?;
    if accumulator && scenario.p_accumulator_start_mpa * MPA < params.p0 {
        return Err(below_precharge(
            "p_accumulator_start_mpa",
            scenario.p_accumulator_start_mpa,
            params,
        ));
    }
    let mut dynamics = Dynamics::new(params, accumulator);
    let first_load = scenario.loads_kg.first().copied();
    if let Some(m) = first_load {
        dynamics.set_load_mass(m);
    }
    let phi0 = scenario.phi_start_rad;
    let y0 = [
        phi0,
        0.0,
        dynamics.holding_pressure(phi0),
        scenario.p_accumulator_start_mpa * MPA,
    ];
    let mut runner = Runner::new(
        dynamics,
        solver,
        (0.0, y0),
        (scenario.ramp_s, scenario.max_move_s),
        Recorder::new(params, scenario.output_dt_s, None, output, scenario.t_oil_c),
    );
    let lift_u = scenario.valve_lift_pct / 100.0;
    let lower_u = -scenario.valve_lower_pct / 100.0;
    let mut cycles = Vec::new();
    let n_cycles = match scenario.kind {
        Kind::Lift => 1,
        Kind::BenchSeries => scenario.cycles,
    };
    for c in 0..n_cycles {
        let load = scenario.loads_kg.get(c).copied();
        if c > 0 {
            if let Some(m) = load {
                runner.dynamics.set_load_mass(m);
            }
            // Quasi-static load exchange while held: the line takes the new holding pressure.
            runner.y[P] = runner.dynamics.holding_pressure(runner.y[PHI]);
        }
        runner.rec.cycle = (c + 1) as f64;
        let t_start = runner.t;
        let (y_start, z_start) = (runner.y, runner.z);
        let peak_before = runner.rec.peak;
        runner.rec.peak = (f64::NEG_INFINITY, 0.0);
        runner.dwell(scenario.dwell_s)?;
        if scenario.kind == Kind::BenchSeries {
            runner.mov(lower_u, scenario.phi_bottom_rad)?;
            runner.dwell(scenario.dwell_s)?;
        }
        let (y_lift, z_lift) = (runner.y, runner.z);
        let lift_peak_before = runner.rec.peak;
        runner.rec.peak = (f64::NEG_INFINITY, 0.0);
        let lift_time = runner.mov(lift_u, scenario.phi_top_rad)?;
        let lift_peak = runner.rec.peak;
        let lift = Energies::between(&runner.dynamics, &y_lift, &z_lift, &runner.y, &runner.z);
        let rest = match scenario.kind {
            Kind::Lift => (scenario.t_end_s - runner.t).max(scenario.dwell_s),
            Kind::BenchSeries => scenario.dwell_s,
        };
        runner.dwell(rest)?;
        let cycle_peak = highest([lift_peak_before, lift_peak, runner.rec.peak]);
        runner.rec.peak = if cycle_peak.0 > peak_before.0 {
            cycle_peak
        } else {
            peak_before
        };
        cycles.push((
            CycleSummary {
                cycle: c + 1,
                load_kg: load.unwrap_or(f64::NAN),
                t_start_s: t_start,
                peak_pressure_mpa: cycle_peak.0 / MPA,
                peak_lift_mpa: lift_peak.0 / MPA,
                lift_time_s: lift_time,
                p_accumulator_lift_start_mpa: y_lift[PA] / MPA,
                lift,
                cycle_energies: Energies::between(
                    &runner.dynamics,
                    &y_start,
                    &z_start,
                    &runner.y,
                    &runner.z,
                ),
            },
            cycle_peak,
        ));
    }
    let (peak, peak_time) = highest(cycles.iter().map(|(_, p)| *p));
    let mut energies = Energies::default();
    let mut lift_energies = Energies::default();
    let mut max_residual: f64 = 0.0;
    let mut lift_time_sum = 0.0;
    for (c, _) in &cycles {
        energies.add(&c.cycle_energies);
        lift_energies.add(&c.lift);
        // NaN (no energy integrals) must stay NaN: f64::max would drop it.
        let r = c.cycle_energies.balance_residual().abs();
        max_residual = if r.is_nan() { r } else { max_residual.max(r) };
        lift_time_sum += c.lift_time_s;
    }
    let cycles: Vec<CycleSummary> = cycles.into_iter().map(|(c, _)| c).collect();
    let summary = RunSummary {
        accumulator,
        peak_pressure_mpa: peak / MPA,
        peak_time_s: peak_time,
        accumulator_energy_share: lift_energies.accumulator_share(),
        energies,
        lift_energies,
        max_balance_residual: max_residual,
        mean_lift_time_s: lift_time_sum / cycles.len() as f64,
        cycles,
        stats: runner.stats,
    };
    Ok(Run {
        trace: runner.rec.into_trace(),
        summary,
    })
}

/// The highest of (pressure, time) peaks, the first of equal ones; (-inf, 0) for none.
fn highest(peaks: impl IntoIterator<Item = (f64, f64)>) -> (f64, f64) {
    peaks.into_iter().fold(
        (f64::NEG_INFINITY, 0.0),
        |a, b| if b.0 > a.0 { b } else { a },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Output;
    use crate::trace;

    #[test]
    fn states_outputs_record_the_full_runs_states_bit_for_bit() {
        let params = Params::lv184a10().expect("shipped parameters");
        let mut bench = Scenario::bench_series().expect("shipped scenario");
        bench.cycles = 2;
        bench.loads_kg.truncate(2);
        let solve = |output| {
            run_with(&params, &bench, &RunOptions::new(true).output(output)).expect("simulates")
        };
        let full = solve(Output::Full);
        let states = solve(Output::States);
        let bare = solve(Output::StatesWithoutEnergies);
        assert_eq!(full.trace.columns().count(), trace::MODEL_COLUMNS.len());
        for r in [&states, &bare] {
            let names: Vec<&str> = r.trace.columns().map(|(n, _)| n).collect();
            assert_eq!(names, trace::STATE_COLUMNS);
            for name in trace::STATE_COLUMNS {
                assert_eq!(r.trace.column(name), full.trace.column(name), "{name}");
            }
            assert_eq!(r.summary.peak_pressure_mpa, full.summary.peak_pressure_mpa);
            assert_eq!(r.summary.mean_lift_time_s, full.summary.mean_lift_time_s);
            assert_eq!(r.summary.stats.steps, full.summary.stats.steps);
        }
        // States keeps the energy integrals; without them the energies say so (NaN).
        assert_eq!(states.summary.energies, full.summary.energies);
        assert!(full.summary.energies.pump_kj > 0.0);
        assert!(bare.summary.energies.pump_kj.is_nan());
        assert!(bare.summary.accumulator_energy_share.is_nan());
        assert!(bare.summary.max_balance_residual.is_nan());
    }
}
