//! Design optimisation on the recorded cycles: which accumulator (V0, P0), damper bore
//! d_ak and recuperation cylinder d_p, within the parameter file's bounds and the named
//! constraints, lowers the peak pressure or raises the energy the accumulator returns,
//! and how sure the answer is.
//!
//! A design is judged on the operator's own cycles: each recorded cycle replayed by the
//! paper's model (eqs. 1-3) with its recorded valve command and the load, start state and
//! valve delay the fit found for it ([`figures::replay`]), then measured as the analysis
//! measures a recording ([`figures::measure`]). The figures over all cycles
//! ([`Figures`]) give the objective (mean cycle peak, or mean energy share) and the
//! constraints ([`constraint`]). [`Problem::optimise`] searches the box of the free parameters by
//! Nelder-Mead (argmin) with an exact penalty for the constraints; a catalogue of V0 sizes
//! makes V0 discrete (one search per size). [`uncertainty`] samples the fit's covariance
//! and adds the recordings' residual scatter for a 95 % prediction interval;
//! [`pareto`] gives the front of peak against energy share.
//!
//! ```no_run
//! use hydrobench_analyse::design::{Objective, Problem, constraint::{Constraint, with_defaults}};
//! # fn cycles() -> Vec<hydrobench_analyse::design::figures::DesignCycle> { unimplemented!() }
//! let params = hydrobench_model::params::Params::lv184a10()?;
//! let constraints = with_defaults(vec![Constraint::parse("energy_share>=0.25")?]);
//! let problem = Problem::new(&params, &["V0", "P0", "d_ak"], None, cycles(), constraints,
//!     Objective::Peak, &|| {})?;
//! let best = problem.optimise(&|| {})?;
//! println!("{:?} -> {:.2} MPa", best.values, best.figures.peak_mpa);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod constraint;
pub mod figures;
pub mod pareto;
pub mod uncertainty;

use std::sync::Mutex;

use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use hydrobench_model::params::Params;
use serde::Serialize;

use crate::{Error, Result};

pub use constraint::{Constraint, ConstraintStatus, Figures, Metric};
use figures::DesignCycle;

/// The parameters a design may change.
pub const DESIGN_KEYS: [&str; 4] = ["V0", "P0", "d_ak", "d_p"];

/// What the design minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The mean cycle peak of the piston-side pressure.
    Peak,
    /// The mean energy share of the accumulator, maximised.
    Energy,
    /// The front of both ([`pareto`]).
    Pareto,
}

impl std::str::FromStr for Objective {
    type Err = Error;
    fn from_str(s: &str) -> Result<Objective> {
        match s {
            "peak" => Ok(Objective::Peak),
            "energy" => Ok(Objective::Energy),
            "pareto" => Ok(Objective::Pareto),
            _ => Err(Error::Design(format!(
                "objective {s:?}: expected peak, energy or pareto"
            ))),
        }
    }
}

/// One free parameter of the design and its range (SI, from the parameter file's bounds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreeParameter {
    /// The parameter file's key.
    pub key: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Catalogue sizes inside the bounds, when the parameter is discrete (V0 with `--sizes`).
    pub sizes: Option<Vec<f64>>,
}

/// A design and its figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// Values of the free parameters, in their order (SI).
    pub values: Vec<f64>,
    /// Its figures on the cycles.
    pub figures: Figures,
    /// Sum of its constraints' violations (0 when feasible).
    pub violation: f64,
}

/// A design problem on recorded cycles.
pub struct Problem {
    /// The parameters the designs start from (the fitted file).
    pub params: Params,
    /// The free parameters.
    pub free: Vec<FreeParameter>,
    /// The cycles.
    pub cycles: Vec<DesignCycle>,
    /// The constraints (defaults and given).
    pub constraints: Vec<Constraint>,
    /// The objective.
    pub objective: Objective,
    /// The baseline design (the file's values) on the cycles.
    pub baseline: Design,
    target_angles: Vec<f64>,
    baseline_lift_s: Vec<f64>,
    archive: Mutex<Vec<Design>>,
}

