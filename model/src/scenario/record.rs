//! What a run records on its output grid: the trace's columns ([`Output`] selects them),
//! the peak line pressure and the first step outside the cylinder's stroke.

use crate::params::Params;
use crate::solver::Step;
use crate::system::{
    Dynamics, E_ACC, E_CYL, E_PUMP, E_RECUP, E_THROTTLE, N, NE, OMEGA, P, PA, PHI,
};
use crate::trace::{self, Trace};

use super::{LPM, MPA, Output};

/// Samples steps onto the output grid and builds the trace.
pub(super) struct Recorder {
    dt: f64,
    /// Output times instead of the uniform grid `k dt` (input-driven runs).
    times: Option<Vec<f64>>,
    next: usize,
    /// Which columns are recorded.
    pub(super) output: Output,
    /// One vector per column of [`trace::MODEL_COLUMNS`] or [`trace::STATE_COLUMNS`] (filled
    /// column-wise, so the trace takes them without a transposition).
    columns: Vec<Vec<f64>>,
    t_oil_c: f64,
    /// The bench cycle written to the [`trace::CYCLE`] column.
    pub(super) cycle: f64,
    /// The highest line pressure [Pa] since the last reset, and when [s].
    pub(super) peak: (f64, f64),
    /// The boom angles a step must stay between ([`stroke_angles`]).
    stroke_phi: (f64, f64),
    /// The first step end too far past an end stop: (t [s], cylinder length [m], phi [rad]).
    pub(super) stroke_violation: Option<(f64, f64, f64)>,
}

/// How far beyond an end stop the cylinder may be pressed before the simulation is said to
/// have left its physical state space \[m\]: the stops' contact ([`crate::system::EndStops`])
/// holds the boom within about a millimetre, so ten mean the contact did not hold (a
/// parameter set far outside the physical one).
pub const STOP_OVERTRAVEL_M: f64 = 0.01;

/// The boom angles \[rad\] beyond which the cylinder is further than [`STOP_OVERTRAVEL_M`]
/// past an end stop.
fn stroke_angles(p: &Params) -> (f64, f64) {
    crate::physics::stroke_angles(
        p.l,
        p.b1,
        p.gamma,
        p.s_min - STOP_OVERTRAVEL_M,
        p.s_max + STOP_OVERTRAVEL_M,
    )
}

impl Recorder {
    /// Records the samples of `step` (any quadratures: only its states are used).
    pub(super) fn take_states<const Q: usize>(&mut self, dynamics: &Dynamics, step: &Step<N, Q>) {
        self.check_step(dynamics, step);
        while let Some(t) = self.next_time(step) {
            let y = step.states_at(t);
            if y[P] > self.peak.0 {
                self.peak = (y[P], t);
            }
            let row = [t, y[PHI], y[P] / MPA, y[PA] / MPA, y[OMEGA]];
            for (column, value) in self.columns.iter_mut().zip(row) {
                column.push(value);
            }
            self.next += 1;
        }
    }

    /// The peak and the stroke limits at the end of `step`.
    fn check_step<const Q: usize>(&mut self, dynamics: &Dynamics, step: &Step<N, Q>) {
        let p = &dynamics.params;
        let (t, y) = (step.t1, step.y1);
        if y[P] > self.peak.0 {
            self.peak = (y[P], t);
        }
        let (phi_min, phi_max) = self.stroke_phi;
        if (y[PHI] < phi_min || y[PHI] > phi_max) && self.stroke_violation.is_none() {
            let s = crate::physics::cylinder_length(p.l, p.b1, p.gamma, y[PHI]);
            self.stroke_violation = Some((t, s, y[PHI]));
        }
    }

    /// The next output time inside `step`, skipping those before it.
    fn next_time<const Q: usize>(&mut self, step: &Step<N, Q>) -> Option<f64> {
        loop {
            let t = match &self.times {
                Some(times) => *times.get(self.next)?,
                None => self.next as f64 * self.dt,
            };
            if t > step.t1 + 1e-12 {
                return None;
            }
            if t + 1e-12 < step.t0 {
                self.next += 1;
                continue;
            }
            return Some(t);
        }
    }

