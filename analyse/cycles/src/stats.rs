//! The paper's statistics: Table 1 (Excel's Descriptive Statistics), Table 2 (Excel's
//! Regression plus Pearson and Spearman correlation) and the comparison of two series
//! (ratio of means, Welch's t-test, one-way ANOVA).
//!
//! Definitions follow the tools the paper's authors used, stated on each function; p-values
//! and quantiles come from `statrs`. A statistic that is undefined for the data (too few
//! values, a constant series) is `None` or an [`Error`], never a NaN.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

use crate::{Error, Result};

/// Excel's "Descriptive Statistics" output (Data Analysis tool pack) of one series: the rows
/// of the paper's Table 1, in Excel's order, computed by [`descriptive`]. The report shows
/// this type as it is (hydrobench-reports re-exports it as `DescriptiveStats`).
///
/// A statistic that is undefined for the data is `None` (where Excel prints an error such
/// as #N/A or #DIV/0!), never a NaN.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Descriptive {
    /// Arithmetic mean.
    pub mean: f64,
    /// Standard error of the mean, s / √n (`None` for n < 2).
    pub standard_error: Option<f64>,
    /// Median (mean of the two middle values for even n).
    pub median: f64,
    /// Excel MODE: the most frequent value, the first in data order on a tie; `None`
    /// (Excel's #N/A) when no value repeats.
    pub mode: Option<f64>,
    /// Sample standard deviation s (n − 1 in the denominator; `None` for n < 2).
    pub standard_deviation: Option<f64>,
    /// Sample variance s² (`None` for n < 2).
    pub sample_variance: Option<f64>,
    /// Excel KURT, the excess kurtosis with small-sample correction (`None` for n < 4 or
    /// s = 0).
    pub kurtosis: Option<f64>,
    /// Excel SKEW, the adjusted Fisher-Pearson skewness (`None` for n < 3 or s = 0).
    pub skewness: Option<f64>,
    /// Maximum − minimum.
    pub range: f64,
    /// Smallest value.
    pub minimum: f64,
    /// Largest value.
    pub maximum: f64,
    /// Sum of the values.
    pub sum: f64,
    /// Number of values n.
    pub count: usize,
    /// Half-width of the 95 % confidence interval of the mean, t(0.975, n − 1) s / √n
    /// (Excel's "Confidence Level(95.0%)"; `None` for n < 2).
    pub confidence_level_95: Option<f64>,
}

fn check_finite(statistic: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Error::Undefined {
            statistic,
            reason: format!("value {} at index {i} is not a finite number", values[i]),
        }),
        None => Ok(()),
    }
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sum of squared deviations from the mean.
fn sum_sq_dev(x: &[f64], m: f64) -> f64 {
    x.iter().map(|v| (v - m).powi(2)).sum()
}

fn student_t(df: f64) -> Result<StudentsT> {
    StudentsT::new(0.0, 1.0, df).map_err(|source| Error::StudentsT {
        degrees_of_freedom: df,
        source,
    })
}

/// Two-sided p-value of a t statistic with `df` degrees of freedom.
fn t_p_two_sided(t: f64, df: f64) -> Result<f64> {
    Ok(2.0 * student_t(df)?.sf(t.abs()))
}

/// Upper-tail p-value of an F statistic.
fn f_p(f: f64, df1: f64, df2: f64) -> Result<f64> {
    let dist = FisherSnedecor::new(df1, df2).map_err(|source| Error::FisherSnedecor {
        df1,
        df2,
        source,
    })?;
    Ok(dist.sf(f))
}

/// The t quantile for a two-sided 95 % interval, t(0.975, df).
fn t_975(df: f64) -> Result<f64> {
    Ok(student_t(df)?.inverse_cdf(0.975))
}

