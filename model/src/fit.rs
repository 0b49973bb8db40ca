//! Fitting free parameters to recorded cycles: weighted nonlinear least squares of simulated
//! against measured pressures, solved by Levenberg-Marquardt.
//!
//! Each [`FitCycle`] is one recorded stretch (a bench cycle) simulated from its own initial
//! state with its own recorded valve command ([`crate::scenario::simulate_inputs_at`], at
//! the recorded sample times). The residuals are (simulated - measured) / sigma for the
//! piston-side pressure and, with the accumulator, the accumulator pressure; sigma is each
//! channel's sensor noise, estimated from the data ([`noise_sigma`], robust, from second
//! differences at the full sample rate). Residuals are taken at most every 10 ms
//! ([`FitOptions::max_rate_hz`]), which keeps the start/stop transients (~3 Hz) and makes
//! the noise of neighbouring residuals independent.
//!
//! Unknowns: the free parameters named by the caller, each moved inside its bounds from
//! the parameter file through the logistic transform x = lo + (hi - lo) / (1 + e^-theta),
//! and one *load per cycle* (a nuisance parameter, log-transformed): a recording does not
//! say what the grab holds, and the holding pressure at rest is not enough because the
//! recuperation cylinder shares the load while the boom creeps (see
//! [`crate::scenario::Load`]); the start pressures of each cycle (their measured values
//! carry the sensor noise into every later sample); and one valve delay
//! ([`FitReport::valve_delay`]). The Jacobian is by central differences in theta, in
//! parallel (rayon); a load only moves its own cycle, so its column costs one cycle.
//!
//! At the optimum, with J the Jacobian of the weighted residuals in the parameters' own
//! units, s^2 = SSR / (n - p) and cov = s^2 (J^T J)^-1: the standard errors, the 95 %
//! intervals (estimate -/+ t(0.975, n - p) se) and the correlation matrix. Identifiability
//! is checked before anything is printed: a parameter that does not move the traces, a
//! (near-)singular J^T J (condition number of its unit-diagonal scaling above 1e12) or
//! |correlation| above [`FitOptions::correlation_limit`] marks the parameters involved as
//! "cannot be told apart from the data", and their standard errors are withheld; the
//! others' standard errors are then those with the unidentifiable ones held fixed.
//!
//! ```no_run
//! use hydrobench_model::fit::{fit, FitCycle, FitOptions};
//! use hydrobench_model::params::Params;
//! # fn recorded() -> hydrobench_model::trace::Trace { unimplemented!() }
//! let params = Params::lv184a10()?;
//! let trace = recorded(); // a recorded run in the shared schema
//! let cycle = FitCycle::from_trace(&trace, 10.0, 30.0, true, "cycle 1")?;
//! let options = FitOptions::new(&["E_red", "d_ak", "c_visc"]);
//! let report = fit(&params, &[cycle], &options, &mut |_| {})?;
//! for p in &report.parameters {
//!     println!("{} = {} +- {:?}", p.name, p.estimate, p.standard_error);
//! }
//! std::fs::write("fitted.toml", report.fitted.to_toml_string("fitted"))?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// `!(x > y)` is meant: a NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::cell::{Cell, RefCell};
use std::time::Instant;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::scenario::{self, InitialState, Load, Output, SolverChoice};
use crate::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, Trace, VALVE_PCT};

/// Pa per MPa.
const MPA: f64 = 1e6;

/// One recorded stretch to fit or replay: its samples and what starts it.
#[derive(Debug, Clone, PartialEq)]
pub struct FitCycle {
    /// Name used in messages ("run.mcap cycle 3").
    pub label: String,
    /// True when the accumulator was connected.
    pub accumulator: bool,
    /// Measured state at the first sample (load: from the holding pressure, refined by the
    /// fit).
    pub initial: InitialState,
    /// Recorded valve command (t \[s\], u in [-1, 1]).
    pub valve: Vec<(f64, f64)>,
    /// Sample times \[s\], increasing, the first at `initial.t_s`.
    pub t_s: Vec<f64>,
    /// Measured piston-side pressure at `t_s` \[MPa\] (NaN where not measured).
    pub p_piston_mpa: Vec<f64>,
    /// Measured accumulator pressure at `t_s` \[MPa\] (with the accumulator).
    pub p_accumulator_mpa: Option<Vec<f64>>,
}

/// Value at `t[range.start]` of the least-squares line through the finite values of `v`
/// over `range` (the mean when they all share one time): a slow drift (the line pressure
/// falls by leakage while the boom is held) does not bias the start value as a plain mean
/// would.
fn start_value(t: &[f64], v: &[f64], range: std::ops::Range<usize>) -> Option<f64> {
    start_line(t, v, range).map(|(v0, _)| v0)
}

/// (value at the start, slope) of the least-squares line of [`start_value`].
fn start_line(t: &[f64], v: &[f64], range: std::ops::Range<usize>) -> Option<(f64, f64)> {
    let t0 = t[range.start];
    let pts: Vec<(f64, f64)> = range
        .filter(|&i| v[i].is_finite())
        .map(|i| (t[i] - t0, v[i]))
        .collect();
    let n = pts.len() as f64;
    if pts.is_empty() {
        return None;
    }
    let (mt, mv) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let stt: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let stv: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum();
    let slope = if stt > 0.0 { stv / stt } else { 0.0 };
    Some((mv - slope * mt, slope))
}