    /// Records the samples of `step` in the columns `output` selects.
    pub(super) fn take(&mut self, dynamics: &Dynamics, step: &Step<N, NE>) {
        if self.output != Output::Full {
            self.take_states(dynamics, step);
            return;
        }
        self.check_step(dynamics, step);
        while let Some(t) = self.next_time(step) {
            let (y, z) = step.at(t);
            let f = dynamics.flows(t, &y);
            let stored = dynamics.stored_energy(&y);
            if y[P] > self.peak.0 {
                self.peak = (y[P], t);
            }
            let row = [
                t,
                y[PHI],
                y[P] / MPA,
                f.p_rod / MPA,
                y[PA] / MPA,
                f.circuit.p_pump / MPA,
                f.u * 100.0,
                self.t_oil_c,
                y[OMEGA],
                f.circuit.q_pump / LPM,
                f.circuit.q_acc / LPM,
                f.circuit.q_cyl / LPM,
                f.circuit.q_recup / LPM,
                f.circuit.q_relief / LPM,
                f.sin_beta,
                self.cycle,
                z[E_PUMP] / 1e3,
                z[E_ACC] / 1e3,
                z[E_CYL] / 1e3,
                z[E_THROTTLE] / 1e3,
                z[E_RECUP] / 1e3,
                stored[0] / 1e3,
                stored[3] / 1e3,
            ];
            for (column, value) in self.columns.iter_mut().zip(row) {
                column.push(value);
            }
            self.next += 1;
        }
    }

    /// Room for the samples of the next `duration` seconds on the uniform grid (growing
    /// 23 columns sample by sample costs a reallocation cascade per column).
    pub(super) fn reserve(&mut self, duration: f64) {
        if self.times.is_none() && self.dt > 0.0 && duration.is_finite() {
            let rows = (duration / self.dt).ceil() as usize + 1;
            for column in &mut self.columns {
                column.reserve(rows);
            }
        }
    }

    /// The names of the recorded columns, time first.
    fn names(output: Output) -> &'static [&'static str] {
        match output {
            Output::Full => &trace::MODEL_COLUMNS,
            Output::States | Output::StatesWithoutEnergies => &trace::STATE_COLUMNS,
        }
    }

    /// A recorder of `output` with empty columns for about `rows` samples.
    pub(super) fn new(
        params: &Params,
        dt: f64,
        times: Option<Vec<f64>>,
        output: Output,
        t_oil_c: f64,
    ) -> Recorder {
        let rows = times.as_ref().map_or(0, Vec::len);
        Recorder {
            dt,
            times,
            next: 0,
            output,
            columns: (0..Recorder::names(output).len())
                .map(|_| Vec::with_capacity(rows))
                .collect(),
            t_oil_c,
            cycle: 1.0,
            peak: (f64::NEG_INFINITY, 0.0),
            stroke_phi: stroke_angles(params),
            stroke_violation: None,
        }
    }

    pub(super) fn into_trace(self) -> Trace {
        let names = Recorder::names(self.output);
        let mut columns = self.columns.into_iter();
        let mut trace = Trace::new(columns.next().unwrap_or_default());
        for (name, column) in names.iter().skip(1).zip(columns) {
            trace.set_column(name, column);
        }
        trace
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stroke_angles_are_where_the_cylinder_is_past_its_end_stops() {
        let p = Params::lv184a10().expect("shipped parameters");
        let (lo, hi) = stroke_angles(&p);
        let s = |phi| crate::physics::cylinder_length(p.l, p.b1, p.gamma, phi);
        let (s_lo, s_hi) = (p.s_min - STOP_OVERTRAVEL_M, p.s_max + STOP_OVERTRAVEL_M);
        assert!(lo < hi, "{lo} {hi}");
        assert!((s(lo) - s_lo).abs() < 1e-9, "{} vs {s_lo}", s(lo));
        assert!((s(hi) - s_hi).abs() < 1e-9, "{} vs {s_hi}", s(hi));
        // Inside the stroke between them, outside beyond them.
        assert!(s(lo + 1e-3) > s_lo && s(hi - 1e-3) < s_hi);
        assert!(s(lo - 1e-3) < s_lo && s(hi + 1e-3) > s_hi);
    }
}