/// Excel's Descriptive Statistics (the paper's Table 1) of `values`.
///
/// With z = (x - mean) / s and s the sample standard deviation:
/// SKEW = n / ((n-1)(n-2)) sum z^3,
/// KURT = n(n+1) / ((n-1)(n-2)(n-3)) sum z^4 - 3 (n-1)^2 / ((n-2)(n-3)).
/// Errors on an empty series or a non-finite value.
pub fn descriptive(values: &[f64]) -> Result<Descriptive> {
    let n = values.len();
    if n == 0 {
        return Err(Error::TooFew {
            statistic: "descriptive statistics",
            needed: 1,
            found: 0,
        });
    }
    check_finite("descriptive statistics", values)?;
    let nf = n as f64;
    let sum: f64 = values.iter().sum();
    let m = sum / nf;
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    let minimum = sorted[0];
    let maximum = sorted[n - 1];
    let variance = (n >= 2).then(|| sum_sq_dev(values, m) / (nf - 1.0));
    let sd = variance.map(f64::sqrt);
    let se = sd.map(|s| s / nf.sqrt());
    let confidence_level_95 = match se {
        Some(se) => Some(t_975(nf - 1.0)? * se),
        None => None,
    };
    let sd_pos = sd.filter(|s| *s > 0.0);
    let z_sum = |p: i32| -> f64 {
        let s = sd_pos.unwrap_or(1.0);
        values.iter().map(|v| ((v - m) / s).powi(p)).sum()
    };
    let skewness = sd_pos
        .filter(|_| n >= 3)
        .map(|_| nf / ((nf - 1.0) * (nf - 2.0)) * z_sum(3));
    let kurtosis = sd_pos.filter(|_| n >= 4).map(|_| {
        nf * (nf + 1.0) / ((nf - 1.0) * (nf - 2.0) * (nf - 3.0)) * z_sum(4)
            - 3.0 * (nf - 1.0).powi(2) / ((nf - 2.0) * (nf - 3.0))
    });
    Ok(Descriptive {
        count: n,
        mean: m,
        standard_error: se,
        median,
        mode: excel_mode(values),
        standard_deviation: sd,
        sample_variance: variance,
        kurtosis,
        skewness,
        range: maximum - minimum,
        minimum,
        maximum,
        sum,
        confidence_level_95,
    })
}

/// Excel MODE: the value with the highest count (exact equality), the first in data order on
/// a tie; `None` when every value occurs once.
fn excel_mode(values: &[f64]) -> Option<f64> {
    let mut best: Option<(f64, usize)> = None;
    for (i, v) in values.iter().enumerate() {
        // O(n^2) but exact and order-preserving; series here are per-cycle peaks (tens).
        if values[..i].contains(v) {
            continue;
        }
        let count = values[i..].iter().filter(|w| *w == v).count();
        if count > 1 && best.is_none_or(|(_, c)| count > c) {
            best = Some((*v, count));
        }
    }
    best.map(|(v, _)| v)
}

