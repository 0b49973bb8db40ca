//! What a fit reports: each unknown's estimate with its standard error and 95 % interval,
//! the residuals per channel, and the identifiability check that withholds the standard
//! errors of what the data cannot tell apart (see the module docs of [`crate::fit`]).

// `!(x > y)` is meant: a NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::DMatrix;
use serde::Serialize;

use crate::params::Params;
use crate::scenario::InitialState;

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

/// The outcome of [`super::fit`].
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

/// The covariance of the unknowns and what cannot be told apart.
pub(super) struct Identifiability {
    /// s^2 (J^T J)^-1, NaN in the rows and columns of what is held fixed; `None` when it
    /// cannot be computed.
    pub(super) cov: Option<DMatrix<f64>>,
    /// Condition number of the unit-diagonal scaled J^T J.
    pub(super) condition: f64,
    /// What cannot be told apart.
    pub(super) unidentifiable: Vec<Unidentifiable>,
}

/// Covariance s^2 (J^T J)^-1 and what cannot be told apart (see the module docs).
pub(super) fn identifiability(
    jac: &DMatrix<f64>,
    s2: f64,
    names: &[String],
    limit: f64,
) -> Identifiability {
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
