//! The design's presentation (`hydrobench design`, the report's Design section): the
//! Pareto figure and the section's plain data.

pub use crate::figures::{ParetoFigure, pareto_png};

/// One free parameter of the design (SI values, the unit as the parameter file spells it).
#[derive(Debug, Clone, PartialEq)]
pub struct DesignParameter {
    /// The parameter file's key.
    pub key: String,
    /// Its unit.
    pub unit: String,
    /// The parameter file's value.
    pub baseline: f64,
    /// The chosen value.
    pub chosen: f64,
    /// Lower bound searched.
    pub min: f64,
    /// Upper bound searched.
    pub max: f64,
}

/// One constraint as the chosen design meets it.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignConstraint {
    /// "energy_share>=0.25".
    pub name: String,
    /// The design's value.
    pub value: f64,
    /// Kept.
    pub satisfied: bool,
    /// Binding.
    pub active: bool,
    /// Where the bound comes from.
    pub source: String,
}

/// A figure with its 95 % prediction interval: (baseline, chosen, lower, upper).
pub type Predicted = (f64, f64, f64, f64);

/// The report's Design section (`hydrobench report --design DIR`).
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSection {
    /// "peak", "energy" or "pareto".
    pub objective: String,
    /// True when every constraint is kept.
    pub feasible: bool,
    /// The free parameters.
    pub parameters: Vec<DesignParameter>,
    /// Mean cycle peak \[MPa\].
    pub peak_mpa: Predicted,
    /// Mean energy share.
    pub energy_share: Predicted,
    /// The constraints.
    pub constraints: Vec<DesignConstraint>,
    /// Recorded cycles the design was judged on.
    pub cycles: usize,
    /// The Pareto figure in the report's language (PNG).
    pub pareto_png: Option<Vec<u8>>,
    /// Points on the front.
    pub front: usize,
}
