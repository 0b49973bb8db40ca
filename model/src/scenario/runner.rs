//! One solver driving the model through valve segments: a segment integrates with one valve
//! command up to its end or an event, a move opens the valve, holds it until the boom
//! reaches its target and closes it, a dwell holds it closed. Both runs (a scenario's
//! moves, a recorded valve command) are made of these.

use crate::error::{Error, Result};
use crate::params::Params;
use crate::solver::{
    DivergenceLimits, Event, Jacobian, Ode, Outcome, Rosenbrock, SolveSpec, SolverStats, Step,
    paper_scheme,
};
use crate::system::{Dynamics, N, NE, PHI, Valve};

use super::record::Recorder;
use super::{Output, SolverChoice};

/// Scales of the states (for tolerances and finite differences).
const SCALE: [f64; N] = [1.0, 0.1, 1e7, 1e7];

/// Drives the model with one solver through valve segments, recording every step.
pub(super) struct Runner {
    /// The model (its valve command is the current segment's).
    pub(super) dynamics: Dynamics,
    solver: SolverChoice,
    /// Valve ramp duration of a move [s].
    ramp_s: f64,
    /// Longest time a move may hold the valve open [s].
    max_move_s: f64,
    /// Time [s], states and energy integrals where the last segment ended.
    pub(super) t: f64,
    pub(super) y: [f64; N],
    pub(super) z: [f64; NE],
    /// The step to try next [s].
    h: f64,
    /// Counters of all segments so far.
    pub(super) stats: SolverStats,
    /// What is recorded of the steps.
    pub(super) rec: Recorder,
}

impl Runner {
    /// A runner at time `t` and state `y` (energy integrals zero) that records into `rec`;
    /// its moves ramp the valve over `ramp_s` and hold it open at most `max_move_s`.
    pub(super) fn new(
        dynamics: Dynamics,
        solver: SolverChoice,
        (t, y): (f64, [f64; N]),
        (ramp_s, max_move_s): (f64, f64),
        rec: Recorder,
    ) -> Runner {
        Runner {
            dynamics,
            solver,
            ramp_s,
            max_move_s,
            t,
            y,
            z: [0.0; NE],
            h: 1e-4,
            stats: SolverStats::default(),
            rec,
        }
    }

    /// Integrates over `duration` with `valve`, or until the event; returns true on event.
    pub(super) fn segment(
        &mut self,
        valve: Valve,
        duration: f64,
        event: Option<Event<'_, N>>,
    ) -> Result<bool> {
        self.dynamics.valve = valve;
        let t_end = self.t + duration;
        if event.is_none() {
            self.rec.reserve(duration);
        }
        let dynamics = &self.dynamics;
        let rec = &mut self.rec;
        let (t, y, h) = (self.t, self.y, self.h);
        let (out_t, out_y, out_z, hit, h_next) = if rec.output == Output::StatesWithoutEnergies {
            let mut sink = |s: &Step<N, 0>| rec.take_states(dynamics, s);
            let spec = SolveSpec {
                sys: &StatesModel(dynamics),
                t0: t,
                y0: y,
                z0: [],
                event,
                stats: &mut self.stats,
                sink: &mut sink,
            };
            let o = integrate(self.solver, &dynamics.params, spec, t_end, h)?;
            (o.t, o.y, [f64::NAN; NE], o.event, o.h_next)
        } else {
            let mut sink = |s: &Step<N, NE>| rec.take(dynamics, s);
            let spec = SolveSpec {
                sys: &Model(dynamics),
                t0: t,
                y0: y,
                z0: self.z,
                event,
                stats: &mut self.stats,
                sink: &mut sink,
            };
            let o = integrate(self.solver, &dynamics.params, spec, t_end, h)?;
            (o.t, o.y, o.z, o.event, o.h_next)
        };
        if let Some((t_s, s_m, phi_rad)) = self.rec.stroke_violation {
            let p = &self.dynamics.params;
            return Err(Error::OutOfStroke {
                t_s,
                s_m,
                min_m: p.s_min,
                max_m: p.s_max,
                phi_rad,
            });
        }
        self.t = out_t;
        self.y = out_y;
        self.z = out_z;
        self.h = h_next;
        Ok(hit)
    }

