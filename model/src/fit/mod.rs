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
//! The parts: the options and the driver [`fit`] (here), a recorded cycle as the fit takes
//! it (`cycle`: [`FitCycle`], [`valve_corners`]), the least-squares problem (`problem`: the
//! unknowns' transforms, the residuals and their Jacobian, [`noise_sigma`]), that problem
//! reduced cycle by cycle to a few rows before LM factors it (`reduced`), the report and
//! the identifiability check (`report`), and the replay of cycles for a check (`check`:
//! [`replay`]).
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

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::DVector;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::scenario::SolverChoice;

mod check;
mod combination;
mod cycle;
mod problem;
mod reduced;
mod report;

pub use check::{Replay, replay};
pub use combination::{Combination, NotIdentifiable};
pub use cycle::{FitCycle, valve_corners};
pub use problem::noise_sigma;
pub use report::{ChannelFit, FitReport, FittedParameter, Unidentifiable, t_975};

use combination::{Pair, collinear_pair};
use problem::{Core, Free, Problem, select};
use report::identifiability;

/// Pa per MPa.
const MPA: f64 = 1e6;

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
    /// Stop after the first Jacobian when two free parameters' estimates correlate beyond
    /// this |r| (the other unknowns free), with [`Error::NotIdentifiable`]: the
    /// combination the data determine (fitted with one of the two held), no estimate of
    /// either alone. `None`: fit on and mark them in [`FitReport::unidentifiable`].
    /// `hydrobench fit` uses [`STOP_IF_CORRELATED`].
    pub stop_if_correlated: Option<f64>,
}

/// The |correlation| on the first Jacobian beyond which `hydrobench fit` stops
/// ([`FitOptions::stop_if_correlated`]): P0 and V0 of runs that never empty the accumulator
/// correlate -1.000 to three digits.
pub const STOP_IF_CORRELATED: f64 = 0.99;

impl FitOptions {
    /// Defaults (adaptive solver at rtol 1e-8, 100 Hz, correlation limit 0.98, 50
    /// iterations, no stop on the first Jacobian) for the free parameters `free`.
    pub fn new(free: &[&str]) -> FitOptions {
        FitOptions {
            free: free.iter().map(|s| (*s).to_owned()).collect(),
            solver: SolverChoice::Adaptive { rtol: 1e-8 },
            max_rate_hz: 100.0,
            correlation_limit: 0.98,
            max_iterations: 50,
            stop_if_correlated: None,
        }
    }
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
        seen: RefCell::new(Vec::new()),
        last_jacobian: RefCell::new(None),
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
    if let Some(limit) = options.stop_if_correlated
        && free.len() >= 2
    {
        // The free columns in log units, d r / d ln x = (d r / d theta) x / (d x / d theta):
        // a * b^c then shows as L_b = c L_a.
        // The reduced S has J's Gram matrix, all the check takes from J.
        let mut jac = problem.reduced(&theta)?.s;
        for (j, f) in free.iter().enumerate() {
            jac.column_mut(j)
                .scale_mut(f.value(theta[j]) / f.dvalue(theta[j]));
        }
        if let Some(pair) = collinear_pair(&jac, free.len(), limit) {
            let first = problem.simulations.get();
            drop(problem);
            let verdict = Held {
                params,
                cycles,
                options,
                free: &free,
                limit,
            };
            return Err(verdict.not_identifiable(pair, first, started, progress));
        }
    }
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
    // Jacobian in the parameters' own units: d r / d x = (d r / d theta) / (d x / d theta);
    // the reduced S has J's Gram matrix, all the identifiability check takes from J.
    let mut jac = problem.reduced(&theta)?.s;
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

/// What a fit stopped on the first Jacobian needs to state its verdict.
struct Held<'a> {
    params: &'a Params,
    cycles: &'a [FitCycle],
    options: &'a FitOptions,
    free: &'a [Free],
    limit: f64,
}

impl Held<'_> {
    /// The verdict on `pair`: a fitted with b held at its start (every other unknown
    /// free), the combination a * b^c and what would separate the two; or the error of
    /// that fit. `simulations` were run before.
    fn not_identifiable(
        &self,
        pair: Pair,
        simulations: usize,
        started: Instant,
        progress: &mut dyn FnMut(&FitProgress),
    ) -> Error {
        let (mut a, mut b, mut c) = (
            self.free[pair.a].key.as_str(),
            self.free[pair.b].key.as_str(),
            pair.exponent,
        );
        let gas = [a, b] == ["P0", "V0"] || [a, b] == ["V0", "P0"];
        if gas && a == "P0" {
            (a, b, c) = (b, a, 1.0 / c);
        }
        let held_value = self.params.get(b).unwrap_or(f64::NAN);
        let reduced = FitOptions {
            free: self
                .options
                .free
                .iter()
                .filter(|k| k.as_str() != b)
                .cloned()
                .collect(),
            ..self.options.clone()
        };
        let report = match fit(self.params, self.cycles, &reduced, progress) {
            Ok(r) => r,
            Err(e) => return e,
        };
        let Some(at_held) = report.parameters.iter().find(|p| p.name == a).cloned() else {
            return Error::Fit(format!("{a} is missing from the fit with {b} held"));
        };
        // The gas law (eq. 1, third line): V_gas = V0 (P0 / P_A)^(1/K), so above P0 the
        // pressures see V0 P0^(1/K) alone.
        let exponent = if gas { 1.0 / self.params.k } else { c };
        let scale = held_value.powf(exponent);
        let unit = |key: &str| {
            self.params
                .entries()
                .get(key)
                .map(|e| e.unit.clone())
                .unwrap_or_default()
        };
        let separate_with = if gas {
            let lowest = self
                .cycles
                .iter()
                .filter_map(|c| c.p_accumulator_mpa.as_ref())
                .flatten()
                .copied()
                .filter(|v| v.is_finite())
                .fold(f64::INFINITY, f64::min);
            format!(
                "a run that empties the accumulator below its precharge P0: above P0 the gas \
                 law (eq. 1) sees only V0 P0^(1/K), and the recorded accumulator pressure \
                 never fell below {lowest:.2} MPa (P0 held at {:.2} MPa)",
                held_value / MPA
            )
        } else if [a, b] == ["V_sum", "E_red"] || [a, b] == ["E_red", "V_sum"] {
            "no recording can: only V_sum / E_red enters the equations (eq. 1, the line's \
             compliance); fix one of them in the parameter file and fit the other"
                .to_owned()
        } else {
            format!(
                "a recording in which {a} and {b} change the pressures differently (other \
                 moves, loads or pressures than these), or {b} fixed in the parameter file"
            )
        };
        let exp_text = format!("{exponent:.4}");
        Error::NotIdentifiable(Box::new(NotIdentifiable {
            parameters: [a.to_owned(), b.to_owned()],
            correlation: pair.correlation,
            limit: self.limit,
            combination: Combination {
                expression: if gas {
                    "V0 * P0^(1/K)".to_owned()
                } else {
                    format!("{a} * {b}^{exp_text}")
                },
                parameter: a.to_owned(),
                held: b.to_owned(),
                exponent,
                exponent_from_data: c,
                value: at_held.estimate * scale,
                standard_error: at_held.standard_error.map(|se| se * scale),
                unit: format!("{} {}^{exp_text}", unit(a), unit(b)),
                held_value,
                at_held,
            },
            separate_with,
            simulations: simulations + report.simulations,
            wall_time_s: started.elapsed().as_secs_f64(),
        }))
    }
}
