//! Model vs experiment for one recorded run: the paper's Table 2 and the errors a CI gate
//! checks, per cycle and overall.
//!
//! Both sides are [`Trace`]s of the shared schema: the recording (decoded by [`crate::load`])
//! and a simulation of it (typically `hydrobench_model::fit::replay`, which simulates each
//! cycle of [`crate::replay::replay_spans`] from its own initial state and valve command;
//! any simulated trace works, it is resampled linearly onto the recorded times).
//! [`crate::replay`] does the whole path for one recording: accumulator decision, spans,
//! replay, this comparison, aligned samples for figures. Compared is the piston-side
//! pressure p (Table 1 and 2's quantity); the accumulator pressure adds an NRMSE.
//!
//! Per cycle and for all cycles pooled: Table 2 ([`crate::stats::regression`] of the model
//! on the measurement: Multiple R, R^2, Pearson, Spearman), RMSE, NRMSE = RMSE / (max - min
//! of the measured p in the stretch), the peak-pressure error (model peak - measured peak) /
//! measured peak \[%\] and the peak-time error (model peak time - measured) \[s\]. Overall, the
//! peak errors are those of the cycle with the largest |peak-pressure error| (and largest
//! |peak-time error|): a gate on them holds for every cycle.
//!
//! ```
//! use hydrobench_analyse::compare::{compare, CycleSpan, Thresholds};
//! use hydrobench_model::trace::{Trace, P_PISTON_MPA};
//!
//! let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
//! let measured: Vec<f64> = t.iter().map(|t| 10.0 + (6.0 * t).sin()).collect();
//! let mut rec = Trace::new(t.clone());
//! rec.set_column(P_PISTON_MPA, measured.clone());
//! let mut sim = Trace::new(t.clone());
//! sim.set_column(P_PISTON_MPA, measured.iter().map(|p| p * 1.01).collect());
//! let spans = [CycleSpan { cycle: 1, t_start_s: 0.0, t_end_s: 2.0 }];
//! let c = compare(&rec, &sim, &spans)?;
//! assert!(c.overall.table2.r_squared > 0.999_999); // a 1 % gain error keeps R^2 at 1
//! assert!((c.overall.peak_error_pct - 1.0).abs() < 1e-9);
//! assert!(c.failures(&Thresholds::default()).is_empty());
//! # Ok::<(), hydrobench_analyse::Error>(())
//! ```

// `!(x >= limit)` is meant: a NaN statistic must fail a threshold.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, Trace};
use serde::Serialize;

use crate::stats::{Regression, regression};
use crate::{Error, Result};

/// A stretch of a recording simulated and compared as one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CycleSpan {
    /// 1-based cycle number.
    pub cycle: usize,
    /// Start \[s\] (inclusive).
    pub t_start_s: f64,
    /// End \[s\] (exclusive).
    pub t_end_s: f64,
}

/// `column` of `simulated` linearly interpolated at `times` (NaN outside its time range or
/// where the simulated value is NaN). Both time columns must be increasing.
pub fn resample(simulated: &Trace, column: &str, times: &[f64]) -> Result<Vec<f64>> {
    let ts = simulated.t_s();
    let v = simulated
        .column(column)
        .ok_or_else(|| Error::MissingColumn {
            name: column.to_owned(),
            available: simulated.columns().map(|(n, _)| n.to_owned()).collect(),
        })?;
    let mut out = Vec::with_capacity(times.len());
    let mut k = 0;
    for &t in times {
        if ts.is_empty() || !(t >= ts[0] && t <= ts[ts.len() - 1]) {
            out.push(f64::NAN);
            continue;
        }
        while k + 1 < ts.len() && ts[k + 1] < t {
            k += 1;
        }
        while k > 0 && ts[k] > t {
            k -= 1;
        }
        let value = if k + 1 >= ts.len() || ts[k] == t {
            v[k]
        } else {
            let w = (t - ts[k]) / (ts[k + 1] - ts[k]);
            v[k] + w * (v[k + 1] - v[k])
        };
        out.push(value);
    }
    Ok(out)
}

/// How well the model explains one stretch (a cycle, or all cycles pooled).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// Compared samples (both sides finite).
    pub samples: usize,
    /// Table 2: regression of the model's p on the measured p, with Pearson and Spearman.
    pub table2: Regression,
    /// Root mean square of model - measured p \[MPa\].
    pub rmse_mpa: f64,
    /// RMSE / (max - min of the measured p).
    pub nrmse: f64,
    /// NRMSE of the accumulator pressure (`None` without both columns).
    pub accumulator_nrmse: Option<f64>,
    /// Highest measured p \[MPa\].
    pub peak_measured_mpa: f64,
    /// Highest model p \[MPa\].
    pub peak_model_mpa: f64,
    /// (model peak - measured peak) / measured peak \[%\]; overall: the cycle with the
    /// largest magnitude.
    pub peak_error_pct: f64,
    /// Time of the model peak - time of the measured peak \[s\]; overall: the cycle with the
    /// largest magnitude.
    pub peak_time_error_s: f64,
}