    /// Opens the valve to `u`, holds until `phi` reaches `target` (from below when lifting,
    /// from above when lowering), closes it. Returns the time from opening to the target.
    pub(super) fn mov(&mut self, u: f64, target: f64) -> Result<f64> {
        let lifting = u > 0.0;
        let ev_lift = move |y: &[f64; N]| y[PHI] - target;
        let ev_lower = move |y: &[f64; N]| target - y[PHI];
        let ev: Event<'_, N> = if lifting { &ev_lift } else { &ev_lower };
        let ramp = self.ramp_s;
        let t_open = self.t;
        let hit = self.segment(
            Valve {
                t0: self.t,
                t1: self.t + ramp,
                u0: 0.0,
                u1: u,
            },
            ramp,
            Some(ev),
        )?;
        let mut u_close = u;
        if hit {
            u_close = self.dynamics.valve.at(self.t);
        } else {
            let max_s = self.max_move_s;
            if !self.segment(Valve::constant(u), max_s, Some(ev))? {
                return Err(Error::TargetNotReached {
                    phase: if lifting { "lift" } else { "lower" },
                    target_rad: target,
                    max_s,
                    phi_rad: self.y[PHI],
                });
            }
        }
        let move_time = self.t - t_open;
        self.segment(
            Valve {
                t0: self.t,
                t1: self.t + ramp,
                u0: u_close,
                u1: 0.0,
            },
            ramp,
            None,
        )?;
        Ok(move_time)
    }

    /// Holds the valve closed for `duration` seconds.
    pub(super) fn dwell(&mut self, duration: f64) -> Result<()> {
        if duration > 0.0 {
            self.segment(Valve::constant(0.0), duration, None)?;
        }
        Ok(())
    }
}

/// Integrates `spec` (the model with `params`) to `t_end` or its event with `solver`; `h`
/// is the first step to try.
fn integrate<S: Ode<N, Q>, const Q: usize>(
    solver: SolverChoice,
    params: &Params,
    spec: SolveSpec<'_, S, N, Q>,
    t_end: f64,
    h: f64,
) -> Result<Outcome<N, Q>> {
    match solver {
        SolverChoice::Adaptive { rtol } => {
            let rb = Rosenbrock {
                rtol,
                atol: SCALE.map(|s| s * rtol),
                h_max: 0.05,
                max_steps: 2_000_000,
                scale: SCALE,
            };
            rb.solve(spec, t_end, h)
        }
        SolverChoice::Paper { h } => {
            let n = (((t_end - spec.t0) / h).round() as usize).max(1);
            let p = params;
            let limits = DivergenceLimits {
                max_abs: [
                    std::f64::consts::PI,
                    20.0,
                    10.0 * p.p_relief,
                    10.0 * p.p_relief,
                ],
            };
            paper_scheme(spec, h, n, &limits)
        }
    }
}

/// Adapter: [`Dynamics`] as an [`crate::solver::Ode`].
struct Model<'a>(&'a Dynamics);

/// Adapter: [`Dynamics`] as an [`crate::solver::Ode`] of the states alone, without the
/// energy integrals ([`Output::StatesWithoutEnergies`]).
struct StatesModel<'a>(&'a Dynamics);

impl Ode<N, 0> for StatesModel<'_> {
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], _dz: &mut [f64; 0]) {
        let mut energies = [0.0; NE];
        self.0.rhs(t, y, dy, &mut energies);
    }

    fn autonomous(&self) -> bool {
        self.0.valve.t1 <= self.0.valve.t0
    }

    fn jacobian(&self, t: f64, y: &[f64; N]) -> Option<Jacobian<N, 0>> {
        Some(states_only(self.0.jacobian(t, y)))
    }

    fn rhs_and_jacobian(
        &self,
        t: f64,
        y: &[f64; N],
        dy: &mut [f64; N],
        _dz: &mut [f64; 0],
    ) -> Option<Jacobian<N, 0>> {
        let mut energies = [0.0; NE];
        Some(states_only(self.0.rhs_and_jacobian(
            t,
            y,
            dy,
            &mut energies,
        )))
    }
}

/// The states' block of a linearisation.
fn states_only(j: Jacobian<N, NE>) -> Jacobian<N, 0> {
    Jacobian {
        jy: j.jy,
        jz: [],
        ft: j.ft,
        gt: [],
    }
}

impl Ode<N, NE> for Model<'_> {
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], dz: &mut [f64; NE]) {
        self.0.rhs(t, y, dy, dz);
    }

    fn autonomous(&self) -> bool {
        // The valve command is the only input that depends on time.
        self.0.valve.t1 <= self.0.valve.t0
    }

    fn jacobian(&self, t: f64, y: &[f64; N]) -> Option<Jacobian<N, NE>> {
        Some(self.0.jacobian(t, y))
    }

    fn rhs_and_jacobian(
        &self,
        t: f64,
        y: &[f64; N],
        dy: &mut [f64; N],
        dz: &mut [f64; NE],
    ) -> Option<Jacobian<N, NE>> {
        Some(self.0.rhs_and_jacobian(t, y, dy, dz))
    }
}
