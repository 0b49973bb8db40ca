//! The design's figures over all cycles and the named constraints on them.
//!
//! One mechanism: every constraint is `metric <= bound` or `metric >= bound` on one of the
//! [`Metric`]s of a design's [`Figures`]; the defaults ([`default_constraints`]) are the
//! engineering rules the issue names, each with its source, and a `--constraint` on the
//! same metric and direction replaces the default.

use serde::Serialize;

use crate::{Error, Result};

use super::figures::CycleFigures;

/// A design's figures over the recorded cycles (engineering units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figures {
    /// Mean of the cycles' peak piston-side pressures \[MPa\] (the `peak` objective).
    pub peak_mpa: f64,
    /// Highest cycle peak \[MPa\].
    pub peak_max_mpa: f64,
    /// Mean of the cycles' accumulator energy shares (the `energy` objective).
    pub energy_share: f64,
    /// Highest accumulator pressure of any cycle \[MPa\].
    pub p_accumulator_max_mpa: f64,
    /// Lowest steady lift pressure of any cycle \[MPa\]: the lowest working pressure.
    pub p_lift_min_mpa: f64,
    /// Largest relative lengthening of a lift against the baseline design (0.1 = 10 %).
    pub lift_time: f64,
    /// The relief setting less the highest peak \[MPa\].
    pub relief_margin_mpa: f64,
    /// P0 over the lowest working pressure (`p_lift_min_mpa`).
    pub precharge_ratio: f64,
    /// Per cycle.
    pub cycles: Vec<CycleFigures>,
}

impl Figures {
    /// The figures of `cycles`, with `baseline_lift_s` the baseline's lift time of each
    /// cycle, `p_relief_pa` and `p0_pa` the design's relief setting and precharge.
    pub fn of(
        cycles: Vec<CycleFigures>,
        baseline_lift_s: &[f64],
        p_relief_pa: f64,
        p0_pa: f64,
    ) -> Figures {
        let n = cycles.len().max(1) as f64;
        let fold = |f: fn(&CycleFigures) -> f64, init: f64, op: fn(f64, f64) -> f64| {
            cycles.iter().map(f).fold(init, op)
        };
        let peak_max = fold(|c| c.peak_mpa, f64::NEG_INFINITY, f64::max);
        let p_min = fold(|c| c.p_lift_min_mpa, f64::INFINITY, f64::min);
        let lift_time = cycles
            .iter()
            .zip(baseline_lift_s)
            .map(|(c, b)| c.lift_time_s / b - 1.0)
            .fold(f64::NEG_INFINITY, f64::max);
        Figures {
            peak_mpa: cycles.iter().map(|c| c.peak_mpa).sum::<f64>() / n,
            peak_max_mpa: peak_max,
            energy_share: cycles.iter().map(|c| c.energy_share).sum::<f64>() / n,
            p_accumulator_max_mpa: fold(|c| c.p_accumulator_max_mpa, f64::NEG_INFINITY, f64::max),
            p_lift_min_mpa: p_min,
            lift_time,
            relief_margin_mpa: p_relief_pa / 1e6 - peak_max,
            precharge_ratio: p0_pa / 1e6 / p_min,
            cycles,
        }
    }

    /// The value of `metric`.
    pub fn get(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Peak => self.peak_mpa,
            Metric::PeakMax => self.peak_max_mpa,
            Metric::EnergyShare => self.energy_share,
            Metric::PAccumulator => self.p_accumulator_max_mpa,
            Metric::LiftTime => self.lift_time,
            Metric::ReliefMargin => self.relief_margin_mpa,
            Metric::PrechargeRatio => self.precharge_ratio,
        }
    }
}

/// What a constraint bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Mean cycle peak \[MPa\].
    Peak,
    /// Highest cycle peak \[MPa\].
    PeakMax,
    /// Mean energy share.
    EnergyShare,
    /// Highest accumulator pressure \[MPa\].
    PAccumulator,
    /// Relative lengthening of the slowest lift against the baseline.
    LiftTime,
    /// Relief setting less the highest peak \[MPa\].
    ReliefMargin,
    /// P0 / lowest working pressure.
    PrechargeRatio,
}