impl Problem {
    /// Poses the problem: `free` keys of [`DESIGN_KEYS`] (case does not matter), `v0_sizes`
    /// catalogue volumes \[m^3\] (kept inside V0's bounds), the baseline replayed on
    /// `cycles`. `tick` is called after each cycle replayed.
    ///
    /// Errors: an unknown or repeated free parameter, sizes without V0 free or none inside
    /// its bounds, no cycle, a baseline that cannot be replayed, a precharge rule that no P0
    /// within its bounds can keep.
    pub fn new(
        params: &Params,
        free: &[&str],
        v0_sizes: Option<&[f64]>,
        cycles: Vec<DesignCycle>,
        constraints: Vec<Constraint>,
        objective: Objective,
        tick: &(dyn Fn() + Sync),
    ) -> Result<Problem> {
        let mut keys: Vec<FreeParameter> = Vec::new();
        for name in free {
            let key = DESIGN_KEYS
                .into_iter()
                .find(|k| k.eq_ignore_ascii_case(name.trim()))
                .ok_or_else(|| {
                    Error::Design(format!(
                        "--free: {name:?} is not a design parameter; a design may change {}",
                        DESIGN_KEYS.join(", ")
                    ))
                })?;
            if keys.iter().any(|k| k.key == key) {
                return Err(Error::Design(format!("--free: {key} is named twice")));
            }
            let e = params
                .entries()
                .get(key)
                .ok_or_else(|| Error::Design(format!("the parameter file has no entry {key}")))?;
            keys.push(FreeParameter {
                key: key.to_owned(),
                min: e.min,
                max: e.max,
                sizes: None,
            });
        }
        if keys.is_empty() {
            return Err(Error::Design("--free names no parameter".into()));
        }
        if let Some(sizes) = v0_sizes {
            let v0 = keys.iter_mut().find(|k| k.key == "V0").ok_or_else(|| {
                Error::Design("--sizes gives V0 sizes, but V0 is not free".into())
            })?;
            let inside: Vec<f64> = sizes
                .iter()
                .copied()
                .filter(|s| *s >= v0.min && *s <= v0.max)
                .collect();
            if inside.is_empty() {
                return Err(Error::Design(format!(
                    "--sizes: no size inside V0's bounds [{} L, {} L]",
                    v0.min * 1e3,
                    v0.max * 1e3
                )));
            }
            v0.sizes = Some(inside);
        }
        if cycles.is_empty() {
            return Err(Error::NoCycle);
        }
        let base = figures::replay_all(params, &cycles, None)?;
        tick();
        let target_angles: Vec<f64> = base.iter().map(|f| f.lift_angle_rad).collect();
        let baseline_lift_s: Vec<f64> = base.iter().map(|f| f.lift_time_s).collect();
        let figures = Figures::of(base, &baseline_lift_s, params.p_relief, params.p0);
        let values = keys
            .iter()
            .map(|k| params.get(&k.key).unwrap_or(f64::NAN))
            .collect();
        let violation = constraint::total_violation(&constraints, &figures);
        let problem = Problem {
            params: params.clone(),
            free: keys,
            cycles,
            constraints,
            objective,
            baseline: Design {
                values,
                figures,
                violation,
            },
            target_angles,
            baseline_lift_s,
            archive: Mutex::new(Vec::new()),
        };
        problem.check_precharge_rule()?;
        Ok(problem)
    }

    /// A precharge bound no P0 can keep is bad input (the bounds leave no design), not an
    /// infeasible search: P0's lowest value against the lowest working pressure.
    fn check_precharge_rule(&self) -> Result<()> {
        let p_min = self.baseline.figures.p_lift_min_mpa;
        let lowest_p0 = self
            .free
            .iter()
            .find(|k| k.key == "P0")
            .map_or(self.params.p0, |k| k.min);
        for c in &self.constraints {
            if c.metric == Metric::PrechargeRatio && c.violation(lowest_p0 / 1e6 / p_min) > 0.0 {
                return Err(Error::Design(format!(
                    "no design can keep {} ({}): the lowest working pressure on these cycles \
                     is {p_min:.3} MPa, so P0 <= {:.3} MPa, but P0 {} {:.3} MPa",
                    c.name(),
                    c.source,
                    c.bound * p_min,
                    if self.free.iter().any(|k| k.key == "P0") {
                        "is bounded below by"
                    } else {
                        "is fixed at"
                    },
                    lowest_p0 / 1e6
                )));
            }
        }
        Ok(())
    }

