//! Scenarios (`data/scenarios/*.toml`) and the runner that turns one into a [`Trace`] and a
//! [`RunSummary`].
//!
//! A scenario is a sequence of *moves*. A move opens the directional valve with a linear
//! ramp, holds it until the boom reaches its target angle (an event located on the solver's
//! dense output), closes it with a ramp and dwells. `kind = "lift"` is one lift from rest
//! (the paper's calculated case), padded with rest to `t_end_s`; `kind = "bench-series"` is
//! `cycles` times (lower with load, lift), the load of each cycle taken from `loads_kg`.
//! At the start of each bench cycle the load is exchanged quasi-statically while the boom
//! is held: the line pressure is set to the holding pressure of the new load (the only
//! state reset; angle, speed and accumulator pressure carry over).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, parse_toml, read_text};
use crate::params::Params;
use crate::solver::{
    DivergenceLimits, Event, Jacobian, Ode, Outcome, Rosenbrock, SolverStats, Step, paper_scheme,
};
use crate::system::{
    Dynamics, E_ACC, E_CYL, E_FRICTION, E_LEAK, E_PUMP, E_RECUP, E_RELIEF, E_THROTTLE, E_VALVE, N,
    NE, OMEGA, P, PA, PHI, Valve,
};
use crate::trace::{self, Trace};

/// Pa per MPa.
const MPA: f64 = 1e6;
/// m^3/s per L/min.
const LPM: f64 = 1e-3 / 60.0;

/// The bench scenario shipped with the crate.
pub const BENCH_SERIES_TOML: &str = include_str!("../../data/scenarios/bench-series.toml");
/// The paper's calculated case shipped with the crate.
pub const PAPER_LIFT_TOML: &str = include_str!("../../data/scenarios/paper-lift.toml");

/// What a scenario does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// One lift from rest to `phi_top_rad`, then rest until `t_end_s`.
    Lift,
    /// `cycles` x (lower to `phi_bottom_rad`, lift to `phi_top_rad`).
    BenchSeries,
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// What it models.
    pub description: String,
    /// Lift or bench series.
    pub kind: Kind,
    /// Oil temperature written to the trace [°C] (constant: the model is isothermal).
    pub t_oil_c: f64,
    /// Sampling interval of the trace \[s\].
    pub output_dt_s: f64,
    /// Duration of each valve ramp (opening and closing) \[s\].
    pub ramp_s: f64,
    /// Rest before the first move and after every move \[s\].
    pub dwell_s: f64,
    /// Valve opening when lifting [%] (0..100).
    pub valve_lift_pct: f64,
    /// Valve opening when lowering [%] (0..100, magnitude).
    pub valve_lower_pct: f64,
    /// Boom angle at the start \[rad\].
    pub phi_start_rad: f64,
    /// Angle at which the lift valve starts closing \[rad\].
    pub phi_top_rad: f64,
    /// Angle at which the lowering valve starts closing \[rad\] (bench series).
    pub phi_bottom_rad: f64,
    /// Accumulator pressure at the start \[MPa\] (with the accumulator).
    pub p_accumulator_start_mpa: f64,
    /// End of the run \[s\] (lift: rest is added up to this time).
    pub t_end_s: f64,
    /// Number of bench cycles.
    pub cycles: usize,
    /// Load in the grab per cycle \[kg\] (bench series: one per cycle; lift: empty = the
    /// parameter file's G_logs, J_logs, or one value).
    pub loads_kg: Vec<f64>,
    /// Longest time a move may hold the valve open before it is an error \[s\].
    pub max_move_s: f64,
}

impl Scenario {
    /// Reads and validates a scenario file. Its errors do not name the file: the caller does.
    pub fn load(path: &Path) -> Result<Scenario> {
        Scenario::from_toml_str(&read_text(path)?)
    }

