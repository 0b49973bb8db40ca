//! A design judged on one recorded cycle: the cycle replayed with the design's parameters
//! (its recorded valve command, the load and start state the fit found for it) and measured
//! exactly as `hydrobench analyse` measures a recording ([`crate::cycles::cycles`]: the
//! lift's peak, the accumulator's energy share), so model and stand are read alike.

use hydrobench_model::fit::FitCycle;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{InitialState, Output, RunOptions, SolverChoice, simulate_inputs};
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, PHI_RAD, Trace, VALVE_PCT};
use serde::Serialize;

use crate::cycles::{CycleOptions, EnergyParams, cycles, segment};
use crate::{Error, Result};

/// Share of the baseline's lift angle at which the lift counts as done (the lift time).
pub const LIFT_DONE_SHARE: f64 = 0.95;

/// One recorded cycle as the design replays it.
#[derive(Debug, Clone)]
pub struct DesignCycle {
    /// "run.mcap cycle 3".
    pub label: String,
    /// The fit's start state (load, angle, pressures) of the cycle.
    pub initial: InitialState,
    /// The recorded valve command (t \[s\], u in [-1, 1]) shifted by the fitted valve delay.
    pub valve: Vec<(f64, f64)>,
    /// End of the cycle \[s\].
    pub t_end_s: f64,
    /// True when the cycle follows the previous one of the list in the same recording:
    /// its accumulator starts where the previous cycle's left it.
    pub follows: bool,
}

impl DesignCycle {
    /// The cycle `c` with the fit's start state `initial` and valve delay `delay_s`.
    pub fn new(c: &FitCycle, initial: InitialState, delay_s: f64, follows: bool) -> DesignCycle {
        DesignCycle {
            label: c.label.clone(),
            initial,
            valve: c.valve.iter().map(|&(t, u)| (t + delay_s, u)).collect(),
            t_end_s: c.t_s.last().copied().unwrap_or(initial.t_s),
            follows,
        }
    }
}

/// What one cycle does with one design (engineering units, as the analysis reports them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CycleFigures {
    /// Peak piston-side pressure of the lift and its stop \[MPa\] (the analysis's cycle peak).
    pub peak_mpa: f64,
    /// Energy the accumulator delivered into the line over the lift's cylinder work
    /// (the analysis's `accumulator_share`; 0 without the column).
    pub energy_share: f64,
    /// Highest accumulator pressure over the lowering and the lift \[MPa\].
    pub p_accumulator_max_mpa: f64,
    /// Steady lift pressure (the analysis's median over the middle of the lift) \[MPa\]:
    /// the working pressure the accumulator discharges into; the lowest over the cycles is
    /// the precharge rule's lowest working pressure (the start and stop transients dip
    /// below it for milliseconds, while the valve opens, which the rule does not mean).
    pub p_lift_min_mpa: f64,
    /// Angle the boom covered in the lift \[rad\].
    pub lift_angle_rad: f64,
    /// Time from the lift's start until the boom covered `LIFT_DONE_SHARE` of the target
    /// angle \[s\] (infinite when it never did).
    pub lift_time_s: f64,
}

/// Measures the one lift of `trace` (a cycle: lower, then lift): the last lift found.
/// `target_angle_rad`: the angle the lift time is measured to (`None`: this trace's own
/// lift angle).
pub fn measure(
    trace: &Trace,
    params: &Params,
    target_angle_rad: Option<f64>,
) -> Result<CycleFigures> {
    let opts = CycleOptions::default();
    let segs = segment(trace, &opts)?;
    let found = cycles(trace, &segs, &opts, &EnergyParams::from_params(params))?;
    let c = found.last().ok_or(Error::NoCycle)?;
    let t = trace.t_s();
    let col = |name: &str| {
        trace.column(name).ok_or_else(|| Error::MissingColumn {
            name: name.to_owned(),
            available: trace.columns().map(|(n, _)| n.to_owned()).collect(),
        })
    };
    let phi = col(PHI_RAD)?;
    let a = t.partition_point(|&x| x < c.t_lift_start_s);
    let target = target_angle_rad.unwrap_or(c.angle_range_rad) * LIFT_DONE_SHARE;
    let lift_time_s = (a..t.len())
        .find(|&i| phi[i] - phi[a] >= target)
        .map_or(f64::INFINITY, |i| t[i] - t[a]);
    Ok(CycleFigures {
        peak_mpa: c.peak_piston_mpa,
        energy_share: c.accumulator_share.unwrap_or(0.0),
        p_accumulator_max_mpa: c.peak_accumulator_mpa.unwrap_or(f64::NAN),
        p_lift_min_mpa: c.steady_lift_mpa,
        lift_angle_rad: c.angle_range_rad,
        lift_time_s,
    })
}

/// The valve command at `t`, linear between the samples and held outside them, in % (the
/// trace's `valve_pct`).
fn valve_pct_at(valve: &[(f64, f64)], t: f64) -> f64 {
    let i = valve.partition_point(|&(tv, _)| tv <= t);
    let u = match i {
        0 => valve[0].1,
        i if i == valve.len() => valve[i - 1].1,
        i => {
            let ((ta, ua), (tb, ub)) = (valve[i - 1], valve[i]);
            ua + (ub - ua) * (t - ta) / (tb - ta)
        }
    };
    u * 100.0
}