/// One cycle's agreement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleAgreement {
    /// The stretch compared.
    pub span: CycleSpan,
    /// How well the model explains it.
    pub agreement: Agreement,
}

/// Model vs experiment for one recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelComparison {
    /// Per cycle.
    pub cycles: Vec<CycleAgreement>,
    /// All cycles pooled (peak errors: the worst cycle).
    pub overall: Agreement,
}

/// Limits of a check (`hydrobench check`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Smallest R^2 of every cycle and overall (default 0.9).
    pub min_r2: f64,
    /// Largest |peak-pressure error| of every cycle \[%\] (default 10).
    pub max_peak_error_pct: f64,
    /// Largest NRMSE of every cycle and overall (default 0.1).
    pub max_nrmse: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_r2: 0.9,
            max_peak_error_pct: 10.0,
            max_nrmse: 0.1,
        }
    }
}

impl ModelComparison {
    /// Every threshold that fails, named with the value found ("cycle 3: R^2 0.8123 <
    /// 0.9"); empty when all hold.
    pub fn failures(&self, limits: &Thresholds) -> Vec<String> {
        let mut out = Vec::new();
        let stretches = self
            .cycles
            .iter()
            .map(|c| (format!("cycle {}", c.span.cycle), &c.agreement))
            .chain(std::iter::once(("overall".to_owned(), &self.overall)));
        for (name, a) in stretches {
            if !(a.table2.r_squared >= limits.min_r2) {
                out.push(format!(
                    "{name}: R^2 {:.4} < {} (min-r2)",
                    a.table2.r_squared, limits.min_r2
                ));
            }
            if !(a.nrmse <= limits.max_nrmse) {
                out.push(format!(
                    "{name}: NRMSE {:.4} > {} (max-nrmse)",
                    a.nrmse, limits.max_nrmse
                ));
            }
            if !(a.peak_error_pct.abs() <= limits.max_peak_error_pct) {
                out.push(format!(
                    "{name}: peak-pressure error {:+.2} % beyond +-{} % (max-peak-error-pct)",
                    a.peak_error_pct, limits.max_peak_error_pct
                ));
            }
        }
        out
    }
}

/// Finite (measured, model) pairs with their times.
struct Pairs {
    t: Vec<f64>,
    meas: Vec<f64>,
    model: Vec<f64>,
    acc: Vec<(f64, f64)>,
}