impl Metric {
    /// Every metric.
    pub const ALL: [Metric; 7] = [
        Metric::Peak,
        Metric::PeakMax,
        Metric::EnergyShare,
        Metric::PAccumulator,
        Metric::LiftTime,
        Metric::ReliefMargin,
        Metric::PrechargeRatio,
    ];

    /// The key on the command line.
    pub fn key(self) -> &'static str {
        match self {
            Metric::Peak => "peak",
            Metric::PeakMax => "peak_max",
            Metric::EnergyShare => "energy_share",
            Metric::PAccumulator => "p_accumulator",
            Metric::LiftTime => "lift_time",
            Metric::ReliefMargin => "relief_margin",
            Metric::PrechargeRatio => "precharge_ratio",
        }
    }

    /// Its unit on the command line and in the output ("1" for ratios).
    pub fn unit(self) -> &'static str {
        match self {
            Metric::Peak | Metric::PeakMax | Metric::PAccumulator | Metric::ReliefMargin => "MPa",
            Metric::EnergyShare | Metric::LiftTime | Metric::PrechargeRatio => "1",
        }
    }

    /// The scale a violation is measured in (so that constraints in MPa and in shares
    /// weigh alike in the penalty).
    pub fn scale(self) -> f64 {
        match self.unit() {
            "MPa" => 1.0,
            _ => 0.05,
        }
    }
}

/// `<=` or `>=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Op {
    /// The metric stays at or below the bound.
    #[serde(rename = "<=")]
    AtMost,
    /// The metric stays at or above the bound.
    #[serde(rename = ">=")]
    AtLeast,
}

/// One named constraint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Constraint {
    /// What it bounds.
    pub metric: Metric,
    /// The direction.
    pub op: Op,
    /// The bound, in the metric's unit.
    pub bound: f64,
    /// Where the bound comes from ("--constraint" or the rule's source).
    pub source: String,
}

impl Constraint {
    /// "energy_share>=0.25".
    pub fn name(&self) -> String {
        let op = match self.op {
            Op::AtMost => "<=",
            Op::AtLeast => ">=",
        };
        format!("{}{op}{}", self.metric.key(), self.bound)
    }

    /// How far `value` is on the wrong side of the bound, in units of the metric's scale
    /// (0 when it holds; infinite for a value that is not a number).
    pub fn violation(&self, value: f64) -> f64 {
        if value.is_nan() {
            return f64::INFINITY;
        }
        let over = match self.op {
            Op::AtMost => value - self.bound,
            Op::AtLeast => self.bound - value,
        };
        (over / self.metric.scale()).max(0.0)
    }

    /// Parses `KEY<=VALUE` or `KEY>=VALUE` (a `--constraint`).
    pub fn parse(text: &str) -> Result<Constraint> {
        let (key, op, value) = if let Some((k, v)) = text.split_once("<=") {
            (k, Op::AtMost, v)
        } else if let Some((k, v)) = text.split_once(">=") {
            (k, Op::AtLeast, v)
        } else {
            return Err(Error::Design(format!(
                "constraint {text:?}: expected KEY<=VALUE or KEY>=VALUE"
            )));
        };
        let key = key.trim();
        let metric = Metric::ALL
            .into_iter()
            .find(|m| m.key().eq_ignore_ascii_case(key))
            .ok_or_else(|| {
                Error::Design(format!(
                    "constraint {text:?}: unknown key {key:?}; known: {}",
                    Metric::ALL.map(|m| m.key()).join(", ")
                ))
            })?;
        let bound: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                Error::Design(format!(
                    "constraint {text:?}: {:?} is not a number ({} in {})",
                    value.trim(),
                    metric.key(),
                    metric.unit()
                ))
            })?;
        Ok(Constraint {
            metric,
            op,
            bound,
            source: "--constraint".into(),
        })
    }
}

