//! One function per figure: plain data in (engineering units, as in the trace schema:
//! seconds, radians, MPa, litres, joules), PNG bytes out.
//!
//! Every function validates its input (equal lengths, at least one finite point) and returns
//! [`Error::Input`] with the lengths or values it found instead of drawing an empty chart.
//! Non-finite samples (gaps in a recording) break a line rather than being joined across.
//!
//! This module holds the input types; the figures are in `model` (the paper's Figs. 3-5),
//! `recording` (a run, the peaks, the energy), `compare` (model vs experiment) and `sweep`,
//! drawn with the parts in `kit`.

use crate::{Error, Result};
use hydrobench_model::trace::Trace;

mod compare;
mod kit;
mod model;
mod pareto;
mod recording;
mod sweep;
mod trend;

pub use compare::{
    model_vs_experiment, model_vs_experiment_in, regression_scatter, regression_scatter_in,
};
pub use model::{phi_vs_time, pressure_with_without, pressure_with_without_in, sin_beta_vs_phi};
pub use pareto::{ParetoFigure, pareto_png};
pub use recording::{
    energy_per_cycle, peak_boxplots, peak_boxplots_in, run_pressures, run_pressures_in,
};
pub use sweep::design_sweep;
pub use trend::{Trend, trend};

/// A curve: `y` sampled at `x`, both the same length.
#[derive(Debug, Clone, Copy)]
pub struct Xy<'a> {
    /// Abscissae (usually time \[s\]).
    pub x: &'a [f64],
    /// Ordinates (in the unit of the figure's y axis).
    pub y: &'a [f64],
}

impl<'a> Xy<'a> {
    /// A curve from two slices (lengths are checked by the figure that draws it).
    pub fn new(x: &'a [f64], y: &'a [f64]) -> Self {
        Xy { x, y }
    }

    /// The column `column` of `trace` over its time column.
    pub fn from_trace(trace: &'a Trace, column: &str) -> Result<Self> {
        let y = trace.column(column).ok_or_else(|| Error::Input {
            what: "trace curve",
            detail: format!(
                "no column {column:?}; the trace has {:?}",
                trace.columns().map(|(n, _)| n).collect::<Vec<_>>()
            ),
        })?;
        Ok(Xy { x: trace.t_s(), y })
    }
}

/// What the stand does during a phase of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhaseKind {
    /// Lifting the load (valve open to lift).
    Lift,
    /// Lowering the load (recuperation cylinder charges the accumulator).
    Lower,
    /// Holding (valve closed).
    Hold,
}

/// A phase of a cycle: `[t_start_s, t_end_s]` of kind `kind`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Start \[s\].
    pub t_start_s: f64,
    /// End \[s\].
    pub t_end_s: f64,
    /// Lift, lower or hold.
    pub kind: PhaseKind,
}

/// A marked peak: the value `p_mpa` \[MPa\] at time `t_s` \[s\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Time of the peak \[s\].
    pub t_s: f64,
    /// Pressure at the peak \[MPa\].
    pub p_mpa: f64,
}

/// One recorded (or simulated) run for [`run_pressures`].
#[derive(Debug, Clone, Copy)]
pub struct RunPlot<'a> {
    /// Run name shown in the title (a file name, for instance). Drawn as pixels, not markup.
    pub name: &'a str,
    /// Time \[s\].
    pub t_s: &'a [f64],
    /// Piston-side line pressure p \[MPa\], same length as `t_s`.
    pub p_piston_mpa: &'a [f64],
    /// Accumulator pressure P_A \[MPa\], same length as `t_s`, if recorded.
    pub p_accumulator_mpa: Option<&'a [f64]>,
    /// Cycle phases to shade.
    pub phases: &'a [Phase],
    /// Per-cycle peaks of the piston-side pressure to mark.
    pub peaks: &'a [Peak],
}

impl<'a> RunPlot<'a> {
    /// A run from a trace of the shared schema: its [`P_PISTON_MPA`] column (required) and
    /// [`P_ACCUMULATOR_MPA`] column (if present) over [`T_S`].
    ///
    /// [`P_PISTON_MPA`]: hydrobench_model::trace::P_PISTON_MPA
    /// [`P_ACCUMULATOR_MPA`]: hydrobench_model::trace::P_ACCUMULATOR_MPA
    /// [`T_S`]: hydrobench_model::trace::T_S
    pub fn from_trace(
        name: &'a str,
        trace: &'a Trace,
        phases: &'a [Phase],
        peaks: &'a [Peak],
    ) -> Result<Self> {
        let piston = Xy::from_trace(trace, hydrobench_model::trace::P_PISTON_MPA)?;
        Ok(RunPlot {
            name,
            t_s: piston.x,
            p_piston_mpa: piston.y,
            p_accumulator_mpa: trace.column(hydrobench_model::trace::P_ACCUMULATOR_MPA),
            phases,
            peaks,
        })
    }
}

/// One point of the design sweep for [`design_sweep`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepPoint {
    /// Accumulator volume V0 \[L\].
    pub v0_l: f64,
    /// Precharge pressure P0 \[MPa\].
    pub p0_mpa: f64,
    /// Peak piston-side pressure of the simulated cycle \[MPa\].
    pub peak_mpa: f64,
    /// Energy returned by the accumulator per cycle \[J\].
    pub recovered_j: f64,
}