/// The cycle `c` replayed with `params` (the accumulator connected) and [`measure`]d, with
/// the accumulator pressure at its end \[Pa\].
///
/// The design's accumulator starts the cycle at `start_pa` (where the previous cycle
/// left it), else at the recorded pressure; at its own precharge when that is higher (an
/// accumulator below its precharge is empty: eq. 1 holds for P_A >= P0 only).
pub fn replay(
    params: &Params,
    c: &DesignCycle,
    target_angle_rad: Option<f64>,
    start_pa: Option<f64>,
) -> Result<(CycleFigures, f64)> {
    let mut initial = c.initial;
    initial.p_accumulator_pa = start_pa.unwrap_or(initial.p_accumulator_pa).max(params.p0);
    let run = simulate_inputs(
        params,
        &initial,
        &c.valve,
        c.t_end_s,
        &RunOptions::new(true)
            .solver(SolverChoice::default())
            .output(Output::States),
    )
    .map_err(|e| Error::Design(format!("{}: {e}", c.label)))?;
    let mut trace = run.trace;
    let valve: Vec<f64> = if c.valve.is_empty() {
        vec![0.0; trace.len()]
    } else {
        trace
            .t_s()
            .iter()
            .map(|&t| valve_pct_at(&c.valve, t))
            .collect()
    };
    let end_pa = trace
        .column(P_ACCUMULATOR_MPA)
        .and_then(|c| c.last())
        .map_or(initial.p_accumulator_pa, |v| v * 1e6);
    trace.set_column(VALVE_PCT, valve);
    let figures = measure(&trace, params, target_angle_rad)
        .map_err(|e| Error::Design(format!("{}: the replay: {e}", c.label)))?;
    Ok((figures, end_pa))
}

/// Every cycle of `cycles` replayed with `params` ([`replay`]): the chains of cycles that
/// follow each other (one recording) in parallel, each chain in order, the accumulator
/// carried from one cycle to the next. `targets`: each cycle's target lift angle.
pub fn replay_all(
    params: &Params,
    cycles: &[DesignCycle],
    targets: Option<&[f64]>,
) -> Result<Vec<CycleFigures>> {
    use rayon::prelude::*;
    let mut chains: Vec<std::ops::Range<usize>> = Vec::new();
    for (i, c) in cycles.iter().enumerate() {
        match chains.last_mut() {
            Some(r) if c.follows => r.end = i + 1,
            _ => chains.push(i..i + 1),
        }
    }
    let done: Vec<Vec<CycleFigures>> = chains
        .into_par_iter()
        .map(|r| {
            let mut out = Vec::with_capacity(r.len());
            let mut pa = None;
            for i in r {
                let (f, end) = replay(params, &cycles[i], targets.map(|t| t[i]), pa)?;
                out.push(f);
                pa = Some(end);
            }
            Ok(out)
        })
        .collect::<Result<_>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// The rows of `trace` with `t0 <= t < t1`, every column.
pub fn slice(trace: &Trace, t0: f64, t1: f64) -> Trace {
    let t = trace.t_s();
    let (a, b) = (
        t.partition_point(|&x| x < t0),
        t.partition_point(|&x| x < t1),
    );
    let mut out = Trace::new(t[a..b].to_vec());
    for (name, col) in trace.columns().skip(1) {
        out.set_column(name, col[a..b].to_vec());
    }
    out
}

/// True when `trace` has an accumulator pressure column with a finite value.
pub fn has_accumulator(trace: &Trace) -> bool {
    trace
        .column(P_ACCUMULATOR_MPA)
        .is_some_and(|c| c.iter().any(|v| v.is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::replay_spans;
    use hydrobench_model::fit::{FitOptions, fit};
    use hydrobench_model::scenario::{self, Scenario};

    /// The model's own run of the bench series, cut into cycles, replayed with the
    /// parameters it was made with: each cycle's peak and energy share as the analysis
    /// measures the run itself (an independent path: one continuous simulation against
    /// per-cycle replays from fitted start states, chained through the accumulator).
    #[test]
    fn replays_of_the_models_own_run_give_its_peaks_and_shares() -> Result<()> {
        let params = Params::lv184a10()?;
        let mut bench = Scenario::bench_series()?;
        bench.cycles = 3;
        bench.loads_kg.truncate(3);
        let run = scenario::run(&params, &bench, true, SolverChoice::Adaptive { rtol: 1e-8 })?;
        let trace = run.trace;
        let spans = replay_spans(&trace, &segment(&trace, &CycleOptions::default())?);
        assert_eq!(spans.len(), 3);
        let fit_cycles: Vec<FitCycle> = spans
            .iter()
            .map(|s| FitCycle::from_trace(&trace, s.t_start_s, s.t_end_s, true, "c"))
            .collect::<std::result::Result<_, _>>()?;
        let report = fit(&params, &fit_cycles, &FitOptions::new(&[]), &mut |_| {})?;
        let cycles: Vec<DesignCycle> = fit_cycles
            .iter()
            .zip(&report.initial_states)
            .enumerate()
            .map(|(k, (c, i))| DesignCycle::new(c, *i, report.valve_delay.estimate, k > 0))
            .collect();
        let replayed = replay_all(&params, &cycles, None)?;
        for (s, r) in spans.iter().zip(&replayed) {
            let measured = measure(&slice(&trace, s.t_start_s, s.t_end_s), &params, None)?;
            assert!(
                (r.peak_mpa - measured.peak_mpa).abs() < 0.005,
                "cycle {}: replayed peak {} vs {}",
                s.cycle,
                r.peak_mpa,
                measured.peak_mpa
            );
            assert!(
                (r.energy_share - measured.energy_share).abs() < 0.002,
                "cycle {}: replayed share {} vs {}",
                s.cycle,
                r.energy_share,
                measured.energy_share
            );
        }
        Ok(())
    }
}
