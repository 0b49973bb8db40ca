//! The design's presentation (`hydrobench design`, the report's Design section): the
//! Pareto figure.

pub use crate::figures::{ParetoFigure, pareto_png};
