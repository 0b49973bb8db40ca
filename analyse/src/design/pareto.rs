//! The front of mean peak (lower is better) against energy share (higher is better): the
//! epsilon-constraint method on the same searches as one objective. The two ends (least
//! peak, most share) first, then the least peak with `energy_share >= eps` for evenly
//! spaced eps between them; the front is the non-dominated feasible designs among every
//! design evaluated on the way (a finer front than the levels alone).

use serde::Serialize;

use crate::Result;

use super::constraint::{Constraint, Metric, Op, TOLERANCE};
use super::{Design, Objective, Problem};

/// One design on the front.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParetoPoint {
    /// Values of the free parameters (SI).
    pub values: Vec<f64>,
    /// Mean cycle peak \[MPa\].
    pub peak_mpa: f64,
    /// Mean energy share.
    pub energy_share: f64,
}

/// True when `a` is at least as good as `b` in both and better in one.
pub fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 <= b.0 && a.1 >= b.1 && (a.0 < b.0 || a.1 > b.1)
}

/// The non-dominated points of `designs` (feasible ones only), by rising peak.
pub fn front(designs: &[Design]) -> Vec<ParetoPoint> {
    let pts: Vec<&Design> = designs
        .iter()
        .filter(|d| d.violation <= TOLERANCE)
        .filter(|d| d.figures.peak_mpa.is_finite() && d.figures.energy_share.is_finite())
        .collect();
    let key = |d: &Design| (d.figures.peak_mpa, d.figures.energy_share);
    let mut out: Vec<ParetoPoint> = Vec::new();
    for d in &pts {
        if pts.iter().any(|o| dominates(key(o), key(d))) {
            continue;
        }
        if out
            .iter()
            .any(|p| p.peak_mpa == d.figures.peak_mpa && p.energy_share == d.figures.energy_share)
        {
            continue;
        }
        out.push(ParetoPoint {
            values: d.values.clone(),
            peak_mpa: d.figures.peak_mpa,
            energy_share: d.figures.energy_share,
        });
    }
    out.sort_by(|a, b| a.peak_mpa.total_cmp(&b.peak_mpa));
    out
}

/// Number of epsilon levels between the two ends.
pub const LEVELS: usize = 10;

/// The front of `problem` (see the module docs); `tick` after each design evaluated.
/// With a catalogue of V0 sizes, every search runs once per size.
pub fn pareto(problem: &Problem, tick: &(dyn Fn() + Sync)) -> Result<Vec<ParetoPoint>> {
    let discrete = problem.free.iter().position(|k| k.sizes.is_some());
    let fixed: Vec<Option<(usize, f64)>> = match discrete {
        Some(i) => problem.free[i]
            .sizes
            .iter()
            .flatten()
            .map(|s| Some((i, *s)))
            .collect(),
        None => vec![None],
    };
    let mut ends = Vec::new();
    for f in &fixed {
        let low = problem.search(Objective::Peak, *f, None, tick)?;
        let high = problem.search(Objective::Energy, *f, None, tick)?;
        ends.push((*f, low.figures.energy_share, high.figures.energy_share));
    }
    for (f, a, b) in ends {
        for k in 1..=LEVELS {
            let eps = a + (b - a) * k as f64 / (LEVELS + 1) as f64;
            let c = Constraint {
                metric: Metric::EnergyShare,
                op: Op::AtLeast,
                bound: eps,
                source: "the Pareto front's level".into(),
            };
            problem.search(Objective::Peak, f, Some(&c), tick)?;
        }
    }
    Ok(front(&problem.archive()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domination_needs_one_strict_improvement() {
        assert!(dominates((10.0, 0.3), (11.0, 0.3)));
        assert!(dominates((10.0, 0.31), (10.0, 0.3)));
        assert!(!dominates((10.0, 0.3), (10.0, 0.3)));
        assert!(!dominates((10.0, 0.2), (11.0, 0.3)));
    }
}