/// Excel's Regression output for y = intercept + slope x, plus Pearson and Spearman
/// correlation: the paper's Table 2 (hydrobench-reports re-exports it as `Table2`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Regression {
    /// Multiple R = sqrt(R^2) = |Pearson r| (the paper's "regression coefficient").
    pub multiple_r: f64,
    /// Coefficient of determination R^2 = SS_regression / SS_total.
    pub r_squared: f64,
    /// Adjusted R^2 = 1 - (1 - R^2)(n - 1)/(n - 2).
    pub adjusted_r_squared: f64,
    /// Standard error of the regression, sqrt(SS_residual / (n - 2)).
    pub standard_error: f64,
    /// Number of (x, y) pairs n.
    pub observations: usize,
    /// ANOVA: regression sum of squares (1 degree of freedom).
    pub ss_regression: f64,
    /// ANOVA: residual sum of squares (n - 2 degrees of freedom).
    pub ss_residual: f64,
    /// ANOVA: total sum of squares (n - 1 degrees of freedom).
    pub ss_total: f64,
    /// ANOVA: residual degrees of freedom, n - 2.
    pub df_residual: usize,
    /// ANOVA F = MS_regression / MS_residual (`None` for a perfect fit, Excel's #NUM!).
    pub f: Option<f64>,
    /// P(F(1, n-2) > f) (`None` for a perfect fit).
    pub significance_f: Option<f64>,
    /// Fitted intercept.
    pub intercept: f64,
    /// Standard error of the intercept.
    pub intercept_standard_error: f64,
    /// t statistic of the intercept (`None` when its standard error is 0).
    pub intercept_t: Option<f64>,
    /// Two-sided p-value of the intercept's t (`None` when its standard error is 0).
    pub intercept_p: Option<f64>,
    /// Lower bound of the intercept's 95 % interval.
    pub intercept_lower_95: f64,
    /// Upper bound of the intercept's 95 % interval.
    pub intercept_upper_95: f64,
    /// Fitted slope.
    pub slope: f64,
    /// Standard error of the slope.
    pub slope_standard_error: f64,
    /// t statistic of the slope (`None` for a perfect fit).
    pub slope_t: Option<f64>,
    /// Two-sided p-value of the slope's t (`None` for a perfect fit).
    pub slope_p: Option<f64>,
    /// Lower bound of the slope's 95 % interval.
    pub slope_lower_95: f64,
    /// Upper bound of the slope's 95 % interval.
    pub slope_upper_95: f64,
    /// Pearson correlation coefficient r (Excel CORREL / PEARSON).
    pub pearson: f64,
    /// Two-sided p-value of r (t = r sqrt((n-2)/(1-r^2)), n - 2 degrees of freedom, as
    /// scipy.stats.pearsonr); `None` for |r| = 1.
    pub pearson_p: Option<f64>,
    /// Spearman rank correlation rho: Pearson r of the ranks, ties get their average rank.
    pub spearman: f64,
    /// Two-sided p-value of rho by the same t approximation as scipy.stats.spearmanr;
    /// `None` for |rho| = 1.
    pub spearman_p: Option<f64>,
}

fn check_pairs(statistic: &'static str, x: &[f64], y: &[f64], needed: usize) -> Result<()> {
    if x.len() != y.len() {
        return Err(Error::Length {
            name: "y".to_owned(),
            expected: x.len(),
            found: y.len(),
        });
    }
    if x.len() < needed {
        return Err(Error::TooFew {
            statistic,
            needed,
            found: x.len(),
        });
    }
    check_finite(statistic, x)?;
    check_finite(statistic, y)
}

