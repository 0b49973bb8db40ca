//! The model replayed on recorded cycles for `hydrobench check` and the report: the fit's
//! nuisance parameters (loads, start values, valve delay) fitted, the parameters as given.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::scenario::{self, Output, RunOptions, SolverChoice};
use crate::trace::Trace;

use super::{FitCycle, FitOptions, fit};

/// The model replayed on recorded cycles for a check: each cycle simulated from its own
/// state and valve command at all its recorded times, with its load and start pressures
/// and the valve delay fitted (the only unknowns; the parameters stay as given).
#[derive(Debug, Clone)]
pub struct Replay {
    /// Simulated rows of all cycles in order, at the recorded times (shared schema, the
    /// states' columns [`crate::trace::STATE_COLUMNS`]: the comparison needs the pressures).
    pub trace: Trace,
    /// The fitted load of each cycle \[kg\].
    pub loads_kg: Vec<f64>,
    /// The fitted valve delay \[s\].
    pub valve_delay_s: f64,
}

/// Replays `cycles` with `params` (see [`Replay`]): fits the loads and start pressures of
/// the cycles (no free parameters), then simulates each cycle at its recorded sample times.
pub fn replay(params: &Params, cycles: &[FitCycle], solver: SolverChoice) -> Result<Replay> {
    let options = FitOptions {
        solver,
        ..FitOptions::new(&[])
    };
    let report = fit(params, cycles, &options, &mut |_| {})?;
    let loads: Vec<f64> = report.loads.iter().map(|l| l.estimate).collect();
    let runs: Vec<Trace> = cycles
        .par_iter()
        .zip(&report.initial_states)
        .map(|(c, initial)| {
            let delay = report.valve_delay.estimate;
            let valve: Vec<(f64, f64)> = c.valve.iter().map(|&(t, u)| (t + delay, u)).collect();
            scenario::simulate_inputs_at(
                params,
                initial,
                &valve,
                &c.t_s,
                &RunOptions::new(c.accumulator)
                    .solver(solver)
                    .output(Output::StatesWithoutEnergies),
            )
            .map(|r| r.trace)
            .map_err(|e| Error::FitCycle {
                label: c.label.clone(),
                source: Box::new(e),
            })
        })
        .collect::<Result<_>>()?;
    Ok(Replay {
        trace: concat(&runs),
        loads_kg: loads,
        valve_delay_s: report.valve_delay.estimate,
    })
}

/// Rows of several traces with the same columns, one after the other.
fn concat(traces: &[Trace]) -> Trace {
    let Some(first) = traces.first() else {
        return Trace::default();
    };
    let names: Vec<String> = first.columns().map(|(n, _)| n.to_owned()).collect();
    let t: Vec<f64> = traces
        .iter()
        .flat_map(|t| t.t_s().iter().copied())
        .collect();
    let mut out = Trace::new(t);
    for name in names.iter().skip(1) {
        let col: Vec<f64> = traces
            .iter()
            .flat_map(|t| {
                let n = t.len();
                t.column(name)
                    .map(|c| c.to_vec())
                    .unwrap_or_else(|| vec![f64::NAN; n])
            })
            .collect();
        out.set_column(name, col);
    }
    out
}
