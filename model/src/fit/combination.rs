//! Two free parameters the data cannot tell apart, seen on the fit's first Jacobian: their
//! correlation with every other unknown accounted for, the combination a * b^c of the two
//! that the data do determine, and what data would separate them.
//!
//! In log coordinates, L_x = x dr/dx (the Jacobian column of ln x). When the residuals depend
//! on a and b only through a * b^c, L_b = c L_a exactly; the estimates of a and b are then
//! correlated -1 and c = (L_a . L_b) / (L_a . L_a). Both are taken after the other unknowns'
//! columns are projected out (the loads, start values and valve delay move with them), which
//! for the correlation is the same as the correlation of the two estimates in
//! s^2 (J^T J)^-1 (the partial correlation of two columns is minus that of their estimates).

use nalgebra::{DMatrix, Matrix2};
use serde::Serialize;

use super::report::FittedParameter;

/// The combination a * b^`exponent` of two free parameters that the data determine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Combination {
    /// As a formula of the parameter file's keys ("V0 * P0^(1/K)").
    pub expression: String,
    /// The parameter with exponent 1 (a).
    pub parameter: String,
    /// The other parameter (b), held at `held_value` while a was fitted.
    pub held: String,
    /// The exponent c of b: the model's where it is known (1/K for the gas law), else the
    /// one measured on the Jacobian.
    pub exponent: f64,
    /// c as measured on the first Jacobian, (L_a . L_b) / (L_a . L_a) (see the module
    /// docs): a check on `exponent`.
    pub exponent_from_data: f64,
    /// The value of a * b^c \[SI units of a times those of b to the c\].
    pub value: f64,
    /// Its standard error (`None` when a had none in the fit with b held).
    pub standard_error: Option<f64>,
    /// Unit of the value ("m^3 Pa^0.7092").
    pub unit: String,
    /// b's value while a was fitted (its starting value) \[SI\].
    pub held_value: f64,
    /// a fitted with b held at `held_value` (with its standard error and interval): one
    /// point of the line a * b^c = value, not an estimate of a.
    pub at_held: FittedParameter,
}

/// The verdict of a fit stopped because two free parameters cannot be told apart
/// ([`crate::Error::NotIdentifiable`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotIdentifiable {
    /// The two parameters.
    pub parameters: [String; 2],
    /// Correlation of their estimates on the first Jacobian (the other unknowns free).
    pub correlation: f64,
    /// The limit it is beyond ([`super::FitOptions::stop_if_correlated`]).
    pub limit: f64,
    /// What the data determine.
    pub combination: Combination,
    /// What data would separate the two.
    pub separate_with: String,
    /// Simulations run (the first Jacobian and the fit of a with b held).
    pub simulations: usize,
    /// Wall time \[s\].
    pub wall_time_s: f64,
}

impl std::fmt::Display for NotIdentifiable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.combination;
        write!(
            f,
            "{} and {} cannot be told apart from these data (correlation {:.4}, limit {}); \
             they determine {} = {:.5e}{} {}; to separate them: {}",
            self.parameters[0],
            self.parameters[1],
            self.correlation,
            self.limit,
            c.expression,
            c.value,
            c.standard_error
                .map_or(String::new(), |se| format!(" +- {se:.2e}")),
            c.unit,
            self.separate_with
        )
    }
}

/// Two collinear free parameters found by [`collinear_pair`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Pair {
    /// Column of a (exponent 1).
    pub(super) a: usize,
    /// Column of b.
    pub(super) b: usize,
    /// Correlation of the two estimates.
    pub(super) correlation: f64,
    /// c of a * b^c, measured.
    pub(super) exponent: f64,
}