impl FitCycle {
    /// The rows of `trace` with `t_start_s <= t < t_end_s`. The initial state is the start
    /// value of a straight line fitted to the first 50 ms (pressures) and 100 ms (angle,
    /// sampled at 100 Hz), with the boom at rest (omega = 0); segment cycles so that they
    /// start while the valve is closed.
    ///
    /// Needs the columns t_s, phi_rad, p_piston_mpa, valve_pct, and p_accumulator_mpa with
    /// the accumulator.
    pub fn from_trace(
        trace: &Trace,
        t_start_s: f64,
        t_end_s: f64,
        accumulator: bool,
        label: &str,
    ) -> Result<FitCycle> {
        let need = |name: &str| {
            trace.column(name).ok_or_else(|| {
                Error::Fit(format!(
                    "{label}: the trace has no column {name:?} (columns: {})",
                    trace
                        .columns()
                        .map(|(n, _)| n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
        };
        let (phi, p, valve) = (need(PHI_RAD)?, need(P_PISTON_MPA)?, need(VALVE_PCT)?);
        let pa = if accumulator {
            Some(need(P_ACCUMULATOR_MPA)?)
        } else {
            None
        };
        let t = trace.t_s();
        let rows: Vec<usize> = (0..t.len())
            .filter(|&i| t[i] >= t_start_s && t[i] < t_end_s)
            .collect();
        let (Some(&i0), Some(&i1)) = (rows.first(), rows.last()) else {
            return Err(Error::Fit(format!(
                "{label}: no samples between {t_start_s} s and {t_end_s} s"
            )));
        };
        let i1 = i1 + 1;
        if let Some(i) = (i0 + 1..i1).find(|&i| !(t[i] > t[i - 1])) {
            return Err(Error::Fit(format!(
                "{label}: time is not increasing at row {i} ({} s after {} s)",
                t[i],
                t[i - 1]
            )));
        }
        let window = |dt: f64| i0..(i0..i1).find(|&i| t[i] >= t[i0] + dt).unwrap_or(i1);
        let state = |name: &str, v: &[f64], dt: f64| {
            start_value(t, v, window(dt)).ok_or_else(|| {
                Error::Fit(format!(
                    "{label}: no finite {name} in the first {dt} s after {} s",
                    t[i0]
                ))
            })
        };
        let phi0 = state(PHI_RAD, phi, 0.1)?;
        // Held by the recuperation cylinder's check valve with the accumulator; else the
        // slope of phi (a start value, refined by the fit).
        let omega0 = if accumulator {
            0.0
        } else {
            start_line(t, phi, window(0.1)).map_or(0.0, |(_, s)| s)
        };
        let p0 = state(P_PISTON_MPA, p, 0.05)?;
        let pa0 = match pa {
            Some(pa) => state(P_ACCUMULATOR_MPA, pa, 0.05)?,
            None => f64::NAN,
        };
        let valve_samples = valve_corners(&t[i0..i1], &valve[i0..i1]);
        if valve_samples.is_empty() {
            return Err(Error::Fit(format!("{label}: no valve_pct samples")));
        }
        Ok(FitCycle {
            label: label.to_owned(),
            accumulator,
            initial: InitialState {
                t_s: t[i0],
                phi_rad: phi0,
                omega_rad_s: omega0,
                p_pa: p0 * MPA,
                p_accumulator_pa: pa0 * MPA,
                load: Load::FromHoldingPressure,
            },
            valve: valve_samples,
            t_s: t[i0..i1].to_vec(),
            p_piston_mpa: p[i0..i1].to_vec(),
            p_accumulator_mpa: pa.map(|pa| pa[i0..i1].to_vec()),
        })
    }

    /// The load to start from: the holding-pressure mass, or the parameter file's
    /// G_logs / g when the pressure does not hold a load.
    fn start_load(&self, params: &Params) -> f64 {
        match self.initial.load {
            Load::Mass(m) => m,
            Load::FromHoldingPressure => {
                scenario::load_mass_for_holding(params, self.initial.phi_rad, self.initial.p_pa)
                    .unwrap_or(params.g_logs / params.g)
            }
        }
    }
}

/// The valve command as (t, u in [-1, 1]) samples for [`scenario::simulate_inputs_at`]
/// from a column that may hold each value over several rows (the recording's loader holds
/// the 100 Hz valve frames on the 1 kHz pressure rows): the rows where the value changes,
/// and where a hold ends, one valve sample period (the median spacing of the changes
/// within ramps) before the change that ends it, which is where the sampled command was
/// last seen at the held value. Linear interpolation between them restores the ramps
/// instead of a staircase, without delaying their starts.
pub fn valve_corners(t: &[f64], valve_pct: &[f64]) -> Vec<(f64, f64)> {
    let rows: Vec<(f64, f64)> = t
        .iter()
        .zip(valve_pct)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(&t, &v)| (t, (v / 100.0).clamp(-1.0, 1.0)))
        .collect();
    let changes: Vec<usize> = (1..rows.len())
        .filter(|&i| rows[i].1 != rows[i - 1].1)
        .collect();
    let mut gaps: Vec<f64> = changes
        .windows(2)
        .map(|w| rows[w[1]].0 - rows[w[0]].0)
        .filter(|g| *g < 0.1)
        .collect();
    gaps.sort_by(f64::total_cmp);
    // Row spacing when nothing is held (a simulated trace changes every row).
    let row_dt = if rows.len() > 1 {
        (rows[rows.len() - 1].0 - rows[0].0) / (rows.len() - 1) as f64
    } else {
        0.0
    };
    let period = gaps
        .get(gaps.len() / 2)
        .copied()
        .unwrap_or(row_dt)
        .max(row_dt);
    let mut out: Vec<(f64, f64)> = Vec::new();
    let Some(&first) = rows.first() else {
        return out;
    };
    out.push(first);
    for &i in &changes {
        let (tc, u) = rows[i];
        let (tl, ul) = out.last().copied().unwrap_or(first);
        let hold_end = tc - period;
        if hold_end > tl + 0.5 * period {
            out.push((hold_end, ul));
        }
        out.push((tc, u));
    }
    if let Some(&last) = rows.last()
        && out.last().is_some_and(|l| l.0 < last.0)
    {
        out.push(last);
    }
    out
}

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The free parameters (keys of the parameter file, e.g. `E_red`, `d_ak`).
    pub free: Vec<String>,
    /// Integrator of the simulations (tighter than the default: finite differences of the
    /// residuals must see the parameters, not the solver's step choices).
    pub solver: SolverChoice,
    /// Highest rate of the residuals \[Hz\].
    pub max_rate_hz: f64,
    /// |correlation| above which two parameters are reported as not identifiable.
    pub correlation_limit: f64,
    /// Largest number of Jacobian evaluations (LM iterations).
    pub max_iterations: usize,
}

impl FitOptions {
    /// Defaults (adaptive solver at rtol 1e-8, 100 Hz, correlation limit 0.98, 50
    /// iterations) for the free parameters `free`.
    pub fn new(free: &[&str]) -> FitOptions {
        FitOptions {
            free: free.iter().map(|s| (*s).to_owned()).collect(),
            solver: SolverChoice::Adaptive { rtol: 1e-8 },
            max_rate_hz: 100.0,
            correlation_limit: 0.98,
            max_iterations: 50,
        }
    }
}

/// One free parameter after the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParameter {
    /// Key in the parameter file (for a load: `load[<cycle label>]`).
    pub name: String,
    /// SI unit.
    pub unit: String,
    /// Starting value.
    pub start: f64,
    /// Estimate.
    pub estimate: f64,
    /// Standard error, `None` when the parameter cannot be told apart from the data.
    pub standard_error: Option<f64>,
    /// Lower end of the 95 % interval (same condition).
    pub lower_95: Option<f64>,
    /// Upper end of the 95 % interval.
    pub upper_95: Option<f64>,
    /// Lower bound of the fit (parameter file).
    pub min: f64,
    /// Upper bound of the fit.
    pub max: f64,
    /// True when the estimate sits on a bound (its interval then means little).
    pub at_bound: bool,
}

/// Parameters the data cannot separate, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unidentifiable {
    /// The parameters involved.
    pub parameters: Vec<String>,
    /// Why ("correlation 0.9993", "J^T J is singular ...", "does not change the traces").
    pub reason: String,
}

/// Residual statistics of one pressure channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelFit {
    /// Estimated sensor noise (the weight) \[MPa\].
    pub noise_mpa: f64,
    /// RMS of simulated - measured at the start \[MPa\].
    pub start_rms_mpa: f64,
    /// RMS of simulated - measured at the optimum \[MPa\].
    pub rms_mpa: f64,
    /// Number of residuals.
    pub residuals: usize,
}