    /// The parameters with the free ones at `values` (SI).
    pub fn params_at(&self, values: &[f64]) -> Result<Params> {
        let mut p = self.params.clone();
        for (k, v) in self.free.iter().zip(values) {
            p.set(&k.key, *v)
                .map_err(|e| Error::Design(format!("{} = {v}: {e}", k.key)))?;
        }
        Ok(p)
    }

    /// The design at `values` (SI) replayed on every cycle with `params` as the rest of
    /// the model (the problem's, or a sample of the fit's uncertainty).
    pub fn evaluate_with(&self, params: &Params, values: &[f64]) -> Result<Design> {
        let mut p = params.clone();
        for (k, v) in self.free.iter().zip(values) {
            p.set(&k.key, *v)
                .map_err(|e| Error::Design(format!("{} = {v}: {e}", k.key)))?;
        }
        let per = figures::replay_all(&p, &self.cycles, Some(&self.target_angles))?;
        let figures = Figures::of(per, &self.baseline_lift_s, p.p_relief, p.p0);
        let violation = constraint::total_violation(&self.constraints, &figures);
        Ok(Design {
            values: values.to_vec(),
            figures,
            violation,
        })
    }

    /// The design at `values` with the problem's parameters.
    pub fn evaluate(&self, values: &[f64]) -> Result<Design> {
        self.evaluate_with(&self.params, values)
    }

    /// The objective to minimise (MPa for the peak; the share in units of 0.05, the
    /// constraints' scale, negated for the energy).
    pub fn objective_value(&self, f: &Figures) -> f64 {
        objective_value(self.objective, f)
    }

    /// Every design evaluated so far (the searches' archive, for the Pareto front).
    pub fn archive(&self) -> Vec<Design> {
        self.archive.lock().map(|a| a.clone()).unwrap_or_default()
    }
}

/// The value `objective` minimises at `f`.
pub fn objective_value(objective: Objective, f: &Figures) -> f64 {
    {
        match objective {
            Objective::Energy => -f.energy_share / 0.05,
            Objective::Peak | Objective::Pareto => f.peak_mpa,
        }
    }
}

impl Problem {
    /// The constraints' status at `design`.
    pub fn status(&self, design: &Design) -> Vec<ConstraintStatus> {
        constraint::status(&self.constraints, &design.figures)
    }

    /// The best design: Nelder-Mead from the baseline (clamped into the box), once per
    /// catalogue size when V0 is discrete; the feasible design with the best objective,
    /// else the one with the least violation (the caller reports it infeasible). `tick`:
    /// after each design evaluated.
    pub fn optimise(&self, tick: &(dyn Fn() + Sync)) -> Result<Design> {
        let discrete = self.free.iter().position(|k| k.sizes.is_some());
        let mut runs: Vec<Option<f64>> = vec![None];
        if let Some(i) = discrete {
            runs = self.free[i]
                .sizes
                .iter()
                .flatten()
                .map(|s| Some(*s))
                .collect();
        }
        let mut best: Option<Design> = None;
        for size in runs {
            let d = self.search(self.objective, discrete.zip(size), None, tick)?;
            best = Some(match best {
                Some(b) if !self.better(self.objective, &d, &b) => b,
                _ => d,
            });
        }
        best.ok_or(Error::NoCycle)
    }

