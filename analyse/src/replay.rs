//! Model vs experiment for one recorded run, the one path `hydrobench fit`, `check` and
//! `report` share: the accumulator decision ([`crate::accumulator::decide`]), the run's
//! cycles from its lift / lower / hold segments (computed once per run, by
//! [`crate::cycles::segment`]), each cycle replayed by the model from its own initial state
//! and valve command (`hydrobench_model::fit::replay`), and the comparison
//! ([`crate::compare::compare`]) with the aligned samples for figures.
//!
//! `fit` stops after [`replay_cycles`] and fits the parameters to the cycles; `check` and
//! `report` go on to [`compare_run`].

use std::collections::BTreeSet;

use hydrobench_model::bench::Accumulator;
use hydrobench_model::fit::{FitCycle, replay};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::SolverChoice;
use hydrobench_model::trace::{P_PISTON_MPA, Trace};
use serde::Serialize;

use crate::accumulator::{Decision, decide};
use crate::compare::{CycleSpan, ModelComparison, compare, resample};
use crate::cycles::{Phase, Segment};
use crate::load::LoadedRun;
use crate::{Error, Result};

/// The cycles of a recording for a replay, from its lift / lower / hold `segments`
/// ([`crate::cycles::segment`] of `trace`, which follows the valve command): a cycle is the
/// motion phases from one that follows a lift (or the first) up to and including the next
/// lift ("lower with load, then lift"), padded into the holds around it by a quarter of the
/// hold (at most 0.5 s, which keeps the stop transient), so that it starts and ends with
/// the boom at rest and the middle of the hold between cycles, where the bench exchanges
/// the load and the boom settles on the new one, belongs to no cycle.
pub fn replay_spans(trace: &Trace, segments: &[Segment]) -> Vec<CycleSpan> {
    let t = trace.t_s();
    let (Some(&t_first), Some(&t_last)) = (t.first(), t.last()) else {
        return Vec::new();
    };
    let hold = |k: usize| segments[k].t_end_s - segments[k].t_start_s;
    let pad = |k: Option<usize>| k.map_or(0.0, |k| (0.25 * hold(k)).min(0.5));
    let mut spans = Vec::new();
    let mut start: Option<usize> = None;
    for k in 0..segments.len() {
        if segments[k].phase == Phase::Hold {
            continue;
        }
        if start.is_none() {
            start = Some(k);
        }
        if segments[k].phase == Phase::Lift {
            let s = start.take().unwrap_or(k);
            let before = s
                .checked_sub(1)
                .filter(|&i| segments[i].phase == Phase::Hold);
            let after =
                Some(k + 1).filter(|&i| i < segments.len() && segments[i].phase == Phase::Hold);
            let t0 = (segments[s].t_start_s - pad(before)).max(t_first);
            let t1 = match after {
                Some(_) => segments[k].t_end_s + pad(after),
                None => t_last + 1e-9,
            };
            spans.push(CycleSpan {
                cycle: spans.len() + 1,
                t_start_s: t0,
                t_end_s: t1.min(t_last + 1e-9),
            });
        }
    }
    spans
}

/// A recorded run cut into the cycles the model replays.
#[derive(Debug, Clone)]
pub struct ReplayCycles {
    /// Whether the accumulator was connected, and why the replay takes it so.
    pub decision: Decision,
    /// The stretches of the cycles kept.
    pub spans: Vec<CycleSpan>,
    /// The cycles kept, ready to simulate (labelled "`file` cycle `n`").
    pub cycles: Vec<FitCycle>,
}