    /// Parses and validates a scenario document.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let s: Scenario = parse_toml("scenario", text)?;
        s.validate()?;
        Ok(s)
    }

    /// The paper's calculated case (`data/scenarios/paper-lift.toml`).
    pub fn paper_lift() -> Result<Scenario> {
        Scenario::from_toml_str(PAPER_LIFT_TOML)
    }

    /// The bench series (`data/scenarios/bench-series.toml`).
    pub fn bench_series() -> Result<Scenario> {
        Scenario::from_toml_str(BENCH_SERIES_TOML)
    }

    fn validate(&self) -> Result<()> {
        let field = |f: &str, reason: String| Error::Scenario {
            field: f.to_owned(),
            reason,
        };
        let positive = [
            ("output_dt_s", self.output_dt_s),
            ("ramp_s", self.ramp_s),
            ("t_end_s", self.t_end_s),
            ("max_move_s", self.max_move_s),
            ("p_accumulator_start_mpa", self.p_accumulator_start_mpa),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(field(name, format!("must be positive, found {v}")));
            }
        }
        if !(self.dwell_s.is_finite() && self.dwell_s >= 0.0) {
            return Err(field(
                "dwell_s",
                format!("must not be negative, found {}", self.dwell_s),
            ));
        }
        for (name, v) in [
            ("valve_lift_pct", self.valve_lift_pct),
            ("valve_lower_pct", self.valve_lower_pct),
        ] {
            if !(v > 0.0 && v <= 100.0) {
                return Err(field(name, format!("must lie in (0, 100] %, found {v}")));
            }
        }
        if self.kind == Kind::Lift && self.phi_top_rad <= self.phi_start_rad {
            return Err(field(
                "phi_top_rad",
                format!(
                    "must be above phi_start_rad = {}, found {}",
                    self.phi_start_rad, self.phi_top_rad
                ),
            ));
        }
        if let Some(m) = self.loads_kg.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
            return Err(field(
                "loads_kg",
                format!("masses must be positive, found {m}"),
            ));
        }
        match self.kind {
            Kind::BenchSeries => {
                if self.cycles == 0 {
                    return Err(field("cycles", "must be at least 1".into()));
                }
                if self.loads_kg.len() != self.cycles {
                    return Err(field(
                        "loads_kg",
                        format!(
                            "needs one load per cycle: {} cycles, {} loads",
                            self.cycles,
                            self.loads_kg.len()
                        ),
                    ));
                }
                if self.phi_bottom_rad >= self.phi_top_rad {
                    return Err(field(
                        "phi_bottom_rad",
                        format!(
                            "must be below phi_top_rad = {}, found {}",
                            self.phi_top_rad, self.phi_bottom_rad
                        ),
                    ));
                }
            }
            Kind::Lift => {
                if self.loads_kg.len() > 1 {
                    return Err(field(
                        "loads_kg",
                        format!(
                            "a lift takes at most one load, found {}",
                            self.loads_kg.len()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolverChoice {
    /// The adaptive Rosenbrock method with relative tolerance `rtol`.
    Adaptive {
        /// Relative tolerance (absolute tolerances are `rtol` times the states' scales).
        rtol: f64,
    },
    /// The paper's explicit scheme with step `h` \[s\].
    Paper {
        /// Grid step \[s\].
        h: f64,
    },
}

impl Default for SolverChoice {
    fn default() -> Self {
        SolverChoice::Adaptive { rtol: 1e-6 }
    }
}

/// Which columns a run records on its output grid. The integration, the summary (peaks,
/// energies, lift times) and the recorded states are the same either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Output {
    /// Every column of [`trace::MODEL_COLUMNS`]: the states plus the flows, the valve
    /// command, the cumulative energies and the stored energies at every sample (what
    /// `simulate` writes and the figures plot).
    #[default]
    Full,
    /// The states only, [`trace::STATE_COLUMNS`]: for callers that keep only the summary
    /// (sweeps). About half the cost of [`Output::Full`] on a 2 ms grid.
    States,
    /// The states only, and not even the energy integrals: the solver carries the four
    /// states alone (the same steps and states as the other two), and the summary's
    /// energies, energy share and balance residual are NaN (its peaks, lift times and
    /// counters are kept). For callers that compare pressures: the fit's residuals, the
    /// model-vs-experiment replay.
    StatesWithoutEnergies,
}

/// Energies of one stretch of a run \[kJ\] (the `E_*` integrals of [`crate::system`] plus the
/// change of the stored energies).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Energies {
    /// Pump energy into the line.
    pub pump_kj: f64,
    /// Accumulator energy delivered into the line (negative when the line charged it).
    pub accumulator_kj: f64,
    /// Hydraulic energy delivered to the boom cylinder.
    pub cylinder_kj: f64,
    /// Throttle (damper) loss.
    pub throttle_kj: f64,
    /// Leakage loss.
    pub leakage_kj: f64,
    /// Relief valve loss.
    pub relief_kj: f64,
    /// Directional valve loss while lowering.
    pub valve_kj: f64,
    /// Energy pumped into the accumulator by the recuperation cylinder.
    pub recuperated_kj: f64,
    /// Friction loss.
    pub friction_kj: f64,
    /// Change of potential energy.
    pub d_potential_kj: f64,
    /// Change of kinetic energy.
    pub d_kinetic_kj: f64,
    /// Change of the energy stored by compressing the line.
    pub d_line_kj: f64,
    /// Change of the energy stored in the accumulator.
    pub d_accumulator_kj: f64,
}

impl Energies {
    fn between(
        dynamics: &Dynamics,
        y0: &[f64; N],
        z0: &[f64; NE],
        y1: &[f64; N],
        z1: &[f64; NE],
    ) -> Energies {
        let d = |i: usize| (z1[i] - z0[i]) / 1e3;
        let s0 = dynamics.stored_energy(y0);
        let s1 = dynamics.stored_energy(y1);
        let ds = |i: usize| (s1[i] - s0[i]) / 1e3;
        Energies {
            pump_kj: d(E_PUMP),
            accumulator_kj: d(E_ACC),
            cylinder_kj: d(E_CYL),
            throttle_kj: d(E_THROTTLE),
            leakage_kj: d(E_LEAK),
            relief_kj: d(E_RELIEF),
            valve_kj: d(E_VALVE),
            recuperated_kj: d(E_RECUP),
            friction_kj: d(E_FRICTION),
            d_potential_kj: ds(0),
            d_kinetic_kj: ds(1),
            d_line_kj: ds(2),
            d_accumulator_kj: ds(3),
        }
    }

    fn add(&mut self, o: &Energies) {
        self.pump_kj += o.pump_kj;
        self.accumulator_kj += o.accumulator_kj;
        self.cylinder_kj += o.cylinder_kj;
        self.throttle_kj += o.throttle_kj;
        self.leakage_kj += o.leakage_kj;
        self.relief_kj += o.relief_kj;
        self.valve_kj += o.valve_kj;
        self.recuperated_kj += o.recuperated_kj;
        self.friction_kj += o.friction_kj;
        self.d_potential_kj += o.d_potential_kj;
        self.d_kinetic_kj += o.d_kinetic_kj;
        self.d_line_kj += o.d_line_kj;
        self.d_accumulator_kj += o.d_accumulator_kj;
    }

    /// Energy released by the accumulator: -(change of stored energy) \[kJ\].
    pub fn accumulator_released_kj(&self) -> f64 {
        -self.d_accumulator_kj
    }

    /// Residual of the energy balance, pump + accumulator released = potential gained +
    /// throttle, leakage, relief, valve and friction losses + change of kinetic and line
    /// energy, relative to pump + |released| + recuperated (the recuperated energy is inside
    /// the accumulator's change of stored energy).
    pub fn balance_residual(&self) -> f64 {
        let lhs = self.pump_kj + self.accumulator_released_kj();
        let rhs = self.d_potential_kj
            + self.throttle_kj
            + self.leakage_kj
            + self.relief_kj
            + self.valve_kj
            + self.friction_kj
            + self.d_kinetic_kj
            + self.d_line_kj;
        let scale =
            self.pump_kj.abs() + self.accumulator_released_kj().abs() + self.recuperated_kj.abs();
        if scale == 0.0 {
            0.0
        } else {
            (lhs - rhs) / scale
        }
    }
}

/// One bench cycle (or the one lift of a lift scenario).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleSummary {
    /// 1-based cycle number.
    pub cycle: usize,
    /// Load in the grab \[kg\] (NaN when the parameter file's load is used).
    pub load_kg: f64,
    /// Start time \[s\].
    pub t_start_s: f64,
    /// Highest piston-side pressure in the cycle \[MPa\].
    pub peak_pressure_mpa: f64,
    /// Highest piston-side pressure during the lift \[MPa\].
    pub peak_lift_mpa: f64,
    /// Time from opening the valve to reaching phi_top \[s\].
    pub lift_time_s: f64,
    /// Accumulator pressure at the start of the lift \[MPa\].
    pub p_accumulator_lift_start_mpa: f64,
    /// Energies during the lift (opening ramp, hold, closing ramp).
    pub lift: Energies,
    /// Energies during the whole cycle.
    pub cycle_energies: Energies,
}

/// Headline figures of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// True with the accumulator connected.
    pub accumulator: bool,
    /// Highest piston-side pressure of the run \[MPa\].
    pub peak_pressure_mpa: f64,
    /// When it occurred \[s\].
    pub peak_time_s: f64,
    /// Accumulator energy delivered into the line during the lifts / hydraulic energy
    /// delivered to the boom cylinder during the lifts (the definition).
    pub accumulator_energy_share: f64,
    /// Energies of the whole run (sums over cycles).
    pub energies: Energies,
    /// Energies of all lifts.
    pub lift_energies: Energies,
    /// Largest relative energy-balance residual of any cycle.
    pub max_balance_residual: f64,
    /// Mean lift time \[s\].
    pub mean_lift_time_s: f64,
    /// Per cycle.
    pub cycles: Vec<CycleSummary>,
    /// Solver counters.
    pub stats: SolverStats,
}

/// A simulated run: the trace and its summary.
#[derive(Debug, Clone)]
pub struct Run {
    /// The sampled trace (shared schema of [`crate::trace`]).
    pub trace: Trace,
    /// Headline figures.
    pub summary: RunSummary,
}

/// Scales of the states (for tolerances and finite differences).
const SCALE: [f64; N] = [1.0, 0.1, 1e7, 1e7];

/// Samples steps onto the output grid and builds the trace.
struct Recorder {
    dt: f64,
    /// Output times instead of the uniform grid `k dt` (input-driven runs).
    times: Option<Vec<f64>>,
    next: usize,
    /// Which columns are recorded.
    output: Output,
    /// One vector per column of [`trace::MODEL_COLUMNS`] or [`trace::STATE_COLUMNS`] (filled
    /// column-wise, so the trace takes them without a transposition).
    columns: Vec<Vec<f64>>,
    t_oil_c: f64,
    cycle: f64,
    peak: (f64, f64),
    /// The boom angles of the cylinder's end stops ([`stroke_angles`]).
    stroke_phi: (f64, f64),
    stroke_violation: Option<(f64, f64, f64)>,
}

/// The boom angles [rad] at which the cylinder reaches `s_min` and `s_max`: eq. (3) solved
/// for phi, cos(gamma + phi) = (l^2 + b1^2 - s^2) / (2 l b1). The length grows with phi
/// (ds/dphi = r > 0 while gamma + phi lies in (0, pi)), so the stroke holds exactly for phi
/// between the two: one comparison per step instead of a cosine and a square root.
fn stroke_angles(p: &Params) -> (f64, f64) {
    let angle = |s: f64| {
        ((p.l * p.l + p.b1 * p.b1 - s * s) / (2.0 * p.l * p.b1))
            .clamp(-1.0, 1.0)
            .acos()
            - p.gamma
    };
    (angle(p.s_min), angle(p.s_max))
}

impl Recorder {
    /// Records the samples of `step` (any quadratures: only its states are used).
    fn take_states<const Q: usize>(&mut self, dynamics: &Dynamics, step: &Step<N, Q>) {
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
    fn take(&mut self, dynamics: &Dynamics, step: &Step<N, NE>) {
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
                f.p_pump / MPA,
                f.u * 100.0,
                self.t_oil_c,
                y[OMEGA],
                f.q_pump / LPM,
                f.q_acc / LPM,
                f.q_cyl / LPM,
                f.q_recup / LPM,
                f.q_relief / LPM,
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
    fn reserve(&mut self, duration: f64) {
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
    fn new(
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

    fn into_trace(self) -> Trace {
        let names = Recorder::names(self.output);
        let mut columns = self.columns.into_iter();
        let mut trace = Trace::new(columns.next().unwrap_or_default());
        for (name, column) in names.iter().skip(1).zip(columns) {
            trace.set_column(name, column);
        }
        trace
    }
}

/// Runs the scenario's moves with one solver.
struct Runner {
    dynamics: Dynamics,
    solver: SolverChoice,
    /// Valve ramp duration of a move [s].
    ramp_s: f64,
    /// Longest time a move may hold the valve open [s].
    max_move_s: f64,
    t: f64,
    y: [f64; N],
    z: [f64; NE],
    h: f64,
    stats: SolverStats,
    rec: Recorder,
}

impl Runner {
    /// Integrates over `duration` with `valve`, or until the event; returns true on event.
    fn segment(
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
            let o = integrate(
                self.solver,
                &StatesModel(dynamics),
                &dynamics.params,
                (t, y, []),
                t_end,
                h,
                event,
                &mut self.stats,
                &mut sink,
            )?;
            (o.t, o.y, [f64::NAN; NE], o.event, o.h_next)
        } else {
            let mut sink = |s: &Step<N, NE>| rec.take(dynamics, s);
            let o = integrate(
                self.solver,
                &Model(dynamics),
                &dynamics.params,
                (t, y, self.z),
                t_end,
                h,
                event,
                &mut self.stats,
                &mut sink,
            )?;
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
    fn mov(&mut self, u: f64, target: f64) -> Result<f64> {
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

    fn dwell(&mut self, duration: f64) -> Result<()> {
        if duration > 0.0 {
            self.segment(Valve::constant(0.0), duration, None)?;
        }
        Ok(())
    }
}

/// Integrates `sys` (the model with `params`) from `start` = (t, y, z) to `t_end` or the
/// event with `solver`, passing every step to `sink`; `h` is the first step to try.
#[allow(clippy::too_many_arguments)]
fn integrate<S: Ode<N, Q>, const Q: usize>(
    solver: SolverChoice,
    sys: &S,
    params: &Params,
    start: (f64, [f64; N], [f64; Q]),
    t_end: f64,
    h: f64,
    event: Option<Event<'_, N>>,
    stats: &mut SolverStats,
    sink: &mut dyn FnMut(&Step<N, Q>),
) -> Result<Outcome<N, Q>> {
    let (t, y, z) = start;
    match solver {
        SolverChoice::Adaptive { rtol } => {
            let rb = Rosenbrock {
                rtol,
                atol: SCALE.map(|s| s * rtol),
                h_max: 0.05,
                max_steps: 2_000_000,
                scale: SCALE,
            };
            rb.integrate(sys, t, y, z, t_end, h, event, stats, sink)
        }
        SolverChoice::Paper { h } => {
            let n = (((t_end - t) / h).round() as usize).max(1);
            let p = params;
            let limits = DivergenceLimits {
                max_abs: [
                    std::f64::consts::PI,
                    20.0,
                    10.0 * p.p_relief,
                    10.0 * p.p_relief,
                ],
            };
            paper_scheme(sys, t, y, z, h, n, event, &limits, stats, sink)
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

/// Simulates `scenario` with or without the accumulator, recording every column
/// ([`Output::Full`]).
pub fn run(
    params: &Params,
    scenario: &Scenario,
    accumulator: bool,
    solver: SolverChoice,
) -> Result<Run> {
    run_with_output(params, scenario, accumulator, solver, Output::Full)
}

/// [`run`] recording the columns `output` selects; the summary is the same.
pub fn run_with_output(
    params: &Params,
    scenario: &Scenario,
    accumulator: bool,
    solver: SolverChoice,
    output: Output,
) -> Result<Run> {
    if let SolverChoice::Paper { h } = solver
        && !(h.is_finite() && h > 0.0)
    {
        return Err(Error::Scenario {
            field: "step".into(),
            reason: format!("must be positive, found {h}"),
        });
    }
    if accumulator && scenario.p_accumulator_start_mpa * MPA < params.p0 {
        return Err(Error::Scenario {
            field: "p_accumulator_start_mpa".into(),
            reason: format!(
                "{} MPa is below the precharge P0 = {} MPa (the gas law holds for P_A >= P0)",
                scenario.p_accumulator_start_mpa,
                params.p0 / MPA
            ),
        });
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
    let mut runner = Runner {
        dynamics,
        solver,
        ramp_s: scenario.ramp_s,
        max_move_s: scenario.max_move_s,
        t: 0.0,
        y: y0,
        z: [0.0; NE],
        h: 1e-4,
        stats: SolverStats::default(),
        rec: Recorder::new(params, scenario.output_dt_s, None, output, scenario.t_oil_c),
    };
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
        let cycle_peak = [lift_peak_before, lift_peak, runner.rec.peak]
            .into_iter()
            .fold(
                (f64::NEG_INFINITY, 0.0),
                |a, b| if b.0 > a.0 { b } else { a },
            );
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
    let (peak, peak_time) =
        cycles
            .iter()
            .map(|(_, p)| *p)
            .fold(
                (f64::NEG_INFINITY, 0.0),
                |a, b| if b.0 > a.0 { b } else { a },
            );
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
    // NaN / NaN without the energy integrals.
    let share = if lift_energies.cylinder_kj > 0.0 || lift_energies.cylinder_kj.is_nan() {
        lift_energies.accumulator_kj / lift_energies.cylinder_kj
    } else {
        0.0
    };
    let cycles: Vec<CycleSummary> = cycles.into_iter().map(|(c, _)| c).collect();
    let summary = RunSummary {
        accumulator,
        peak_pressure_mpa: peak / MPA,
        peak_time_s: peak_time,
        accumulator_energy_share: share,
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

/// The load in the grab of an input-driven run ([`simulate_inputs`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Load {
    /// A point mass at the reach L \[kg\] (G = m g, J = m L^2, as the bench scenario's loads).
    Mass(f64),
    /// The point mass whose holding pressure at the initial angle equals the initial line
    /// pressure ([`load_mass_for_holding`]): a recording does not say what the grab holds,
    /// but a boom at rest does.
    FromHoldingPressure,
}

/// Where an input-driven run starts: a recorded cycle's own state at its first sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InitialState {
    /// Start time \[s\] (the recording's time base).
    pub t_s: f64,
    /// Boom angle phi \[rad\].
    pub phi_rad: f64,
    /// Boom speed phi' [rad/s] (0 for a boom at rest).
    pub omega_rad_s: f64,
    /// Piston-side line pressure p \[Pa\].
    pub p_pa: f64,
    /// Accumulator pressure P_A \[Pa\] (ignored without the accumulator).
    pub p_accumulator_pa: f64,
    /// The load in the grab.
    pub load: Load,
}

/// Output step of [`simulate_inputs`] \[s\].
pub const INPUT_OUTPUT_DT_S: f64 = 0.002;

/// The point mass at the reach L \[kg\] for which the boom is held at rest at `phi` \[rad\] by
/// the line pressure `p` \[Pa\]: eq. (1) with phi'' = phi' = 0, A r(phi) p = M_g cos(phi -
/// alpha), M_g = m g L + G_stick l_stick + G_boom l_boom, solved for m.
///
/// Errors when `p` does not even hold the empty boom and stick (m <= 0).
pub fn load_mass_for_holding(params: &Params, phi: f64, p: f64) -> Result<f64> {
    let area = crate::physics::piston_area(params.d_c);
    let arm = crate::physics::moment_arm(params.l, params.b1, params.gamma, phi);
    let m_g = area * arm * p / (phi - params.alpha).cos();
    let empty = params.g_stick * params.l_stick + params.g_boom * params.l_boom;
    let m = (m_g - empty) / (params.g * params.l_load);
    if !(m.is_finite() && m > 0.0) {
        return Err(Error::Scenario {
            field: "initial.p".into(),
            reason: format!(
                "line pressure {:.4} MPa at phi = {phi:.4} rad holds no load: the empty boom \
                 and stick need {:.4} MPa",
                p / MPA,
                empty * (phi - params.alpha).cos() / (area * arm) / MPA
            ),
        });
    }
    Ok(m)
}

/// Reduces a sampled valve command to the corners of a piecewise-linear curve that stays
/// within `tol` of every sample (a cone, or "sleeve", fit: one pass, O(n)). A recorded
/// command is mostly constant or ramping, so a few dozen corners replace thousands of
/// samples and the solver restarts only at real corners.
pub fn valve_breakpoints(valve: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let Some(&first) = valve.first() else {
        return out;
    };
    out.push(first);
    let mut anchor = first;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut prev = first;
    for &(t, u) in &valve[1..] {
        let dt = t - anchor.0;
        let slope = (u - anchor.1) / dt;
        if slope < lo || slope > hi {
            // The line from the anchor cannot reach this sample: corner at the previous one.
            out.push(prev);
            anchor = prev;
            let dt = t - anchor.0;
            lo = (u - tol - anchor.1) / dt;
            hi = (u + tol - anchor.1) / dt;
        } else {
            lo = lo.max((u - tol - anchor.1) / dt);
            hi = hi.min((u + tol - anchor.1) / dt);
        }
        prev = (t, u);
    }
    if out.last() != Some(&prev) {
        out.push(prev);
    }
    out
}

/// Simulates a recorded stretch (one bench cycle, say) from its own initial state with its
/// recorded valve command `valve` = (t \[s\], u in [-1, 1]) samples, interpolated linearly and
/// held before the first and after the last sample, to `t_end_s`; output every
/// [`INPUT_OUTPUT_DT_S`] from `initial.t_s`. Same equations and solvers as [`run`].
pub fn simulate_inputs(
    params: &Params,
    initial: &InitialState,
    valve: &[(f64, f64)],
    t_end_s: f64,
    accumulator: bool,
    solver: SolverChoice,
) -> Result<Run> {
    if !(t_end_s.is_finite() && t_end_s > initial.t_s) {
        return Err(Error::Scenario {
            field: "t_end_s".into(),
            reason: format!("must be after the start {} s, found {t_end_s}", initial.t_s),
        });
    }
    let n = ((t_end_s - initial.t_s) / INPUT_OUTPUT_DT_S).floor() as usize;
    let mut times: Vec<f64> = (0..=n)
        .map(|k| initial.t_s + k as f64 * INPUT_OUTPUT_DT_S)
        .collect();
    if times.last().is_some_and(|&t| t < t_end_s - 1e-9) {
        times.push(t_end_s);
    }
    simulate_inputs_at(params, initial, valve, &times, accumulator, solver)
}

/// As [`simulate_inputs`], with the trace sampled exactly at `times` (increasing, the first
/// at or after `initial.t_s`; the run ends at the last), from the solver's dense output:
/// the model evaluated at a recording's own sample times, nothing resampled. Records every
/// column ([`Output::Full`]).
pub fn simulate_inputs_at(
    params: &Params,
    initial: &InitialState,
    valve: &[(f64, f64)],
    times: &[f64],
    accumulator: bool,
    solver: SolverChoice,
) -> Result<Run> {
    simulate_inputs_at_with_output(
        params,
        initial,
        valve,
        times,
        accumulator,
        solver,
        Output::Full,
    )
}

/// [`simulate_inputs_at`] recording the columns `output` selects.
pub fn simulate_inputs_at_with_output(
    params: &Params,
    initial: &InitialState,
    valve: &[(f64, f64)],
    times: &[f64],
    accumulator: bool,
    solver: SolverChoice,
    output: Output,
) -> Result<Run> {
    let scenario_err = |field: &str, reason: String| Error::Scenario {
        field: field.to_owned(),
        reason,
    };
    if let SolverChoice::Paper { h } = solver
        && !(h.is_finite() && h > 0.0)
    {
        return Err(scenario_err("step", format!("must be positive, found {h}")));
    }
    let t0 = initial.t_s;
    let state = [
        ("initial.t_s", t0),
        ("initial.phi_rad", initial.phi_rad),
        ("initial.omega_rad_s", initial.omega_rad_s),
        ("initial.p_pa", initial.p_pa),
    ];
    if let Some((f, v)) = state.iter().find(|(_, v)| !v.is_finite()) {
        return Err(scenario_err(f, format!("not a finite number: {v}")));
    }
    if accumulator && (initial.p_accumulator_pa.is_nan() || initial.p_accumulator_pa < params.p0) {
        return Err(scenario_err(
            "initial.p_accumulator_pa",
            format!(
                "{} MPa is below the precharge P0 = {} MPa (the gas law holds for P_A >= P0)",
                initial.p_accumulator_pa / MPA,
                params.p0 / MPA
            ),
        ));
    }
    let Some(&t_end) = times.last() else {
        return Err(scenario_err("times", "no output times".into()));
    };
    if let Some(i) = (0..times.len()).find(|&i| {
        !times[i].is_finite() || times[i] < t0 - 1e-12 || (i > 0 && times[i] <= times[i - 1])
    }) {
        return Err(scenario_err(
            "times",
            format!(
                "must be finite, increasing and not before the start {t0} s: row {i} is {}",
                times[i]
            ),
        ));
    }
    if valve.is_empty() {
        return Err(scenario_err("valve", "no valve samples".into()));
    }
    if let Some(i) = (0..valve.len()).find(|&i| {
        let (t, u) = valve[i];
        !t.is_finite() || !u.is_finite() || u.abs() > 1.0 + 1e-9 || (i > 0 && t <= valve[i - 1].0)
    }) {
        return Err(scenario_err(
            "valve",
            format!(
                "samples need increasing finite times and |u| <= 1: sample {i} is (t = {}, u = {})",
                valve[i].0, valve[i].1
            ),
        ));
    }
    let mut dynamics = Dynamics::new(params, accumulator);
    let mass = match initial.load {
        Load::Mass(m) if m.is_finite() && m > 0.0 => m,
        Load::Mass(m) => {
            return Err(scenario_err(
                "initial.load",
                format!("mass must be positive, found {m}"),
            ));
        }
        Load::FromHoldingPressure => load_mass_for_holding(params, initial.phi_rad, initial.p_pa)?,
    };
    dynamics.set_load_mass(mass);
    let y0 = [
        initial.phi_rad,
        initial.omega_rad_s,
        initial.p_pa,
        if accumulator {
            initial.p_accumulator_pa
        } else {
            params.p0
        },
    ];
    let mut runner = Runner {
        dynamics,
        solver,
        ramp_s: 0.0,
        max_move_s: 0.0,
        t: t0,
        y: y0,
        z: [0.0; NE],
        h: 1e-4,
        stats: SolverStats::default(),
        rec: Recorder::new(params, 0.0, Some(times.to_vec()), output, f64::NAN),
    };
    // 0.01 % of the command: the DBC resolution of the recorded valve signal.
    let corners = valve_breakpoints(valve, 1e-4);
    let mut pieces: Vec<(f64, Valve)> = Vec::with_capacity(corners.len() + 1);
    pieces.push((corners[0].0, Valve::constant(corners[0].1)));
    for w in corners.windows(2) {
        let ((ta, ua), (tb, ub)) = (w[0], w[1]);
        pieces.push((
            tb,
            Valve {
                t0: ta,
                t1: tb,
                u0: ua,
                u1: ub,
            },
        ));
    }
    let last_u = corners[corners.len() - 1].1;
    pieces.push((f64::INFINITY, Valve::constant(last_u)));
    for (until, valve) in pieces {
        if runner.t >= t_end {
            break;
        }
        let stop = until.min(t_end);
        if stop - runner.t > 1e-12 {
            runner.segment(valve, stop - runner.t, None)?;
        }
    }
    let energies = Energies::between(&runner.dynamics, &y0, &[0.0; NE], &runner.y, &runner.z);
    let (peak, peak_time) = runner.rec.peak;
    let summary = RunSummary {
        accumulator,
        peak_pressure_mpa: peak / MPA,
        peak_time_s: peak_time,
        accumulator_energy_share: if energies.cylinder_kj > 0.0 || energies.cylinder_kj.is_nan() {
            energies.accumulator_kj / energies.cylinder_kj
        } else {
            0.0
        },
        energies,
        lift_energies: Energies::default(),
        max_balance_residual: energies.balance_residual().abs(),
        mean_lift_time_s: f64::NAN,
        cycles: Vec::new(),
        stats: runner.stats,
    };
    Ok(Run {
        trace: runner.rec.into_trace(),
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stroke_angles_are_where_the_cylinder_reaches_its_end_stops() {
        let p = Params::lv184a10().expect("shipped parameters");
        let (lo, hi) = stroke_angles(&p);
        let s = |phi| crate::physics::cylinder_length(p.l, p.b1, p.gamma, phi);
        assert!(lo < hi, "{lo} {hi}");
        assert!((s(lo) - p.s_min).abs() < 1e-9, "{} vs {}", s(lo), p.s_min);
        assert!((s(hi) - p.s_max).abs() < 1e-9, "{} vs {}", s(hi), p.s_max);
        // Inside the stroke between them, outside beyond them.
        assert!(s(lo + 1e-3) > p.s_min && s(hi - 1e-3) < p.s_max);
        assert!(s(lo - 1e-3) < p.s_min && s(hi + 1e-3) > p.s_max);
    }

    #[test]
    fn states_outputs_record_the_full_runs_states_bit_for_bit() {
        let params = Params::lv184a10().expect("shipped parameters");
        let mut bench = Scenario::bench_series().expect("shipped scenario");
        bench.cycles = 2;
        bench.loads_kg.truncate(2);
        let solve = |output| {
            run_with_output(&params, &bench, true, SolverChoice::default(), output)
                .expect("simulates")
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
