//! Scenarios (`data/scenarios/*.toml`) and the runner that turns one into a [`Trace`] and a
//! [`RunSummary`].
//!
//! A scenario is a sequence of *moves*. A move opens the directional valve with a linear
//! ramp, holds it until the boom reaches its target angle (an event located on the solver's
//! dense output), closes it with a ramp and dwells. `kind = "lift"` is one lift from rest
//! (the paper's calculated case), padded with rest to `t_end_s`; `kind = "bench-series"` is
//! `cycles` times (lower with load, lift), the load of each cycle taken from `loads_kg`.
//! At the start of each bench cycle the load is exchanged quasi-statically while the boom
//! is held: the line pressure is set to the holding pressure of the new load (the only
//! state reset; angle, speed and accumulator pressure carry over).
//!
//! The module's parts, one concern each (all public items are re-exported here):
//! - `file`: the scenario file format ([`Scenario`], [`Kind`]), parsed and validated;
//! - `energy`: the energy bookkeeping of a stretch of a run ([`Energies`], the balance);
//! - `record`: what a run records on its output grid (the trace's columns, the peak, the
//!   stroke check);
//! - `runner`: one solver driving the model through valve segments, moves and dwells;
//! - `moves`: a scenario's run, its moves and cycles ([`run_with`], [`RunOptions`], and the
//!   shorthand [`run`]);
//! - `replay`: a recorded stretch driven by its own valve command from its own initial
//!   state ([`simulate_inputs`], [`simulate_inputs_at`]), for the fit and model-vs-experiment.

use serde::Serialize;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::solver::SolverStats;
use crate::trace::Trace;

mod energy;
mod file;
mod moves;
mod record;
mod replay;
mod runner;

pub use energy::Energies;
pub use file::{BENCH_SERIES_TOML, Kind, PAPER_LIFT_TOML, Scenario};
pub use moves::{run, run_with};
pub use record::STOP_OVERTRAVEL_M;
pub use replay::{
    INPUT_OUTPUT_DT_S, InitialState, Load, load_mass_for_holding, simulate_inputs,
    simulate_inputs_at, valve_breakpoints,
};

/// Pa per MPa.
const MPA: f64 = 1e6;
/// m^3/s per L/min.
const LPM: f64 = 1e-3 / 60.0;

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolverChoice {
    /// The adaptive Rosenbrock method with relative tolerance `rtol`.
    Adaptive {
        /// Relative tolerance (absolute tolerances are `rtol` times the states' scales).
        rtol: f64,
    },
    /// The paper's explicit scheme with step `h` \[s\].
    Paper {
        /// Grid step \[s\].
        h: f64,
    },
}

impl Default for SolverChoice {
    fn default() -> Self {
        SolverChoice::Adaptive { rtol: 1e-6 }
    }
}

impl SolverChoice {
    /// An error for a step of the paper's scheme that is not a positive number.
    fn check(self) -> Result<()> {
        match self {
            SolverChoice::Paper { h } if !(h.is_finite() && h > 0.0) => Err(Error::Scenario {
                field: "step".into(),
                reason: format!("must be positive, found {h}"),
            }),
            _ => Ok(()),
        }
    }
}

/// The error for an accumulator pressure `p_a_mpa` [MPa] below the precharge, in `field`.
fn below_precharge(field: &str, p_a_mpa: f64, params: &Params) -> Error {
    Error::Scenario {
        field: field.to_owned(),
        reason: format!(
            "{p_a_mpa} MPa is below the precharge P0 = {} MPa (the gas law holds for P_A >= P0)",
            params.p0 / MPA
        ),
    }
}