/// Pearson r of two equally long finite series; errors when either is constant.
fn pearson_r(statistic: &'static str, x: &[f64], y: &[f64]) -> Result<f64> {
    let (mx, my) = (mean(x), mean(y));
    let sxx = sum_sq_dev(x, mx);
    let syy = sum_sq_dev(y, my);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx == 0.0 || syy == 0.0 {
        return Err(Error::Undefined {
            statistic,
            reason: format!("{} is constant", if sxx == 0.0 { "x" } else { "y" }),
        });
    }
    Ok((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// Ranks 1..=n, ties get the average of the ranks they span (as scipy.stats.rankdata).
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]] == x[order[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// p-value of a correlation coefficient by t = r sqrt((n-2)/(1-r^2)).
fn correlation_p(r: f64, n: usize) -> Result<Option<f64>> {
    if r.abs() >= 1.0 {
        return Ok(None);
    }
    let df = n as f64 - 2.0;
    let t = r * (df / (1.0 - r * r)).sqrt();
    Ok(Some(t_p_two_sided(t, df)?))
}

/// Pearson r and its two-sided p-value (as scipy.stats.pearsonr). Needs n >= 3.
pub fn pearson(x: &[f64], y: &[f64]) -> Result<(f64, Option<f64>)> {
    check_pairs("Pearson correlation", x, y, 3)?;
    let r = pearson_r("Pearson correlation", x, y)?;
    Ok((r, correlation_p(r, x.len())?))
}

/// Spearman rho and its two-sided p-value (as scipy.stats.spearmanr). Needs n >= 3.
pub fn spearman(x: &[f64], y: &[f64]) -> Result<(f64, Option<f64>)> {
    check_pairs("Spearman correlation", x, y, 3)?;
    let r = pearson_r("Spearman correlation", &ranks(x), &ranks(y))?;
    Ok((r, correlation_p(r, x.len())?))
}

/// Excel's Regression (ordinary least squares of y on x, with intercept) and the
/// correlations of Table 2. Needs n >= 3 pairs and neither series constant.
pub fn regression(x: &[f64], y: &[f64]) -> Result<Regression> {
    const NAME: &str = "regression";
    check_pairs(NAME, x, y, 3)?;
    let n = x.len();
    let nf = n as f64;
    let (mx, my) = (mean(x), mean(y));
    let sxx = sum_sq_dev(x, mx);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let ss_total = sum_sq_dev(y, my);
    let r = pearson_r(NAME, x, y)?;
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_residual: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - intercept - slope * a).powi(2))
        .sum();
    let ss_regression = ss_total - ss_residual;
    let df = nf - 2.0;
    let ms_residual = ss_residual / df;
    let standard_error = ms_residual.sqrt();
    let r_squared = ss_regression / ss_total;
    let slope_se = (ms_residual / sxx).sqrt();
    let sum_x2: f64 = x.iter().map(|v| v * v).sum();
    let intercept_se = (ms_residual * sum_x2 / (nf * sxx)).sqrt();
    let tq = t_975(df)?;
    let t_and_p = |coef: f64, se: f64| -> Result<(Option<f64>, Option<f64>)> {
        if se > 0.0 {
            let t = coef / se;
            Ok((Some(t), Some(t_p_two_sided(t, df)?)))
        } else {
            Ok((None, None))
        }
    };
    let (intercept_t, intercept_p) = t_and_p(intercept, intercept_se)?;
    let (slope_t, slope_p) = t_and_p(slope, slope_se)?;
    let (f, significance_f) = if ss_residual > 0.0 {
        let f = ss_regression / ms_residual;
        (Some(f), Some(f_p(f, 1.0, df)?))
    } else {
        (None, None)
    };
    let rho = pearson_r(NAME, &ranks(x), &ranks(y))?;
    Ok(Regression {
        multiple_r: r_squared.max(0.0).sqrt(),
        r_squared,
        adjusted_r_squared: 1.0 - (1.0 - r_squared) * (nf - 1.0) / df,
        standard_error,
        observations: n,
        ss_regression,
        ss_residual,
        ss_total,
        df_residual: n - 2,
        f,
        significance_f,
        intercept,
        intercept_standard_error: intercept_se,
        intercept_t,
        intercept_p,
        intercept_lower_95: intercept - tq * intercept_se,
        intercept_upper_95: intercept + tq * intercept_se,
        slope,
        slope_standard_error: slope_se,
        slope_t,
        slope_p,
        slope_lower_95: slope - tq * slope_se,
        slope_upper_95: slope + tq * slope_se,
        pearson: r,
        pearson_p: correlation_p(r, n)?,
        spearman: rho,
        spearman_p: correlation_p(rho, n)?,
    })
}

/// Two series compared (the paper's without vs with accumulator): `a` against `b`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Number of values in a.
    pub n_a: usize,
    /// Number of values in b.
    pub n_b: usize,
    /// Mean of a.
    pub mean_a: f64,
    /// Mean of b.
    pub mean_b: f64,
    /// mean(a) / mean(b) (the paper's "peak pressure falls 1.5-1.6 times").
    pub ratio_of_means: f64,
    /// Lower bound of the 95 % Fieller interval of the ratio (`None` when the interval is
    /// unbounded: mean(b) is not significantly different from 0).
    pub ratio_lower_95: Option<f64>,
    /// Upper bound of the 95 % Fieller interval of the ratio (`None` when unbounded).
    pub ratio_upper_95: Option<f64>,
    /// Welch's t statistic, (mean a - mean b) / sqrt(s_a^2/n_a + s_b^2/n_b).
    pub welch_t: f64,
    /// Welch-Satterthwaite degrees of freedom.
    pub welch_df: f64,
    /// Two-sided p-value of Welch's t (as scipy.stats.ttest_ind(a, b, equal_var=False)).
    pub welch_p: f64,
    /// One-way ANOVA F of the two groups (as scipy.stats.f_oneway(a, b)).
    pub anova_f: f64,
    /// P(F(1, n_a + n_b - 2) > anova_f).
    pub anova_p: f64,
}

