//! Where model and experiment differ: the residuals (model - experiment) of the piston-side
//! pressure grouped by the phase of the bench cycle the sample lies in, from the recorded
//! valve command: the lift (valve open to lift), the ringing after a lift's stop (the first
//! [`RINGING_S`] after the valve closed), the lowering, and the holds.
//!
//! The paper's model lacks seal friction, the spool's dynamics and entrained air: on a real
//! stand (or the stand twin) the ringing after a stop and the start of a lift carry most of
//! the squared residual, which says *why* R^2 is below 1.
//!
//! ```
//! use hydrobench_analyse::residuals::{by_phase, Phase};
//! use hydrobench_model::trace::{Trace, VALVE_PCT};
//!
//! // 1 s of lift, then 3 s closed: the first 2 s after the stop are ringing.
//! let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
//! let mut rec = Trace::new(t.clone());
//! rec.set_column(VALVE_PCT, t.iter().map(|&t| if t < 1.0 { 100.0 } else { 0.0 }).collect());
//! let measured = vec![10.0; 40];
//! let simulated: Vec<f64> = t.iter().map(|&t| if t >= 1.0 && t < 3.0 { 11.0 } else { 10.0 }).collect();
//! let sums = by_phase(&rec, &t, &measured, &simulated);
//! assert_eq!(sums.get(Phase::Ringing).n, 20);
//! assert_eq!(sums.get(Phase::Ringing).rms(), 1.0);
//! assert_eq!(sums.get(Phase::Lift).rms(), 0.0);
//! assert_eq!(sums.share(Phase::Ringing), 1.0);
//! ```

use hydrobench_model::trace::{Trace, VALVE_PCT};
use serde::Serialize;

/// How long after a lift's stop the samples count as ringing \[s\].
pub const RINGING_S: f64 = 2.0;
/// Valve commands within this of zero \[%\] count as closed.
const CLOSED_PCT: f64 = 1.0;

/// A phase of the bench cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The valve open to lift.
    Lift,
    /// The first [`RINGING_S`] after a lift's valve closed.
    Ringing,
    /// The valve open to lower.
    Lowering,
    /// The valve closed, outside the ringing.
    Hold,
}

impl Phase {
    /// Every phase, in display order.
    pub const ALL: [Phase; 4] = [Phase::Lift, Phase::Ringing, Phase::Lowering, Phase::Hold];
}

/// Sums of the residuals of one phase.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PhaseSums {
    /// Samples.
    pub n: usize,
    /// Sum of (model - experiment) \[MPa\].
    pub sum: f64,
    /// Sum of (model - experiment)^2 \[MPa^2\].
    pub sum_sq: f64,
}

impl PhaseSums {
    /// Root mean square residual \[MPa\] (NaN without samples).
    pub fn rms(&self) -> f64 {
        (self.sum_sq / self.n as f64).sqrt()
    }

    /// Mean residual, model - experiment \[MPa\] (NaN without samples).
    pub fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }
}

/// The sums of every phase (in [`Phase::ALL`] order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Residuals(pub [PhaseSums; 4]);

impl Residuals {
    /// The sums of `phase`.
    pub fn get(&self, phase: Phase) -> PhaseSums {
        self.0[Phase::ALL.iter().position(|p| *p == phase).unwrap_or(0)]
    }

    /// The share of the total squared residual that lies in `phase` (NaN when it is 0).
    pub fn share(&self, phase: Phase) -> f64 {
        let total: f64 = self.0.iter().map(|s| s.sum_sq).sum();
        self.get(phase).sum_sq / total
    }

    /// Adds another run's sums.
    pub fn add(&mut self, other: &Residuals) {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            a.n += b.n;
            a.sum += b.sum;
            a.sum_sq += b.sum_sq;
        }
    }
}

/// The residuals `simulated - measured` at times `t` (a subset of the recording's rows, in
/// order: [`crate::replay::RunComparison`]'s samples) grouped by the phase of `recorded`'s valve
/// command there. Without a valve column every sample is a hold.
pub fn by_phase(recorded: &Trace, t: &[f64], measured: &[f64], simulated: &[f64]) -> Residuals {
    let rt = recorded.t_s();
    let valve = recorded.column(VALVE_PCT);
    let mut out = Residuals::default();
    let (mut row, mut last_lift_end) = (0usize, f64::NEG_INFINITY);
    let mut lifting = false;
    for ((&ts, &m), &s) in t.iter().zip(measured).zip(simulated) {
        // Walk the recording up to this sample, tracking when the last lift ended.
        while row < rt.len() && rt[row] <= ts {
            let u = valve.map_or(0.0, |v| v[row]);
            if u > CLOSED_PCT {
                lifting = true;
            } else if lifting {
                lifting = false;
                last_lift_end = rt[row];
            }
            row += 1;
        }
        let u = valve.map_or(0.0, |v| {
            v[row.saturating_sub(1).min(rt.len().saturating_sub(1))]
        });
        let phase = if u > CLOSED_PCT {
            Phase::Lift
        } else if u < -CLOSED_PCT {
            Phase::Lowering
        } else if ts - last_lift_end < RINGING_S {
            Phase::Ringing
        } else {
            Phase::Hold
        };
        let r = s - m;
        if r.is_finite() {
            let k = Phase::ALL.iter().position(|p| *p == phase).unwrap_or(0);
            out.0[k].n += 1;
            out.0[k].sum += r;
            out.0[k].sum_sq += r * r;
        }
    }
    out
}