/// Progress of a fit, after each evaluation of the residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitProgress {
    /// Jacobian evaluations so far.
    pub iterations: usize,
    /// Residual evaluations so far.
    pub evaluations: usize,
    /// Weighted residual RMS of this evaluation.
    pub rms: f64,
}

/// The outcome of [`fit`].
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// The free parameters, in the order asked for.
    pub parameters: Vec<FittedParameter>,
    /// The load of each cycle (nuisance parameters) \[kg\].
    pub loads: Vec<FittedParameter>,
    /// Delay of the valve command \[s\] (a nuisance parameter: the time from a recorded
    /// command to the spool, plus the recording's sample alignment; the loader holds each
    /// 100 Hz valve value until the next 1 kHz pressure row, which alone delays it by up
    /// to 1 ms, enough to bias E_red by ~0.4 % at bench noise levels).
    pub valve_delay: FittedParameter,
    /// The fitted initial state of each cycle (load and start pressures are nuisance
    /// parameters of the fit: the measured start values carry the sensor noise, which
    /// would otherwise bias every later sample of the cycle).
    pub initial_states: Vec<InitialState>,
    /// Correlation matrix of the free parameters (row/column order of `parameters`);
    /// `None` when J^T J cannot be inverted.
    pub correlation: Option<Vec<Vec<f64>>>,
    /// Condition number of the unit-diagonal scaled J^T J (all unknowns).
    pub condition_number: f64,
    /// What cannot be told apart; empty when every free parameter is identifiable.
    pub unidentifiable: Vec<Unidentifiable>,
    /// Weighted residual RMS at the start (1 = the model explains the data to the noise).
    pub start_rms: f64,
    /// Weighted residual RMS at the optimum, sqrt(SSR / n).
    pub residual_rms: f64,
    /// Piston-side pressure channel.
    pub piston: ChannelFit,
    /// Accumulator pressure channel (when any cycle has the accumulator).
    pub accumulator: Option<ChannelFit>,
    /// Number of residuals n.
    pub residuals: usize,
    /// Number of cycles.
    pub cycles: usize,
    /// Levenberg-Marquardt iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Cycle simulations run.
    pub simulations: usize,
    /// Wall time \[s\].
    pub wall_time_s: f64,
    /// Why LM stopped (MINPACK's termination reason).
    pub termination: String,
    /// True when LM reports convergence.
    pub converged: bool,
    /// The parameters with the estimates (free parameters annotated with their fit).
    #[serde(skip)]
    pub fitted: Params,
}

impl FitReport {
    /// True when the named parameter was found not identifiable.
    pub fn is_unidentifiable(&self, name: &str) -> bool {
        self.unidentifiable
            .iter()
            .any(|u| u.parameters.iter().any(|p| p == name))
    }
}

/// A free parameter with its bounds.
#[derive(Debug, Clone)]
struct Free {
    key: String,
    lo: f64,
    hi: f64,
}

impl Free {
    fn value(&self, theta: f64) -> f64 {
        self.lo + (self.hi - self.lo) / (1.0 + (-theta).exp())
    }
    fn dvalue(&self, theta: f64) -> f64 {
        let s = 1.0 / (1.0 + (-theta).exp());
        (self.hi - self.lo) * s * (1.0 - s)
    }
    fn theta(&self, x: f64) -> f64 {
        // Keep the start strictly inside the bounds, where the transform is invertible.
        let s = ((x - self.lo) / (self.hi - self.lo)).clamp(1e-6, 1.0 - 1e-6);
        (s / (1.0 - s)).ln()
    }
}

