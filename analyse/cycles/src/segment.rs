//! Lift / lower / hold segments of a trace (the rule is in the [`super`] module docs).

use hydrobench_model::trace::{PHI_RAD, Trace, VALVE_PCT};
use serde::Serialize;

use super::{CycleOptions, column};
use crate::Result;

/// A phase of the boom's motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Boom rising (valve to lift).
    Lift,
    /// Boom lowering (valve to lower).
    Lower,
    /// Boom at rest.
    Hold,
}

/// A stretch of rows [start, end) in one phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    /// The phase.
    pub phase: Phase,
    /// First row.
    pub start: usize,
    /// One past the last row.
    pub end: usize,
    /// Time of the first row \[s\].
    pub t_start_s: f64,
    /// Time of the last row \[s\].
    pub t_end_s: f64,
}

/// Boom rate phi' \[rad/s\] by a centred difference over `window_s` (one-sided at the ends).
pub fn boom_rate(t: &[f64], phi: &[f64], window_s: f64) -> Vec<f64> {
    let n = t.len();
    let half = window_s / 2.0;
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while lo < i && t[lo] < t[i] - half {
                lo += 1;
            }
            if hi < i {
                hi = i;
            }
            while hi + 1 < n && t[hi + 1] <= t[i] + half {
                hi += 1;
            }
            let (a, b) = if hi > lo {
                (lo, hi)
            } else {
                (i.saturating_sub(1), (i + 1).min(n - 1))
            };
            let dt = t[b] - t[a];
            if dt > 0.0 {
                (phi[b] - phi[a]) / dt
            } else {
                0.0
            }
        })
        .collect()
}

/// Phase of every row from a signal with hysteresis (NaN keeps the current phase).
fn hysteresis(signal: &[f64], on: f64, off: f64) -> Vec<Phase> {
    let mut phase = Phase::Hold;
    signal
        .iter()
        .map(|&s| {
            if s.is_nan() {
                return phase;
            }
            phase = match phase {
                Phase::Hold if s > on => Phase::Lift,
                Phase::Hold if s < -on => Phase::Lower,
                Phase::Lift if s < off => {
                    if s < -on {
                        Phase::Lower
                    } else {
                        Phase::Hold
                    }
                }
                Phase::Lower if s > -off => {
                    if s > on {
                        Phase::Lift
                    } else {
                        Phase::Hold
                    }
                }
                p => p,
            };
            phase
        })
        .collect()
}

fn runs(t: &[f64], phases: &[Phase]) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for (i, &p) in phases.iter().enumerate() {
        match out.last_mut() {
            Some(s) if s.phase == p => {
                s.end = i + 1;
                s.t_end_s = t[i];
            }
            _ => out.push(Segment {
                phase: p,
                start: i,
                end: i + 1,
                t_start_s: t[i],
                t_end_s: t[i],
            }),
        }
    }
    out
}

fn merge(segments: Vec<Segment>) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for s in segments {
        match out.last_mut() {
            Some(last) if last.phase == s.phase => {
                last.end = s.end;
                last.t_end_s = s.t_end_s;
            }
            _ => out.push(s),
        }
    }
    out
}

/// Lift / lower / hold segments of a trace (see the module docs for the rule).
pub fn segment(trace: &Trace, opts: &CycleOptions) -> Result<Vec<Segment>> {
    let t = trace.t_s();
    if t.is_empty() {
        return Ok(Vec::new());
    }
    let phases = match trace.column(VALVE_PCT).filter(|_| opts.use_valve) {
        Some(valve) => hysteresis(valve, opts.valve_on_pct, opts.valve_off_pct),
        None => {
            let rate = boom_rate(t, column(trace, PHI_RAD)?, opts.rate_window_s);
            hysteresis(&rate, opts.rate_on_rad_s, opts.rate_off_rad_s)
        }
    };
    let duration = |s: &Segment| s.t_end_s - s.t_start_s;
    let mut segs = runs(t, &phases);
    for s in &mut segs {
        if s.phase != Phase::Hold && duration(s) < opts.min_phase_s {
            s.phase = Phase::Hold;
        }
    }
    let mut segs = merge(segs);
    for i in 1..segs.len().saturating_sub(1) {
        if segs[i].phase == Phase::Hold
            && segs[i - 1].phase == segs[i + 1].phase
            && duration(&segs[i]) < opts.min_phase_s
        {
            segs[i].phase = segs[i - 1].phase;
        }
    }
    Ok(merge(segs))
}
