//! The scenario file format (`data/scenarios/*.toml`): what a run does, parsed and
//! validated; [`super::run`] carries it out.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, parse_toml, read_text};

/// The bench scenario shipped with the crate.
pub const BENCH_SERIES_TOML: &str = include_str!("../../../data/scenarios/bench-series.toml");
/// The paper's calculated case shipped with the crate.
pub const PAPER_LIFT_TOML: &str = include_str!("../../../data/scenarios/paper-lift.toml");

/// What a scenario does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// One lift from rest to `phi_top_rad`, then rest until `t_end_s`.
    Lift,
    /// `cycles` x (lower to `phi_bottom_rad`, lift to `phi_top_rad`).
    BenchSeries,
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// What it models.
    pub description: String,
    /// Lift or bench series.
    pub kind: Kind,
    /// Oil temperature written to the trace [°C] (constant: the model is isothermal).
    pub t_oil_c: f64,
    /// Sampling interval of the trace \[s\].
    pub output_dt_s: f64,
    /// Duration of each valve ramp (opening and closing) \[s\].
    pub ramp_s: f64,
    /// Rest before the first move and after every move \[s\].
    pub dwell_s: f64,
    /// Valve opening when lifting [%] (0..100).
    pub valve_lift_pct: f64,
    /// Valve opening when lowering [%] (0..100, magnitude).
    pub valve_lower_pct: f64,
    /// Boom angle at the start \[rad\].
    pub phi_start_rad: f64,
    /// Angle at which the lift valve starts closing \[rad\].
    pub phi_top_rad: f64,
    /// Angle at which the lowering valve starts closing \[rad\] (bench series).
    pub phi_bottom_rad: f64,
    /// Accumulator pressure at the start \[MPa\] (with the accumulator).
    pub p_accumulator_start_mpa: f64,
    /// End of the run \[s\] (lift: rest is added up to this time).
    pub t_end_s: f64,
    /// Number of bench cycles.
    pub cycles: usize,
    /// Load in the grab per cycle \[kg\] (bench series: one per cycle; lift: empty = the
    /// parameter file's G_logs, J_logs, or one value).
    pub loads_kg: Vec<f64>,
    /// Longest time a move may hold the valve open before it is an error \[s\].
    pub max_move_s: f64,
}

impl Scenario {
    /// Reads and validates a scenario file. Its errors do not name the file: the caller does.
    pub fn load(path: &Path) -> Result<Scenario> {
        Scenario::from_toml_str(&read_text(path)?)
    }

    /// Parses and validates a scenario document.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let s: Scenario = parse_toml("scenario", text)?;
        s.validate()?;
        Ok(s)
    }

    /// The paper's calculated case (`data/scenarios/paper-lift.toml`).
    pub fn paper_lift() -> Result<Scenario> {
        Scenario::from_toml_str(PAPER_LIFT_TOML)
    }

    /// The bench series (`data/scenarios/bench-series.toml`).
    pub fn bench_series() -> Result<Scenario> {
        Scenario::from_toml_str(BENCH_SERIES_TOML)
    }

    fn validate(&self) -> Result<()> {
        let field = |f: &str, reason: String| Error::Scenario {
            field: f.to_owned(),
            reason,
        };
        let positive = [
            ("output_dt_s", self.output_dt_s),
            ("ramp_s", self.ramp_s),
            ("t_end_s", self.t_end_s),
            ("max_move_s", self.max_move_s),
            ("p_accumulator_start_mpa", self.p_accumulator_start_mpa),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(field(name, format!("must be positive, found {v}")));
            }
        }
        if !(self.dwell_s.is_finite() && self.dwell_s >= 0.0) {
            return Err(field(
                "dwell_s",
                format!("must not be negative, found {}", self.dwell_s),
            ));
        }
        for (name, v) in [
            ("valve_lift_pct", self.valve_lift_pct),
            ("valve_lower_pct", self.valve_lower_pct),
        ] {
            if !(v > 0.0 && v <= 100.0) {
                return Err(field(name, format!("must lie in (0, 100] %, found {v}")));
            }
        }
        if self.kind == Kind::Lift && self.phi_top_rad <= self.phi_start_rad {
            return Err(field(
                "phi_top_rad",
                format!(
                    "must be above phi_start_rad = {}, found {}",
                    self.phi_start_rad, self.phi_top_rad
                ),
            ));
        }
        if let Some(m) = self.loads_kg.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
            return Err(field(
                "loads_kg",
                format!("masses must be positive, found {m}"),
            ));
        }
        match self.kind {
            Kind::BenchSeries => {
                if self.cycles == 0 {
                    return Err(field("cycles", "must be at least 1".into()));
                }
                if self.loads_kg.len() != self.cycles {
                    return Err(field(
                        "loads_kg",
                        format!(
                            "needs one load per cycle: {} cycles, {} loads",
                            self.cycles,
                            self.loads_kg.len()
                        ),
                    ));
                }
                if self.phi_bottom_rad >= self.phi_top_rad {
                    return Err(field(
                        "phi_bottom_rad",
                        format!(
                            "must be below phi_top_rad = {}, found {}",
                            self.phi_top_rad, self.phi_bottom_rad
                        ),
                    ));
                }
            }
            Kind::Lift => {
                if self.loads_kg.len() > 1 {
                    return Err(field(
                        "loads_kg",
                        format!(
                            "a lift takes at most one load, found {}",
                            self.loads_kg.len()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