/// Compares two independent series: ratio of means with Fieller's 95 % interval (using the
/// standard errors of the two means and the Welch-Satterthwaite degrees of freedom), Welch's
/// t-test and one-way ANOVA. Needs n >= 2 in each and not both constant.
///
/// Fieller: the bounds are the R with (m_a - R m_b)^2 = t^2 (se_a^2 + R^2 se_b^2),
/// t = t(0.975, df_welch).
pub fn compare(a: &[f64], b: &[f64]) -> Result<Comparison> {
    const NAME: &str = "two-series comparison";
    for x in [a, b] {
        if x.len() < 2 {
            return Err(Error::TooFew {
                statistic: NAME,
                needed: 2,
                found: x.len(),
            });
        }
        check_finite(NAME, x)?;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (ma, mb) = (mean(a), mean(b));
    let (va, vb) = (
        sum_sq_dev(a, ma) / (na - 1.0),
        sum_sq_dev(b, mb) / (nb - 1.0),
    );
    let (qa, qb) = (va / na, vb / nb); // squared standard errors of the means
    if qa + qb == 0.0 {
        return Err(Error::Undefined {
            statistic: NAME,
            reason: "both series are constant".to_owned(),
        });
    }
    if mb == 0.0 {
        return Err(Error::Undefined {
            statistic: NAME,
            reason: "the mean of the second series is 0, the ratio is infinite".to_owned(),
        });
    }
    let welch_t = (ma - mb) / (qa + qb).sqrt();
    let welch_df = (qa + qb).powi(2) / (qa * qa / (na - 1.0) + qb * qb / (nb - 1.0));
    let welch_p = t_p_two_sided(welch_t, welch_df)?;
    let tq = t_975(welch_df)?;
    // Fieller: (mb^2 - t^2 qb) R^2 - 2 ma mb R + (ma^2 - t^2 qa) = 0.
    let qa_t = tq * tq * qa;
    let qb_t = tq * tq * qb;
    let a2 = mb * mb - qb_t;
    let disc = ma * ma * mb * mb - a2 * (ma * ma - qa_t);
    let ratio = ma / mb;
    let (lo, hi) = if a2 > 0.0 && disc >= 0.0 {
        let r1 = (ma * mb - disc.sqrt()) / a2;
        let r2 = (ma * mb + disc.sqrt()) / a2;
        (Some(r1.min(r2)), Some(r1.max(r2)))
    } else {
        (None, None)
    };
    // One-way ANOVA with k = 2 groups.
    let grand = (ma * na + mb * nb) / (na + nb);
    let ss_between = na * (ma - grand).powi(2) + nb * (mb - grand).powi(2);
    let ss_within = sum_sq_dev(a, ma) + sum_sq_dev(b, mb);
    let df_within = na + nb - 2.0;
    if ss_within == 0.0 {
        return Err(Error::Undefined {
            statistic: NAME,
            reason: "no variation within the groups, ANOVA F is infinite".to_owned(),
        });
    }
    let anova_f = ss_between / (ss_within / df_within);
    Ok(Comparison {
        n_a: a.len(),
        n_b: b.len(),
        mean_a: ma,
        mean_b: mb,
        ratio_of_means: ratio,
        ratio_lower_95: lo,
        ratio_upper_95: hi,
        welch_t,
        welch_df,
        welch_p,
        anova_f,
        anova_p: f_p(anova_f, 1.0, df_within)?,
    })
}