    /// True when `a` is better than `b`: feasible before infeasible, then the objective,
    /// the violation among infeasible ones.
    pub fn better(&self, objective: Objective, a: &Design, b: &Design) -> bool {
        let feasible = |d: &Design| d.violation <= constraint::TOLERANCE;
        match (feasible(a), feasible(b)) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => {
                objective_value(objective, &a.figures) < objective_value(objective, &b.figures)
            }
            (false, false) => a.violation < b.violation,
        }
    }

    /// One Nelder-Mead search in the unit cube of the continuous parameters, `fixed` one
    /// parameter at a value; `extra` a further constraint (the Pareto front's).
    pub fn search(
        &self,
        objective: Objective,
        fixed: Option<(usize, f64)>,
        extra: Option<&Constraint>,
        tick: &(dyn Fn() + Sync),
    ) -> Result<Design> {
        let moving: Vec<usize> = (0..self.free.len())
            .filter(|i| fixed.is_none_or(|(j, _)| j != *i))
            .collect();
        let to_values = |u: &[f64]| -> Vec<f64> {
            let mut v = self.baseline.values.clone();
            for (&i, &x) in moving.iter().zip(u) {
                let k = &self.free[i];
                v[i] = k.min + x.clamp(0.0, 1.0) * (k.max - k.min);
            }
            if let Some((j, s)) = fixed {
                v[j] = s;
            }
            v
        };
        let start: Vec<f64> = moving
            .iter()
            .map(|&i| {
                let k = &self.free[i];
                ((self.baseline.values[i] - k.min) / (k.max - k.min)).clamp(0.05, 0.95)
            })
            .collect();
        let cost = Cost {
            problem: self,
            objective,
            to_values: &to_values,
            extra,
            tick,
            seen: Mutex::new(Vec::new()),
        };
        if !moving.is_empty() {
            let mut simplex = vec![start.clone()];
            for j in 0..start.len() {
                let mut v = start.clone();
                v[j] += if v[j] > 0.5 { -0.25 } else { 0.25 };
                simplex.push(v);
            }
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-3)
                .map_err(|e| Error::Design(format!("the optimiser: {e}")))?;
            Executor::new(&cost, solver)
                .configure(|s| s.max_iters(MAX_ITERATIONS))
                .run()
                .map_err(|e| Error::Design(format!("the optimiser: {e}")))?;
        } else {
            (&cost)
                .cost(&start)
                .map_err(|e| Error::Design(format!("the optimiser: {e}")))?;
        }
        let seen = cost.seen.into_inner().unwrap_or_default();
        let mut best: Option<Design> = None;
        for d in seen {
            let with_extra = Design {
                violation: d.violation
                    + extra.map_or(0.0, |c| c.violation(d.figures.get(c.metric))),
                ..d
            };
            best = Some(match best {
                Some(b) if !self.better(objective, &with_extra, &b) => b,
                _ => with_extra,
            });
        }
        best.ok_or_else(|| Error::Design("no design could be replayed".into()))
    }
}

/// Largest number of Nelder-Mead iterations of one search.
pub const MAX_ITERATIONS: u64 = 60;

/// Penalty per unit of violation (MPa, or 0.05 of a share): an exact penalty, larger than
/// any gain in the objective a unit of violation buys on this stand.
const PENALTY: f64 = 20.0;

struct Cost<'a> {
    problem: &'a Problem,
    objective: Objective,
    to_values: &'a (dyn Fn(&[f64]) -> Vec<f64> + Sync),
    extra: Option<&'a Constraint>,
    tick: &'a (dyn Fn() + Sync),
    seen: Mutex<Vec<Design>>,
}

impl CostFunction for &Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        // Outside the unit cube: the clamped design plus the distance, so the simplex
        // comes back in.
        let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).abs()).sum();
        let values = (self.to_values)(u);
        let result = self.problem.evaluate(&values);
        (self.tick)();
        let Ok(d) = result else {
            return Ok(1e6 + outside);
        };
        let extra = self
            .extra
            .map_or(0.0, |c| c.violation(d.figures.get(c.metric)));
        let value = objective_value(self.objective, &d.figures)
            + PENALTY * (d.violation + extra)
            + PENALTY * outside;
        if let Ok(mut all) = self.problem.archive.lock() {
            all.push(d.clone());
        }
        if let Ok(mut seen) = self.seen.lock() {
            seen.push(d);
        }
        Ok(if value.is_finite() { value } else { 1e6 })
    }
}