fn nrmse(meas: &[f64], model: &[f64]) -> (f64, f64) {
    let n = meas.len().max(1) as f64;
    let rmse = (meas
        .iter()
        .zip(model)
        .map(|(a, b)| (b - a).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let (lo, hi) = meas
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let range = hi - lo;
    (
        rmse,
        if range > 0.0 {
            rmse / range
        } else {
            f64::INFINITY
        },
    )
}

fn argmax(v: &[f64]) -> (usize, f64) {
    v.iter().copied().enumerate().fold(
        (0, f64::NEG_INFINITY),
        |b, (i, x)| if x > b.1 { (i, x) } else { b },
    )
}

fn agreement(p: &Pairs, what: &str) -> Result<Agreement> {
    if p.meas.len() < 3 {
        return Err(Error::TooFew {
            statistic: "model vs experiment",
            needed: 3,
            found: p.meas.len(),
        });
    }
    let table2 = regression(&p.meas, &p.model).map_err(|e| Error::Comparison {
        stretch: what.to_owned(),
        source: Box::new(e.into()),
    })?;
    let (rmse_mpa, nrmse_p) = nrmse(&p.meas, &p.model);
    let accumulator_nrmse = (p.acc.len() >= 3).then(|| {
        let (m, s): (Vec<f64>, Vec<f64>) = p.acc.iter().copied().unzip();
        nrmse(&m, &s).1
    });
    let (im, pm) = argmax(&p.meas);
    let (is, ps) = argmax(&p.model);
    Ok(Agreement {
        samples: p.meas.len(),
        table2,
        rmse_mpa,
        nrmse: nrmse_p,
        accumulator_nrmse,
        peak_measured_mpa: pm,
        peak_model_mpa: ps,
        peak_error_pct: (ps - pm) / pm * 100.0,
        peak_time_error_s: p.t[is] - p.t[im],
    })
}

/// Compares `simulated` with `recorded` over `spans` (see the module docs). Errors: a
/// missing `p_piston_mpa` column on either side, a span with fewer than 3 compared samples
/// or a constant series.
pub fn compare(
    recorded: &Trace,
    simulated: &Trace,
    spans: &[CycleSpan],
) -> Result<ModelComparison> {
    let t = recorded.t_s();
    let meas = recorded
        .column(P_PISTON_MPA)
        .ok_or_else(|| Error::MissingColumn {
            name: P_PISTON_MPA.to_owned(),
            available: recorded.columns().map(|(n, _)| n.to_owned()).collect(),
        })?;
    let model = resample(simulated, P_PISTON_MPA, t)?;
    let acc = match (
        recorded.column(P_ACCUMULATOR_MPA),
        simulated.column(P_ACCUMULATOR_MPA),
    ) {
        (Some(m), Some(_)) => Some((m, resample(simulated, P_ACCUMULATOR_MPA, t)?)),
        _ => None,
    };
    let mut all = Pairs {
        t: Vec::new(),
        meas: Vec::new(),
        model: Vec::new(),
        acc: Vec::new(),
    };
    let mut cycles = Vec::with_capacity(spans.len());
    for span in spans {
        let mut p = Pairs {
            t: Vec::new(),
            meas: Vec::new(),
            model: Vec::new(),
            acc: Vec::new(),
        };
        for i in 0..t.len() {
            if !(t[i] >= span.t_start_s && t[i] < span.t_end_s) {
                continue;
            }
            if meas[i].is_finite() && model[i].is_finite() {
                p.t.push(t[i]);
                p.meas.push(meas[i]);
                p.model.push(model[i]);
            }
            if let Some((m, s)) = &acc
                && m[i].is_finite()
                && s[i].is_finite()
            {
                p.acc.push((m[i], s[i]));
            }
        }
        let a = agreement(&p, &format!("cycle {}", span.cycle))?;
        all.t.extend_from_slice(&p.t);
        all.meas.extend_from_slice(&p.meas);
        all.model.extend_from_slice(&p.model);
        all.acc.extend_from_slice(&p.acc);
        cycles.push(CycleAgreement {
            span: *span,
            agreement: a,
        });
    }
    let mut overall = agreement(&all, "all cycles")?;
    let worst = |f: fn(&Agreement) -> f64| {
        cycles
            .iter()
            .map(|c| f(&c.agreement))
            .fold(0.0, |w: f64, v| if v.abs() > w.abs() { v } else { w })
    };
    overall.peak_error_pct = worst(|a| a.peak_error_pct);
    overall.peak_time_error_s = worst(|a| a.peak_time_error_s);
    Ok(ModelComparison { cycles, overall })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_by_hand() {
        // measured 1, 2, 3, 4, 5; model 1.1, 2, 3, 4, 5.5 (peak at the same sample):
        // RMSE = sqrt((0.01 + 0.25) / 5) = 0.228035, range 4 -> NRMSE 0.057009;
        // peak error (5.5 - 5) / 5 = +10 %, peak-time error 0.
        let t: Vec<f64> = (0..5).map(|i| i as f64).collect();
        let mut rec = Trace::new(t.clone());
        rec.set_column(P_PISTON_MPA, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        let mut sim = Trace::new(t);
        sim.set_column(P_PISTON_MPA, vec![1.1, 2.0, 3.0, 4.0, 5.5]);
        let spans = [CycleSpan {
            cycle: 1,
            t_start_s: 0.0,
            t_end_s: 5.0,
        }];
        let c = compare(&rec, &sim, &spans).expect("compares");
        let a = &c.overall;
        assert!((a.rmse_mpa - 0.228_035).abs() < 1e-6, "{}", a.rmse_mpa);
        assert!((a.nrmse - 0.057_009).abs() < 1e-6, "{}", a.nrmse);
        assert!((a.peak_error_pct - 10.0).abs() < 1e-9);
        assert_eq!(a.peak_time_error_s, 0.0);
        assert_eq!(a.table2.spearman, 1.0, "same order");
        let f = c.failures(&Thresholds {
            max_peak_error_pct: 5.0,
            ..Thresholds::default()
        });
        assert_eq!(f.len(), 2, "cycle 1 and overall: {f:?}");
        assert!(f[0].contains("peak-pressure error +10.00 %"), "{f:?}");
    }

    #[test]
    fn resample_interpolates_and_leaves_the_outside_empty() {
        let mut sim = Trace::new(vec![0.0, 1.0, 2.0]);
        sim.set_column(P_PISTON_MPA, vec![0.0, 10.0, 30.0]);
        let r = resample(&sim, P_PISTON_MPA, &[-0.5, 0.0, 0.25, 1.5, 2.0, 2.5]).expect("column");
        assert!(r[0].is_nan() && r[5].is_nan());
        assert_eq!(&r[1..5], &[0.0, 2.5, 20.0, 30.0]);
    }
}