/// The most correlated pair among the first `n_free` columns of `jac_log` (columns of free
/// parameters in log units, d r / d ln x; the others any unknowns), when its |correlation|
/// is above `limit`. `None` when no pair is, or when the other unknowns' columns are
/// themselves (near-)singular (the final identifiability check then says what is wrong).
pub(super) fn collinear_pair(jac_log: &DMatrix<f64>, n_free: usize, limit: f64) -> Option<Pair> {
    let n = jac_log.ncols();
    let gram = jac_log.transpose() * jac_log;
    let d: Vec<f64> = (0..n).map(|i| gram[(i, i)].sqrt()).collect();
    if d.iter().any(|v| !(*v > 0.0)) {
        return None;
    }
    let g = DMatrix::from_fn(n, n, |i, j| gram[(i, j)] / (d[i] * d[j]));
    let mut best: Option<Pair> = None;
    for i in 0..n_free {
        for j in i + 1..n_free {
            let others: Vec<usize> = (0..n).filter(|&k| k != i && k != j).collect();
            // Schur complement: the 2 x 2 Gram matrix of columns i, j after the others are
            // projected out.
            let mut s = Matrix2::new(g[(i, i)], g[(i, j)], g[(j, i)], g[(j, j)]);
            if !others.is_empty() {
                let goo = g.select_rows(others.iter()).select_columns(others.iter());
                let gop = DMatrix::from_fn(others.len(), 2, |r, c| {
                    g[(others[r], if c == 0 { i } else { j })]
                });
                let chol = goo.cholesky()?;
                let x = chol.solve(&gop);
                let corr = gop.transpose() * x;
                s -= Matrix2::new(corr[(0, 0)], corr[(0, 1)], corr[(1, 0)], corr[(1, 1)]);
            }
            if !(s[(0, 0)] > 0.0 && s[(1, 1)] > 0.0) {
                continue;
            }
            let partial = s[(0, 1)] / (s[(0, 0)] * s[(1, 1)]).sqrt();
            let correlation = -partial;
            if !(correlation.abs() > limit)
                || best.is_some_and(|b| b.correlation.abs() >= correlation.abs())
            {
                continue;
            }
            // Unscaled: L_j = c L_i with c = S_ij / S_ii in the columns' own units.
            let c_ij = s[(0, 1)] * d[j] / (s[(0, 0)] * d[i]);
            let c_ji = s[(0, 1)] * d[i] / (s[(1, 1)] * d[j]);
            best = Some(if c_ij.abs() <= 1.0 {
                Pair {
                    a: i,
                    b: j,
                    correlation,
                    exponent: c_ij,
                }
            } else {
                Pair {
                    a: j,
                    b: i,
                    correlation,
                    exponent: c_ji,
                }
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_that_enters_as_a_times_b_to_the_c_is_found_with_its_exponent() {
        // Residuals that depend on ln a + 0.7092 ln b: column b = 0.7092 x column a (f),
        // up to 1e-4; a third free parameter unlike them; and a nuisance column that is
        // half f, which the check projects out (it must not hide the pair).
        let jac = DMatrix::from_fn(200, 4, |i, j| {
            let x = i as f64 / 20.0;
            let f = x.sin() + 0.2 * x;
            match j {
                0 => f,
                1 => 0.709_2 * f * (1.0 + 1e-4 * (3.0 * x).cos()),
                2 => (2.0 * x).cos(),
                _ => 0.5 * f + (0.7 * x).cos(),
            }
        });
        let pair = collinear_pair(&jac, 3, 0.99).expect("a, b collinear");
        assert_eq!((pair.a, pair.b), (0, 1));
        assert!(pair.correlation < -0.999, "{pair:?}");
        assert!((pair.exponent - 0.709_2).abs() < 1e-3, "{pair:?}");
        // Listed the other way round, b comes first: its exponent would be 1/0.7092 > 1,
        // so a is still the one with exponent 1.
        let swapped = DMatrix::from_fn(200, 4, |i, j| jac[(i, [1, 0, 2, 3][j])]);
        let pair = collinear_pair(&swapped, 3, 0.99).expect("collinear");
        assert_eq!((pair.a, pair.b), (1, 0));
        // Columns that are independent: no pair.
        let free = DMatrix::from_fn(200, 3, |i, j| ((j + 1) as f64 * i as f64 / 20.0).sin());
        assert!(collinear_pair(&free, 3, 0.99).is_none());
    }

    #[test]
    fn correlation_is_that_of_the_estimates() {
        // Two columns u, v with cos(u, v) = 0.6 and nothing else: (J^T J)^-1 of
        // [[1, 0.6], [0.6, 1]] is [[1, -0.6], [-0.6, 1]] / 0.64, so the estimates
        // correlate -0.6.
        let jac = DMatrix::from_fn(2, 2, |i, j| match (i, j) {
            (0, 0) => 1.0,
            (1, 0) => 0.0,
            (0, 1) => 0.6,
            _ => 0.8,
        });
        let pair = collinear_pair(&jac, 2, 0.5).expect("above 0.5");
        assert!((pair.correlation + 0.6).abs() < 1e-12, "{pair:?}");
        assert!(collinear_pair(&jac, 2, 0.61).is_none());
    }
}
