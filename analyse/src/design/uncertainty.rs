//! The 95 % prediction interval of a design's mean peak and energy share.
//!
//! Two sources: the fit's uncertainty in the model's fitted constants (their covariance
//! cov = s^2 (J^T J)^-1 from `hydrobench_model::fit`, sampled as a multivariate normal
//! through its Cholesky factor), and the model's error on the recordings: the measured
//! minus the replayed cycle figures of the baseline design. Their mean (a bias) is not
//! assumed to carry over to another design (on the stand twin it changes sign between
//! the built-in design and an optimised one: the plant's friction and air act on other
//! pressures), so the error of a prediction is taken as their root mean square, bias
//! included, and not divided by the number of cycles (the cycles of one design share
//! it). A sample is the design replayed with drawn constants plus a normal error of that
//! RMS; the interval is the 2.5 and 97.5 % quantiles of the samples. Samples run on all cores
//! (rayon), each with its own generator seeded from the seed and its index, so the
//! interval does not depend on the number of threads.

use hydrobench_model::noise::Rng;
use hydrobench_model::params::Params;
use rayon::prelude::*;
use serde::Serialize;

use crate::{Error, Result};

use super::figures::CycleFigures;
use super::{Design, Problem};

/// The fitted constants' estimates and covariance (SI).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spread {
    /// Parameter keys.
    pub keys: Vec<String>,
    /// Estimates.
    pub mean: Vec<f64>,
    /// Covariance matrix.
    pub covariance: Vec<Vec<f64>>,
}

impl Spread {
    /// From the fit's standard errors and correlation matrix (cov_ij = se_i se_j r_ij),
    /// keeping the parameters that have a standard error.
    pub fn from_fit(report: &hydrobench_model::fit::FitReport) -> Spread {
        let keep: Vec<usize> = (0..report.parameters.len())
            .filter(|&i| {
                report.parameters[i]
                    .standard_error
                    .is_some_and(|s| s.is_finite() && s > 0.0)
            })
            .collect();
        let se = |i: usize| report.parameters[i].standard_error.unwrap_or(0.0);
        let r = |i: usize, j: usize| {
            if i == j {
                return 1.0;
            }
            report
                .correlation
                .as_ref()
                .and_then(|c| c.get(i).and_then(|row| row.get(j)).copied())
                .filter(|v| v.is_finite())
                .unwrap_or(0.0)
        };
        Spread {
            keys: keep
                .iter()
                .map(|&i| report.parameters[i].name.clone())
                .collect(),
            mean: keep
                .iter()
                .map(|&i| report.parameters[i].estimate)
                .collect(),
            covariance: keep
                .iter()
                .map(|&i| keep.iter().map(|&j| se(i) * se(j) * r(i, j)).collect())
                .collect(),
        }
    }
}

/// Lower-triangular L with L L^T = `a` (a tiny ridge keeps a semi-definite matrix
/// factorable).
fn cholesky(a: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] * (1.0 + 1e-12) - s;
                if d.is_nan() || d < 0.0 {
                    return Err(Error::Design(format!(
                        "the fit's covariance is not positive definite (row {i})"
                    )));
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = if l[j][j] > 0.0 {
                    (a[i][j] - s) / l[j][j]
                } else {
                    0.0
                };
            }
        }
    }
    Ok(l)
}

/// Mean and sample standard deviation of `x`.
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 {
        x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// The model's error on the recordings for one figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scatter {
    /// Mean of measured - replayed.
    pub bias: f64,
    /// Their sample standard deviation.
    pub sd: f64,
    /// Their root mean square (bias included): the error of a prediction.
    pub rms: f64,
    /// Number of cycles.
    pub cycles: usize,
}

impl Scatter {
    /// Measured against `replayed` figures of the same cycles, for `figure`.
    pub fn of(
        measured: &[CycleFigures],
        replayed: &[CycleFigures],
        figure: fn(&CycleFigures) -> f64,
    ) -> Scatter {
        let r: Vec<f64> = measured
            .iter()
            .zip(replayed)
            .map(|(m, s)| figure(m) - figure(s))
            .filter(|v| v.is_finite())
            .collect();
        let (bias, sd) = mean_sd(&r);
        let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt();
        Scatter {
            bias,
            sd,
            rms,
            cycles: r.len(),
        }
    }
}

/// A predicted figure with its interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The model's figure with the fitted constants: the prediction.
    pub predicted: f64,
    /// 2.5 % quantile of the samples.
    pub lower_95: f64,
    /// 97.5 % quantile.
    pub upper_95: f64,
}