/// Which samples of a cycle enter the residuals.
#[derive(Debug, Clone)]
struct Selected {
    times: Vec<f64>,
    /// (index into times, measured MPa, channel 0 piston / 1 accumulator).
    points: Vec<(usize, f64, usize)>,
}

/// What the residuals depend on (shared by the parallel simulations).
struct Core<'a> {
    base: &'a Params,
    cycles: &'a [FitCycle],
    selected: Vec<Selected>,
    free: Vec<Free>,
    sigma: [f64; 2],
    solver: SolverChoice,
    /// Start-value offsets after the loads: (cycle, 0 = p \[MPa\] / 1 = P_A \[MPa\] / 2 = phi'
    /// \[rad/s\] / 3 = phi \[rad\]); the last unknown is the valve delay \[s\].
    starts: Vec<(usize, usize)>,
}

/// The least-squares problem handed to the LM solver.
struct Problem<'a> {
    core: Core<'a>,
    theta: DVector<f64>,
    /// Residual norm returned for a point where a simulation fails (LM then shrinks the step).
    penalty: f64,
    iterations: Cell<usize>,
    evaluations: Cell<usize>,
    simulations: Cell<usize>,
    last_error: RefCell<Option<Error>>,
    progress: RefCell<&'a mut dyn FnMut(&FitProgress)>,
}

impl Core<'_> {
    fn n_free(&self) -> usize {
        self.free.len()
    }

    fn params_at(&self, theta: &DVector<f64>) -> Result<Params> {
        let mut p = self.base.clone();
        for (j, f) in self.free.iter().enumerate() {
            p.set(&f.key, f.value(theta[j]))?;
        }
        Ok(p)
    }

    fn load_at(&self, theta: &DVector<f64>, c: usize) -> f64 {
        theta[self.n_free() + c].exp()
    }

    /// Index of the valve delay in theta (the last unknown).
    fn delay_index(&self) -> usize {
        self.n_free() + self.cycles.len() + self.starts.len()
    }

    /// The cycle an unknown belongs to (`None` for one that moves every cycle: a free
    /// parameter or the valve delay).
    fn cycle_of(&self, k: usize) -> Option<usize> {
        let (nf, nc) = (self.n_free(), self.cycles.len());
        if k < nf || k >= self.delay_index() {
            None
        } else if k < nf + nc {
            Some(k - nf)
        } else {
            Some(self.starts[k - nf - nc].0)
        }
    }

    /// Initial state of cycle `c` at `theta` (measured start values + fitted offsets).
    fn initial_at(&self, theta: &DVector<f64>, c: usize) -> InitialState {
        let mut init = InitialState {
            load: Load::Mass(self.load_at(theta, c)),
            ..self.cycles[c].initial
        };
        let base = self.n_free() + self.cycles.len();
        for (e, &(cc, ch)) in self.starts.iter().enumerate() {
            if cc == c {
                let d = theta[base + e];
                match ch {
                    0 => init.p_pa += d * MPA,
                    1 => init.p_accumulator_pa += d * MPA,
                    2 => init.omega_rad_s += d,
                    _ => init.phi_rad += d,
                }
            }
        }
        init
    }

    /// Weighted residuals of cycle `c` at `theta`.
    fn cycle_residuals(&self, params: &Params, theta: &DVector<f64>, c: usize) -> Result<Vec<f64>> {
        let cycle = &self.cycles[c];
        let sel = &self.selected[c];
        let initial = self.initial_at(theta, c);
        let delay = theta[self.delay_index()];
        let valve: Vec<(f64, f64)> = cycle.valve.iter().map(|&(t, u)| (t + delay, u)).collect();
        // The residuals need the two pressures only: no flows, no energy integrals.
        let run = scenario::simulate_inputs_at_with_output(
            params,
            &initial,
            &valve,
            &sel.times,
            cycle.accumulator,
            self.solver,
            Output::StatesWithoutEnergies,
        )
        .map_err(|e| Error::FitCycle {
            label: cycle.label.clone(),
            source: Box::new(e),
        })?;
        let sim = [
            run.trace.column(P_PISTON_MPA).unwrap_or(&[]),
            run.trace.column(P_ACCUMULATOR_MPA).unwrap_or(&[]),
        ];
        sel.points
            .iter()
            .map(|&(i, meas, ch)| {
                sim[ch]
                    .get(i)
                    .map(|s| (s - meas) / self.sigma[ch])
                    .ok_or_else(|| {
                        Error::Fit(format!(
                            "{}: the simulation stopped before {} s",
                            cycle.label, sel.times[i]
                        ))
                    })
            })
            .collect()
    }

    fn all_residuals(&self, theta: &DVector<f64>) -> Result<Vec<Vec<f64>>> {
        let params = self.params_at(theta)?;
        (0..self.cycles.len())
            .into_par_iter()
            .map(|c| self.cycle_residuals(&params, theta, c))
            .collect()
    }

    fn residual_len(&self) -> usize {
        self.selected.iter().map(|s| s.points.len()).sum()
    }

    fn offsets(&self) -> Vec<usize> {
        let mut off = Vec::with_capacity(self.cycles.len());
        let mut o = 0;
        for s in &self.selected {
            off.push(o);
            o += s.points.len();
        }
        off
    }

    /// Jacobian of the weighted residuals in theta by central differences.
    fn jacobian_theta(&self, theta: &DVector<f64>) -> Result<DMatrix<f64>> {
        let nf = self.n_free();
        let nc = self.cycles.len();
        let n_par = self.delay_index() + 1;
        // (column, cycle) pairs: a free parameter or the valve delay moves every cycle, a
        // load or a start pressure only its own.
        let mut tasks: Vec<(usize, usize)> = Vec::new();
        for k in 0..n_par {
            match self.cycle_of(k) {
                Some(c) => tasks.push((k, c)),
                None => tasks.extend((0..nc).map(|c| (k, c))),
            }
        }
        // theta units: logistic (free), ln kg (load), MPa, rad/s, rad (start values), s
        // (delay).
        let step = |j: usize| if j < nf { 1e-3 } else { 1e-4 };
        let columns: Vec<(usize, usize, Vec<f64>)> = tasks
            .par_iter()
            .map(|&(j, c)| {
                let h = step(j);
                let mut plus = theta.clone();
                plus[j] += h;
                let mut minus = theta.clone();
                minus[j] -= h;
                let rp = self.cycle_residuals(&self.params_at(&plus)?, &plus, c)?;
                let rm = self.cycle_residuals(&self.params_at(&minus)?, &minus, c)?;
                let d: Vec<f64> = rp
                    .iter()
                    .zip(&rm)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect();
                Ok((j, c, d))
            })
            .collect::<Result<_>>()?;
        let off = self.offsets();
        let mut jac = DMatrix::zeros(self.residual_len(), n_par);
        for (j, c, d) in columns {
            for (k, v) in d.into_iter().enumerate() {
                jac[(off[c] + k, j)] = v;
            }
        }
        Ok(jac)
    }
}