/// The cycles of `run` for the model: the accumulator decision from `accumulator` (the
/// command line's flag, if any), the run metadata and the data; the [`replay_spans`] of its
/// `segments`; the cycles numbered in `wanted` (all when `None`).
///
/// Errors: the decision's ([`decide`]); no cycle; a wanted cycle the run does not have; a
/// cycle the model cannot start from (missing columns, no samples).
pub fn replay_cycles(
    run: &LoadedRun,
    segments: &[Segment],
    accumulator: Option<Accumulator>,
    wanted: Option<&BTreeSet<usize>>,
) -> Result<ReplayCycles> {
    let decision = decide(accumulator, &run.metadata, &run.trace)?;
    let all = replay_spans(&run.trace, segments);
    if all.is_empty() {
        return Err(Error::NoCycle);
    }
    let spans: Vec<CycleSpan> = match wanted {
        Some(w) => {
            if let Some(&asked) = w.iter().find(|c| **c > all.len()) {
                return Err(Error::NoSuchCycle {
                    asked,
                    found: all.len(),
                });
            }
            all.into_iter().filter(|s| w.contains(&s.cycle)).collect()
        }
        None => all,
    };
    let name = run
        .path
        .file_name()
        .map(|n| format!("{} ", n.to_string_lossy()))
        .unwrap_or_default();
    let cycles = spans
        .iter()
        .map(|s| {
            FitCycle::from_trace(
                &run.trace,
                s.t_start_s,
                s.t_end_s,
                decision.accumulator.is_connected(),
                &format!("{name}cycle {}", s.cycle),
            )
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(ReplayCycles {
        decision,
        spans,
        cycles,
    })
}

/// Model vs experiment for one recording, with the aligned samples for figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunComparison {
    /// The accumulator setting of the recording and so of the replay.
    pub accumulator: Accumulator,
    /// The fitted load of each cycle \[kg\] (the replay fits it with the cycle's start
    /// values and the valve delay; the parameters stay as given).
    pub loads_kg: Vec<f64>,
    /// The statistics per cycle and overall.
    pub comparison: ModelComparison,
    /// Times of the compared samples \[s\] (inside the cycles, both sides finite).
    #[serde(skip)]
    pub t_s: Vec<f64>,
    /// Measured piston-side pressure at `t_s` \[MPa\].
    #[serde(skip)]
    pub measured_mpa: Vec<f64>,
    /// Simulated piston-side pressure at `t_s` \[MPa\].
    #[serde(skip)]
    pub simulated_mpa: Vec<f64>,
}

/// The model against the `recorded` trace over its `cycles` ([`replay_cycles`]): each
/// cycle replayed by `hydrobench_model::fit::replay` with `params` (loads, start values and
/// the valve delay fitted), then [`compare`].
pub fn compare_run(
    recorded: &Trace,
    cycles: &ReplayCycles,
    params: &Params,
) -> Result<RunComparison> {
    let rep = replay(params, &cycles.cycles, SolverChoice::default())?;
    let spans = &cycles.spans;
    let comparison = compare(recorded, &rep.trace, spans)?;
    let t = recorded.t_s();
    let meas = recorded.column(P_PISTON_MPA).unwrap_or(&[]);
    let model = resample(&rep.trace, P_PISTON_MPA, t)?;
    let (mut t_s, mut measured_mpa, mut simulated_mpa) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..t.len().min(meas.len()) {
        let inside = spans
            .iter()
            .any(|s| t[i] >= s.t_start_s && t[i] < s.t_end_s);
        if inside && meas[i].is_finite() && model[i].is_finite() {
            t_s.push(t[i]);
            measured_mpa.push(meas[i]);
            simulated_mpa.push(model[i]);
        }
    }
    Ok(RunComparison {
        accumulator: cycles.decision.accumulator,
        loads_kg: rep.loads_kg,
        comparison,
        t_s,
        measured_mpa,
        simulated_mpa,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycles::{CycleOptions, segment};
    use hydrobench_model::trace::VALVE_PCT;

    #[test]
    fn spans_cover_lower_then_lift_and_skip_the_middle_of_the_holds() -> Result<()> {
        // 10 ms rows: hold 1 s, lower 2 s, hold 1 s, lift 2 s, hold 2 s, lower 2 s, hold 1 s,
        // lift 2 s, hold 1 s (14 s). Segments end at their last row (0.01 s before the
        // next), so holds last 0.99 s and 1.99 s and pad by 0.2475 s and 0.4975 s.
        let plan = [
            (1.0, 0.0),
            (2.0, -100.0),
            (1.0, 0.0),
            (2.0, 100.0),
            (2.0, 0.0),
            (2.0, -100.0),
            (1.0, 0.0),
            (2.0, 100.0),
            (1.0, 0.0),
        ];
        let mut valve = Vec::new();
        for (d, v) in plan {
            valve.extend(std::iter::repeat_n(v, (d * 100.0) as usize));
        }
        let t: Vec<f64> = (0..valve.len()).map(|i| i as f64 * 0.01).collect();
        let mut tr = Trace::new(t);
        tr.set_column(VALVE_PCT, valve);
        let s = replay_spans(&tr, &segment(&tr, &CycleOptions::default())?);
        assert_eq!(s.len(), 2, "{s:?}");
        let close = |a: f64, b: f64| (a - b).abs() < 0.015;
        assert!(
            close(s[0].t_start_s, 0.7525) && close(s[0].t_end_s, 6.4875),
            "{s:?}"
        );
        assert!(
            close(s[1].t_start_s, 7.5025) && close(s[1].t_end_s, 13.2375),
            "{s:?}"
        );
        Ok(())
    }
}