/// The design's prediction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Mean cycle peak \[MPa\].
    pub peak_mpa: Interval,
    /// Mean energy share.
    pub energy_share: Interval,
    /// The model's error on the recordings, peak \[MPa\].
    pub peak_scatter: Scatter,
    /// The same for the energy share.
    pub energy_share_scatter: Scatter,
    /// The constants sampled (empty when the file records no fit).
    pub sampled: Vec<String>,
    /// Samples asked for.
    pub samples: usize,
    /// Samples whose replay failed (left out).
    pub failed: usize,
    /// The generator's seed.
    pub seed: u64,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    // Linear between order statistics (numpy's default, "linear").
    let h = q * (sorted.len() - 1) as f64;
    let (i, f) = (h.floor() as usize, h - h.floor());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + f * (next - sorted[i])
}

/// The prediction interval of `design` (see the module docs): `spread` the fitted
/// constants (None: only the residual scatter), `measured` the recorded cycles' figures
/// in the order of the problem's cycles, `samples` draws from `seed`; `tick` after each.
pub fn predict(
    problem: &Problem,
    design: &Design,
    spread: Option<&Spread>,
    measured: &[CycleFigures],
    samples: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> Result<Prediction> {
    let base = &problem.baseline.figures.cycles;
    let peak_scatter = Scatter::of(measured, base, |c| c.peak_mpa);
    let share_scatter = Scatter::of(measured, base, |c| c.energy_share);
    // The design's own parameters are not sampled: the design sets them.
    let spread = spread.map(|s| {
        let keep: Vec<usize> = (0..s.keys.len())
            .filter(|&i| !problem.free.iter().any(|k| k.key == s.keys[i]))
            .collect();
        Spread {
            keys: keep.iter().map(|&i| s.keys[i].clone()).collect(),
            mean: keep.iter().map(|&i| s.mean[i]).collect(),
            covariance: keep
                .iter()
                .map(|&i| keep.iter().map(|&j| s.covariance[i][j]).collect())
                .collect(),
        }
    });
    let l = spread
        .as_ref()
        .map(|s| cholesky(&s.covariance))
        .transpose()?;
    let draw = |k: usize| -> Result<(f64, f64)> {
        let mut rng = Rng::new(seed ^ (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut params: Params = problem.params.clone();
        if let (Some(s), Some(l)) = (&spread, &l) {
            let z: Vec<f64> = (0..s.keys.len()).map(|_| rng.normal()).collect();
            for (i, (key, row)) in s.keys.iter().zip(l).enumerate() {
                let x = s.mean[i] + row.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
                let e = params.entries().get(key).ok_or_else(|| {
                    Error::Design(format!("the parameter file has no entry {key}"))
                })?;
                let x = x.clamp(e.min, e.max);
                params.set(key, x)?;
            }
        }
        let d = problem.evaluate_with(&params, &design.values)?;
        let peak = d.figures.peak_mpa + peak_scatter.rms * rng.normal();
        let share = d.figures.energy_share + share_scatter.rms * rng.normal();
        Ok((peak, share))
    };
    let drawn: Vec<Option<(f64, f64)>> = (0..samples)
        .into_par_iter()
        .map(|k| {
            let r = draw(k).ok();
            tick();
            r
        })
        .collect();
    let ok: Vec<(f64, f64)> = drawn.iter().flatten().copied().collect();
    let interval = |predicted: f64, mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        Interval {
            predicted,
            lower_95: quantile(&v, 0.025),
            upper_95: quantile(&v, 0.975),
        }
    };
    Ok(Prediction {
        peak_mpa: interval(design.figures.peak_mpa, ok.iter().map(|p| p.0).collect()),
        energy_share: interval(
            design.figures.energy_share,
            ok.iter().map(|p| p.1).collect(),
        ),
        peak_scatter,
        energy_share_scatter: share_scatter,
        sampled: spread.map(|s| s.keys).unwrap_or_default(),
        samples,
        failed: samples - ok.len(),
        seed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_of_a_two_by_two_by_hand() {
        // [[4, 2], [2, 3]] = L L^T with L = [[2, 0], [1, sqrt(2)]].
        let l = cholesky(&[vec![4.0, 2.0], vec![2.0, 3.0]]).expect("positive definite");
        assert!((l[0][0] - 2.0).abs() < 1e-9 && (l[1][0] - 1.0).abs() < 1e-9);
        assert!((l[1][1] - 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn quantiles_are_numpys_linear_ones() {
        // numpy.quantile([1, 2, 3, 4, 10], [0.025, 0.975]) = [1.1, 9.4]
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert!((quantile(&v, 0.025) - 1.1).abs() < 1e-12);
        assert!((quantile(&v, 0.975) - 9.4).abs() < 1e-12);
    }
}