/// How to run a simulation: with or without the accumulator, which integrator, which
/// columns to record. One set of options for a scenario ([`run_with`]) and for a recorded
/// stretch driven by its inputs ([`simulate_inputs`], [`simulate_inputs_at`]).
///
/// ```
/// use hydrobench_model::scenario::{Output, RunOptions, SolverChoice};
/// let options = RunOptions::new(true)
///     .solver(SolverChoice::Adaptive { rtol: 1e-8 })
///     .output(Output::StatesWithoutEnergies);
/// assert!(options.accumulator);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// True with the accumulator connected.
    pub accumulator: bool,
    /// The integrator (default: [`SolverChoice::default`]).
    pub solver: SolverChoice,
    /// The columns recorded (default: [`Output::Full`]).
    pub output: Output,
}

impl RunOptions {
    /// With (`true`) or without the accumulator, the default solver, every column.
    pub fn new(accumulator: bool) -> RunOptions {
        RunOptions {
            accumulator,
            solver: SolverChoice::default(),
            output: Output::Full,
        }
    }

    /// The integrator.
    pub fn solver(mut self, solver: SolverChoice) -> RunOptions {
        self.solver = solver;
        self
    }

    /// The columns recorded.
    pub fn output(mut self, output: Output) -> RunOptions {
        self.output = output;
        self
    }
}

/// Which columns a run records on its output grid. The integration, the summary (peaks,
/// energies, lift times) and the recorded states are the same either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Output {
    /// Every column of [`crate::trace::MODEL_COLUMNS`]: the states plus the flows, the valve
    /// command, the cumulative energies and the stored energies at every sample (what
    /// `simulate` writes and the figures plot).
    #[default]
    Full,
    /// The states only, [`crate::trace::STATE_COLUMNS`]: for callers that keep only the summary
    /// (sweeps). About half the cost of [`Output::Full`] on a 2 ms grid.
    States,
    /// The states only, and not even the energy integrals: the solver carries the four
    /// states alone (the same steps and states as the other two), and the summary's
    /// energies, energy share and balance residual are NaN (its peaks, lift times and
    /// counters are kept). For callers that compare pressures: the fit's residuals, the
    /// model-vs-experiment replay.
    StatesWithoutEnergies,
}

/// One bench cycle (or the one lift of a lift scenario).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleSummary {
    /// 1-based cycle number.
    pub cycle: usize,
    /// Load in the grab \[kg\] (NaN when the parameter file's load is used).
    pub load_kg: f64,
    /// Start time \[s\].
    pub t_start_s: f64,
    /// Highest piston-side pressure in the cycle \[MPa\].
    pub peak_pressure_mpa: f64,
    /// Highest piston-side pressure during the lift \[MPa\].
    pub peak_lift_mpa: f64,
    /// Time from opening the valve to reaching phi_top \[s\].
    pub lift_time_s: f64,
    /// Accumulator pressure at the start of the lift \[MPa\].
    pub p_accumulator_lift_start_mpa: f64,
    /// Energies during the lift (opening ramp, hold, closing ramp).
    pub lift: Energies,
    /// Energies during the whole cycle.
    pub cycle_energies: Energies,
}

/// Headline figures of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// True with the accumulator connected.
    pub accumulator: bool,
    /// Highest piston-side pressure of the run \[MPa\].
    pub peak_pressure_mpa: f64,
    /// When it occurred \[s\].
    pub peak_time_s: f64,
    /// Accumulator energy delivered into the line during the lifts / hydraulic energy
    /// delivered to the boom cylinder during the lifts (the issue's definition).
    pub accumulator_energy_share: f64,
    /// Energies of the whole run (sums over cycles).
    pub energies: Energies,
    /// Energies of all lifts.
    pub lift_energies: Energies,
    /// Largest relative energy-balance residual of any cycle.
    pub max_balance_residual: f64,
    /// Mean lift time \[s\].
    pub mean_lift_time_s: f64,
    /// Per cycle.
    pub cycles: Vec<CycleSummary>,
    /// Solver counters.
    pub stats: SolverStats,
}

/// A simulated run: the trace and its summary.
#[derive(Debug, Clone)]
pub struct Run {
    /// The sampled trace (shared schema of [`crate::trace`]).
    pub trace: Trace,
    /// Headline figures.
    pub summary: RunSummary,
}