impl Problem<'_> {
    fn all_residuals(&self, theta: &DVector<f64>) -> Result<Vec<Vec<f64>>> {
        self.simulations
            .set(self.simulations.get() + self.core.cycles.len());
        self.core.all_residuals(theta)
    }

    fn jacobian_theta(&self, theta: &DVector<f64>) -> Result<DMatrix<f64>> {
        let n = self.core.cycles.len();
        let own = n + self.core.starts.len();
        self.simulations
            .set(self.simulations.get() + 2 * (n * (self.core.free.len() + 1) + own));
        self.core.jacobian_theta(theta)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.evaluations.set(self.evaluations.get() + 1);
        let m = self.core.residual_len();
        let r = match self.all_residuals(&self.theta) {
            Ok(r) => DVector::from_iterator(m, r.into_iter().flatten()),
            Err(e) => {
                // A trial point where the model fails: a large residual makes LM reject
                // the step and shrink its trust region.
                *self.last_error.borrow_mut() = Some(e);
                DVector::from_element(m, self.penalty / (m as f64).sqrt())
            }
        };
        let rms = r.norm() / (m as f64).sqrt();
        let p = FitProgress {
            iterations: self.iterations.get(),
            evaluations: self.evaluations.get(),
            rms,
        };
        (self.progress.borrow_mut())(&p);
        Some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.iterations.set(self.iterations.get() + 1);
        match self.jacobian_theta(&self.theta) {
            Ok(j) => Some(j),
            Err(e) => {
                *self.last_error.borrow_mut() = Some(e);
                None
            }
        }
    }
}

/// Robust noise of a sampled signal: 1.4826 median |x_{i+1} - 2 x_i + x_{i-1}| / sqrt 6
/// (the MAD of white noise seen through second differences, whose variance is 6 sigma^2;
/// a linear trend cancels and slow curvature barely moves it).
pub fn noise_sigma(values: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = values
        .windows(3)
        .filter(|w| w.iter().all(|x| x.is_finite()))
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.4826 * *m / 6f64.sqrt())
}

/// Two-sided 95 % quantile of Student's t with `df` degrees of freedom (Cornish-Fisher
/// expansion about the normal 1.959964; within 3e-3 at df = 5 and 5e-4 from df = 10, and
/// a fit of a trace has thousands of degrees of freedom).
pub fn t_975(df: f64) -> f64 {
    let z: f64 = 1.959_963_984_540_054;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * df)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * df * df)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * df.powi(3))
}

/// Samples of every cycle that enter the residuals, at most `max_rate_hz`.
fn select(cycles: &[FitCycle], max_rate_hz: f64) -> Vec<Selected> {
    cycles
        .iter()
        .map(|c| {
            let n = c.t_s.len();
            let span = c.t_s[n - 1] - c.t_s[0];
            let dt = if n > 1 { span / (n - 1) as f64 } else { 1.0 };
            let stride = ((1.0 / max_rate_hz) / dt).floor().max(1.0) as usize;
            let mut times = Vec::new();
            let mut points = Vec::new();
            for i in (0..n).step_by(stride) {
                let k = times.len();
                let mut any = false;
                if c.p_piston_mpa[i].is_finite() {
                    points.push((k, c.p_piston_mpa[i], 0));
                    any = true;
                }
                if let Some(pa) = &c.p_accumulator_mpa
                    && pa[i].is_finite()
                {
                    points.push((k, pa[i], 1));
                    any = true;
                }
                if any {
                    times.push(c.t_s[i]);
                }
            }
            // Channel-major order inside a cycle is not needed: residual k is points[k].
            Selected { times, points }
        })
        .collect()
}