/// The rules every design keeps unless a `--constraint` on the same metric and direction
/// replaces them.
pub fn default_constraints() -> Vec<Constraint> {
    vec![
        Constraint {
            metric: Metric::ReliefMargin,
            op: Op::AtLeast,
            bound: 1.0,
            source: "the relief valve cracks below its setting (relief_band); 1 MPa, 5 % of \
                     the 20 MPa setting, keeps the peaks off it"
                .into(),
        },
        Constraint {
            metric: Metric::LiftTime,
            op: Op::AtMost,
            bound: 0.10,
            source: "the lift may take at most 10 % longer than the baseline design's replay"
                .into(),
        },
        Constraint {
            metric: Metric::PAccumulator,
            op: Op::AtMost,
            bound: 33.0,
            source: "accumulator rating: 330 bar, the maximum working pressure of HYDAC's \
                     SB330 bladder accumulators"
                .into(),
        },
        Constraint {
            metric: Metric::PrechargeRatio,
            op: Op::AtMost,
            bound: 0.9,
            source: "bladder accumulators: P0 <= 0.9 x the lowest working pressure p1 \
                     (HYDAC, Bladder accumulators, standard design, 3.201, section on the \
                     precharge; Bosch Rexroth RE 50170)"
                .into(),
        },
    ]
}

/// The defaults with `given` added, each replacing a default on its metric and direction.
pub fn with_defaults(given: Vec<Constraint>) -> Vec<Constraint> {
    let mut all: Vec<Constraint> = default_constraints()
        .into_iter()
        .filter(|d| !given.iter().any(|g| g.metric == d.metric && g.op == d.op))
        .collect();
    all.extend(given);
    all
}

/// A constraint as the chosen design meets it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintStatus {
    /// "energy_share>=0.25".
    pub name: String,
    /// The constraint.
    #[serde(flatten)]
    pub constraint: Constraint,
    /// The design's value of the metric.
    pub value: f64,
    /// True when the design keeps it.
    pub satisfied: bool,
    /// True when it binds: kept with a slack under 2 % of the metric's scale (0.02 MPa,
    /// 0.001 of a share), or broken.
    pub active: bool,
}

/// The status of each of `constraints` at `figures`.
pub fn status(constraints: &[Constraint], figures: &Figures) -> Vec<ConstraintStatus> {
    constraints
        .iter()
        .map(|c| {
            let value = figures.get(c.metric);
            let slack = match c.op {
                Op::AtMost => c.bound - value,
                Op::AtLeast => value - c.bound,
            } / c.metric.scale();
            ConstraintStatus {
                name: c.name(),
                constraint: c.clone(),
                value,
                satisfied: c.violation(value) <= TOLERANCE,
                active: slack <= 0.02 || c.violation(value) > TOLERANCE,
            }
        })
        .collect()
}

/// Violation (in metric scales) below which a constraint counts as kept.
pub const TOLERANCE: f64 = 1e-3;

/// Sum of the constraints' violations at `figures`.
pub fn total_violation(constraints: &[Constraint], figures: &Figures) -> f64 {
    constraints
        .iter()
        .map(|c| c.violation(figures.get(c.metric)))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_parse_and_measure_their_violation() {
        let c = Constraint::parse("energy_share>=0.25").expect("valid");
        assert_eq!(
            (c.metric, c.op, c.bound),
            (Metric::EnergyShare, Op::AtLeast, 0.25)
        );
        // 0.20 is 0.05 short: one scale of 0.05.
        assert!((c.violation(0.20) - 1.0).abs() < 1e-12);
        assert_eq!(c.violation(0.3), 0.0);
        let p = Constraint::parse("PEAK_MAX <= 18").expect("case does not matter");
        assert_eq!(p.metric, Metric::PeakMax);
        assert!((p.violation(18.5) - 0.5).abs() < 1e-12);
        assert!(Constraint::parse("volume<=3").is_err());
        assert!(Constraint::parse("peak=3").is_err());
        assert!(Constraint::parse("peak<=x").is_err());
    }

    #[test]
    fn a_given_constraint_replaces_the_default_on_its_metric() {
        let all = with_defaults(vec![Constraint::parse("relief_margin>=2").expect("valid")]);
        let margins: Vec<f64> = all
            .iter()
            .filter(|c| c.metric == Metric::ReliefMargin)
            .map(|c| c.bound)
            .collect();
        assert_eq!(margins, [2.0]);
        assert_eq!(all.len(), default_constraints().len());
    }
}