/// Fits `options.free` (and one load per cycle) to `cycles`, starting from `params`.
/// `progress` is called after every residual evaluation.
pub fn fit(
    params: &Params,
    cycles: &[FitCycle],
    options: &FitOptions,
    progress: &mut dyn FnMut(&FitProgress),
) -> Result<FitReport> {
    let started = Instant::now();
    if cycles.is_empty() {
        return Err(Error::Fit("no cycles to fit".into()));
    }
    let mut free = Vec::new();
    for key in &options.free {
        let entry = params.entries().get(key).ok_or_else(|| {
            Error::Fit(format!(
                "unknown free parameter {key:?}; the parameter file has {}",
                params
                    .entries()
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        if !(entry.max > entry.min) {
            return Err(Error::Fit(format!(
                "free parameter {key:?} has no room to move: bounds [{}, {}]",
                entry.min, entry.max
            )));
        }
        if free.iter().any(|f: &Free| &f.key == key) {
            return Err(Error::Fit(format!("free parameter {key:?} named twice")));
        }
        free.push(Free {
            key: key.clone(),
            lo: entry.min,
            hi: entry.max,
        });
    }
    // Noise per channel from the full-rate data of all cycles.
    let pooled = |get: &dyn Fn(&FitCycle) -> Option<&Vec<f64>>| -> Option<f64> {
        let sig: Vec<f64> = cycles
            .iter()
            .filter_map(|c| get(c).and_then(|v| noise_sigma(v)))
            .collect();
        (!sig.is_empty()).then(|| sig.iter().sum::<f64>() / sig.len() as f64)
    };
    // Floor: 1 kPa, the DBC resolution, so a noiseless signal does not get infinite weight.
    let sigma_p = pooled(&|c| Some(&c.p_piston_mpa)).unwrap_or(0.0).max(1e-3);
    let sigma_a = pooled(&|c| c.p_accumulator_mpa.as_ref());
    let selected = select(cycles, options.max_rate_hz);
    let mut starts = Vec::new();
    for (c, cycle) in cycles.iter().enumerate() {
        starts.push((c, 0));
        if cycle.accumulator {
            starts.push((c, 1));
        } else {
            // Without the accumulator nothing holds the boom between moves: it swings
            // (the stop transient rings for seconds), so its speed and angle at the start
            // are unknowns too.
            starts.push((c, 2));
            starts.push((c, 3));
        }
    }
    // + 1: the valve delay, starting at 0.
    let mut theta = DVector::zeros(free.len() + cycles.len() + starts.len() + 1);
    for (j, f) in free.iter().enumerate() {
        let x = params.get(&f.key).unwrap_or(f.lo);
        theta[j] = f.theta(x);
    }
    for (c, cycle) in cycles.iter().enumerate() {
        theta[free.len() + c] = cycle.start_load(params).ln();
    }
    let mut progress = progress;
    let mut problem = Problem {
        core: Core {
            base: params,
            cycles,
            selected,
            free: free.clone(),
            sigma: [sigma_p, sigma_a.unwrap_or(1.0).max(1e-3)],
            solver: options.solver,
            starts: starts.clone(),
        },
        theta: theta.clone(),
        penalty: f64::INFINITY,
        iterations: Cell::new(0),
        evaluations: Cell::new(0),
        simulations: Cell::new(0),
        last_error: RefCell::new(None),
        progress: RefCell::new(&mut progress),
    };
    let m = problem.core.residual_len();
    let n_par = theta.len();
    if m <= n_par {
        return Err(Error::Fit(format!(
            "{m} residuals for {n_par} unknowns ({} free parameters, {} loads, {} start \
             pressures, the valve delay): select more data",
            free.len(),
            cycles.len(),
            starts.len()
        )));
    }
    let start = problem.all_residuals(&theta)?;
    let start_flat: Vec<f64> = start.iter().flatten().copied().collect();
    let start_norm = start_flat.iter().map(|r| r * r).sum::<f64>().sqrt();
    problem.penalty = 10.0 * start_norm.max(1.0);
    let lm = LevenbergMarquardt::new()
        .with_ftol(1e-8)
        .with_xtol(1e-8)
        .with_gtol(1e-10)
        // Residual evaluations allowed: patience * (unknowns + 1) in MINPACK's convention.
        .with_patience(options.max_iterations.max(1) * 2 / (n_par + 1).max(1) + 2);
    let (problem, report) = lm.minimize(problem);
    let termination = format!("{:?}", report.termination);
    let converged = report.termination.was_successful();
    if let levenberg_marquardt::TerminationReason::User(_) = report.termination {
        return Err(Error::FitStopped {
            source: problem.last_error.take().map(Box::new),
        });
    }
    let theta = problem.theta.clone();
    let residuals = problem.all_residuals(&theta)?;
    let jac_theta = problem.jacobian_theta(&theta)?;
    // Jacobian in the parameters' own units: d r / d x = (d r / d theta) / (d x / d theta).
    let mut jac = jac_theta;
    let mut estimates = Vec::with_capacity(n_par);
    for (j, f) in free.iter().enumerate() {
        let dx = f.dvalue(theta[j]);
        jac.column_mut(j).scale_mut(1.0 / dx);
        estimates.push(f.value(theta[j]));
    }
    for c in 0..cycles.len() {
        let mass = theta[free.len() + c].exp();
        jac.column_mut(free.len() + c).scale_mut(1.0 / mass);
        estimates.push(mass);
    }
    for e in 0..starts.len() {
        estimates.push(theta[free.len() + cycles.len() + e]);
    }
    estimates.push(theta[n_par - 1]);
    let flat: Vec<f64> = residuals.iter().flatten().copied().collect();
    let ssr: f64 = flat.iter().map(|r| r * r).sum();
    let dof = (m - n_par) as f64;
    let s2 = ssr / dof;
    let names: Vec<String> = free
        .iter()
        .map(|f| f.key.clone())
        .chain(cycles.iter().map(|c| format!("load[{}]", c.label)))
        .chain(starts.iter().map(|&(c, ch)| {
            let what = ["p_start", "p_accumulator_start", "omega_start", "phi_start"][ch];
            format!("{what}[{}]", cycles[c].label)
        }))
        .chain(std::iter::once("valve_delay".to_owned()))
        .collect();
    let ident = identifiability(&jac, s2, &names, options.correlation_limit);
    let tq = t_975(dof);
    let blocked = |k: usize| {
        ident
            .unidentifiable
            .iter()
            .any(|u| u.parameters.contains(&names[k]))
    };
    let entry = |k: usize, start: f64, unit: String, lo: f64, hi: f64| {
        let est = estimates[k];
        let se = match &ident.cov {
            Some(cov) if !blocked(k) => Some(cov[(k, k)].max(0.0).sqrt()),
            _ => None,
        };
        FittedParameter {
            name: names[k].clone(),
            unit,
            start,
            estimate: est,
            standard_error: se,
            lower_95: se.map(|s| est - tq * s),
            upper_95: se.map(|s| est + tq * s),
            min: lo,
            max: hi,
            at_bound: hi.is_finite()
                && ((est - lo).abs() <= 1e-4 * (hi - lo) || (hi - est).abs() <= 1e-4 * (hi - lo)),
        }
    };
    let mut fitted = params.clone();
    let mut parameters = Vec::new();
    for (j, f) in free.iter().enumerate() {
        let unit = params
            .entries()
            .get(&f.key)
            .map(|e| e.unit.clone())
            .unwrap_or_default();
        let p = entry(j, params.get(&f.key).unwrap_or(f.lo), unit, f.lo, f.hi);
        fitted.set(&f.key, p.estimate)?;
        let how = match (p.standard_error, p.lower_95, p.upper_95) {
            (Some(se), Some(lo), Some(hi)) => {
                format!("se {se:.4e}, 95 % interval [{lo:.4e}, {hi:.4e}]")
            }
            _ => "not identifiable from these data (no standard error)".to_owned(),
        };
        fitted.annotate(
            &f.key,
            format!(
                "fitted by hydrobench fit to {} cycles ({m} residuals, weighted RMS {:.3}): {how}; started at {}",
                cycles.len(),
                (ssr / m as f64).sqrt(),
                p.start
            ),
        )?;
        parameters.push(p);
    }
    let loads = (0..cycles.len())
        .map(|c| {
            let k = free.len() + c;
            entry(
                k,
                cycles[c].start_load(params),
                "kg".into(),
                0.0,
                f64::INFINITY,
            )
        })
        .collect();
    let correlation = ident.cov.as_ref().map(|cov| {
        (0..free.len())
            .map(|i| {
                (0..free.len())
                    .map(|j| cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt())
                    .collect()
            })
            .collect()
    });
    let channel = |ch: usize, sigma: f64| -> Option<ChannelFit> {
        let mut n = 0usize;
        let (mut s0, mut s1) = (0.0, 0.0);
        for (c, sel) in problem.core.selected.iter().enumerate() {
            for (k, &(_, _, chk)) in sel.points.iter().enumerate() {
                if chk == ch {
                    n += 1;
                    s0 += (start[c][k] * sigma).powi(2);
                    s1 += (residuals[c][k] * sigma).powi(2);
                }
            }
        }
        (n > 0).then(|| ChannelFit {
            noise_mpa: sigma,
            start_rms_mpa: (s0 / n as f64).sqrt(),
            rms_mpa: (s1 / n as f64).sqrt(),
            residuals: n,
        })
    };
    let piston = channel(0, problem.core.sigma[0]).ok_or_else(|| {
        Error::Fit("no finite piston-side pressure samples in the selected cycles".into())
    })?;
    let accumulator = channel(1, problem.core.sigma[1]);
    let valve_delay = entry(n_par - 1, 0.0, "s".into(), f64::NEG_INFINITY, f64::INFINITY);
    let initial_states = (0..cycles.len())
        .map(|c| problem.core.initial_at(&theta, c))
        .collect();
    Ok(FitReport {
        parameters,
        loads,
        valve_delay,
        initial_states,
        correlation,
        condition_number: ident.condition,
        unidentifiable: ident.unidentifiable,
        start_rms: start_norm / (m as f64).sqrt(),
        residual_rms: (ssr / m as f64).sqrt(),
        piston,
        accumulator,
        residuals: m,
        cycles: cycles.len(),
        iterations: problem.iterations.get(),
        evaluations: problem.evaluations.get(),
        simulations: problem.simulations.get(),
        wall_time_s: started.elapsed().as_secs_f64(),
        termination,
        converged,
        fitted,
    })
}

struct Identifiability {
    cov: Option<DMatrix<f64>>,
    condition: f64,
    unidentifiable: Vec<Unidentifiable>,
}

/// Covariance s^2 (J^T J)^-1 and what cannot be told apart (see the module docs).
fn identifiability(jac: &DMatrix<f64>, s2: f64, names: &[String], limit: f64) -> Identifiability {
    let jtj = jac.transpose() * jac;
    let n = jtj.nrows();
    let mut unidentifiable = Vec::new();
    let diag: Vec<f64> = (0..n).map(|i| jtj[(i, i)]).collect();
    for (i, d) in diag.iter().enumerate() {
        if !(*d > 0.0) {
            unidentifiable.push(Unidentifiable {
                parameters: vec![names[i].clone()],
                reason: "does not change the fitted traces (zero sensitivity)".into(),
            });
        }
    }
    if !unidentifiable.is_empty() {
        return Identifiability {
            cov: None,
            condition: f64::INFINITY,
            unidentifiable,
        };
    }
    let d: Vec<f64> = diag.iter().map(|v| v.sqrt()).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| jtj[(i, j)] / (d[i] * d[j]));
    let eig = scaled.clone().symmetric_eigen();
    let (mut kmin, mut kmax) = (0, 0);
    for k in 0..n {
        if eig.eigenvalues[k] < eig.eigenvalues[kmin] {
            kmin = k;
        }
        if eig.eigenvalues[k] > eig.eigenvalues[kmax] {
            kmax = k;
        }
    }
    let (lmin, lmax) = (eig.eigenvalues[kmin], eig.eigenvalues[kmax]);
    let condition = if lmin > 0.0 {
        lmax / lmin
    } else {
        f64::INFINITY
    };
    if !(condition < 1e12) {
        let v = eig.eigenvectors.column(kmin);
        let involved: Vec<usize> = (0..n).filter(|&k| v[k].abs() > 0.2).collect();
        unidentifiable.push(Unidentifiable {
            parameters: involved.iter().map(|&k| names[k].clone()).collect(),
            reason: format!(
                "J^T J is (near-)singular (condition number {condition:.3e}): one combination \
                 of these parameters does not change the traces"
            ),
        });
        // The others get their standard errors with these held at their estimates.
        let keep: Vec<usize> = (0..n).filter(|k| !involved.contains(k)).collect();
        let mut cov = None;
        if !keep.is_empty() && keep.len() < n {
            let sub_names: Vec<String> = keep.iter().map(|&k| names[k].clone()).collect();
            let sub = identifiability(&jac.select_columns(keep.iter()), s2, &sub_names, limit);
            unidentifiable.extend(sub.unidentifiable);
            cov = sub.cov.map(|c| {
                let pos = |i: usize| keep.iter().position(|&k| k == i);
                DMatrix::from_fn(n, n, |i, j| match (pos(i), pos(j)) {
                    (Some(a), Some(b)) => c[(a, b)],
                    _ => f64::NAN,
                })
            });
        }
        return Identifiability {
            cov,
            condition,
            unidentifiable,
        };
    }
    let Some(inv) = scaled.try_inverse() else {
        unidentifiable.push(Unidentifiable {
            parameters: names.to_vec(),
            reason: "J^T J cannot be inverted".into(),
        });
        return Identifiability {
            cov: None,
            condition,
            unidentifiable,
        };
    };
    let cov = DMatrix::from_fn(n, n, |i, j| s2 * inv[(i, j)] / (d[i] * d[j]));
    for i in 0..n {
        for j in i + 1..n {
            let r = cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt();
            if r.abs() > limit {
                unidentifiable.push(Unidentifiable {
                    parameters: vec![names[i].clone(), names[j].clone()],
                    reason: format!(
                        "correlation {r:.4} (limit {limit}): cannot be told apart from the data"
                    ),
                });
            }
        }
    }
    Identifiability {
        cov: Some(cov),
        condition,
        unidentifiable,
    }
}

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
            scenario::simulate_inputs_at_with_output(
                params,
                initial,
                &valve,
                &c.t_s,
                c.accumulator,
                solver,
                Output::StatesWithoutEnergies,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantile_matches_tables() {
        // scipy.stats.t.ppf(0.975, [5, 10, 30, 1000]) = 2.570582, 2.228139, 2.042272, 1.962339
        for (df, q) in [
            (5.0, 2.570_582),
            (10.0, 2.228_139),
            (30.0, 2.042_272),
            (1000.0, 1.962_339),
        ] {
            let tol = if df < 10.0 { 4e-3 } else { 5e-4 };
            assert!((t_975(df) - q).abs() < tol, "df {df}: {} vs {q}", t_975(df));
        }
    }

    #[test]
    fn noise_of_a_ramp_with_alternating_noise() {
        // x_i = 0.001 i + 0.02 (-1)^i: every second difference is -+0.08 (the ramp
        // cancels), so sigma = 1.4826 * 0.08 / sqrt 6 = 0.048422.
        let x: Vec<f64> = (0..100)
            .map(|i| 0.001 * i as f64 + if i % 2 == 0 { 0.02 } else { -0.02 })
            .collect();
        let s = noise_sigma(&x).expect("values");
        assert!((s - 0.048_422).abs() < 1e-6, "{s}");
    }

    #[test]
    fn held_valve_samples_become_a_ramp() {
        // 1 kHz rows holding 100 Hz values: 0 until 0.1 s, then 10 % steps every 10 ms up
        // to 50 %, held to 0.2 s. Corners: start, end of the hold one period (10 ms)
        // before the first change (0.090), each change, and the last row.
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.001).collect();
        let v: Vec<f64> = (0..200usize)
            .map(|i| {
                if i < 100 {
                    0.0
                } else {
                    ((i - 100) / 10 + 1).min(5) as f64 * 10.0
                }
            })
            .collect();
        let c = valve_corners(&t, &v);
        let times: Vec<String> = c.iter().map(|(t, _)| format!("{t:.3}")).collect();
        assert_eq!(
            times,
            [
                "0.000", "0.090", "0.100", "0.110", "0.120", "0.130", "0.140", "0.199"
            ],
            "{c:?}"
        );
        assert_eq!(c[7].1, 0.5);
    }

    #[test]
    fn logistic_transform_round_trips_inside_the_bounds() {
        let f = Free {
            key: "x".into(),
            lo: 5e8,
            hi: 1.7e9,
        };
        let th = f.theta(1.0e9);
        assert!((f.value(th) - 1.0e9).abs() < 1e-3);
        let h = 1e-6;
        let d = (f.value(th + h) - f.value(th - h)) / (2.0 * h);
        assert!((d / f.dvalue(th) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn two_parameters_with_the_same_effect_are_reported() {
        // Columns 1 and 2 of J equal up to 0.1 %: correlation ~ -1.
        let jac = DMatrix::from_fn(50, 3, |i, j| {
            let x = i as f64 / 10.0;
            match j {
                0 => x.sin(),
                1 => x.cos(),
                _ => 2.0 * x.cos() * (1.0 + 1e-3 * (x * 7.0).sin()),
            }
        });
        let names = ["a".to_owned(), "b".to_owned(), "c".to_owned()];
        let id = identifiability(&jac, 1.0, &names, 0.98);
        assert_eq!(id.unidentifiable.len(), 1, "{:?}", id.unidentifiable);
        assert_eq!(id.unidentifiable[0].parameters, ["b", "c"]);
        // Exactly equal columns: singular, named by the null vector.
        let jac = DMatrix::from_fn(50, 3, |i, j| {
            let x = i as f64 / 10.0;
            if j == 0 { x.sin() } else { x.cos() }
        });
        let id = identifiability(&jac, 1.0, &names, 0.98);
        assert_eq!(id.unidentifiable[0].parameters, ["b", "c"]);
        // a keeps its variance with b, c held: 1 / sum sin^2(i/10), i < 50 = 1/25.895748
        // = 0.0386164 (python3: sum(math.sin(i/10)**2 for i in range(50))).
        let cov = id.cov.expect("a is identifiable");
        assert!((cov[(0, 0)] - 0.038_616_4).abs() < 1e-7, "{}", cov[(0, 0)]);
        assert!(cov[(1, 1)].is_nan() && cov[(2, 2)].is_nan());
    }
}
