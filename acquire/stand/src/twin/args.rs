//! The command-line choice of the virtual stand's plant, shared by `hydrobench-acquire sim`
//! and `hydrobench demo`: the twin (default) or the paper's model itself, the twin's
//! parameter file and the stand's condition.

use std::collections::BTreeMap;
use std::path::PathBuf;

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::trace::Trace;

use super::condition::Condition;
use super::params::TwinParams;
use crate::{Error, Result};

/// What the virtual stand simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PlantChoice {
    /// The stand twin: the paper's model plus friction, valve dynamics, air, temperature,
    /// transducers and pump ripple (acquire's `twin` module).
    #[default]
    Twin,
    /// The paper's model itself (the model fits its own trace exactly: for testing a fit).
    Model,
}

impl PlantChoice {
    /// The name in the run metadata.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantChoice::Twin => "twin",
            PlantChoice::Model => "model",
        }
    }
}

/// The plant options.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TwinArgs {
    /// The plant the virtual stand runs: the stand twin, or the paper's model itself.
    #[arg(long, value_enum, default_value_t = PlantChoice::Twin)]
    pub plant: PlantChoice,
    /// Twin parameter file (default: data/twin/lv184a10-stand.toml, built in).
    #[arg(long, value_name = "FILE")]
    pub twin: Option<PathBuf>,
    /// Condition of the stand: healthy, worn-seals, gas-leak, internal-leak or
    /// clogged-damper, with an optional severity in (0, 1): gas-leak=0.35.
    #[arg(long, default_value = "healthy", value_parser = parse_condition)]
    pub condition: Condition,
}

fn parse_condition(s: &str) -> std::result::Result<Condition, String> {
    s.parse::<Condition>().map_err(|e| e.to_string())
}

/// A simulated run and the metadata that says how it was made.
#[derive(Debug, Clone)]
pub struct PlantRun {
    /// The trace the virtual stand sends.
    pub trace: Trace,
    /// `plant`, `condition`, `twin` (the file) and the oil temperatures.
    pub metadata: BTreeMap<String, String>,
}

impl TwinArgs {
    /// The twin's parameters: the file, or the built-in twin.
    pub fn load(&self) -> Result<TwinParams> {
        match &self.twin {
            Some(path) => TwinParams::load(path),
            None => TwinParams::lv184a10_stand(),
        }
    }

    /// Simulates `scenario` on the chosen plant (`seed` drives the twin's operator).
    pub fn simulate(
        &self,
        params: &Params,
        scenario: &Scenario,
        accumulator: bool,
        seed: u64,
    ) -> Result<PlantRun> {
        let mut meta = BTreeMap::new();
        meta.insert(key::PLANT.into(), self.plant.as_str().into());
        meta.insert(key::CONDITION.into(), self.condition.to_string());
        let trace = match self.plant {
            PlantChoice::Model => {
                if self.condition != Condition::Healthy || self.twin.is_some() {
                    return Err(Error::Twin {
                        file: "--plant model".into(),
                        reason: "--condition and --twin need the twin (--plant twin)".into(),
                    });
                }
                scenario::run(params, scenario, accumulator, SolverChoice::default())?.trace
            }
            PlantChoice::Twin => {
                let twin = self.load()?;
                let run =
                    super::run::run(params, &twin, &self.condition, scenario, accumulator, seed)?;
                let file = self.twin.as_ref().map_or_else(
                    || "data/twin/lv184a10-stand.toml (built in)".to_owned(),
                    |p| p.display().to_string(),
                );
                meta.insert(key::TWIN.into(), file);
                meta.insert(key::T_OIL_END_C.into(), format!("{:.2}", run.t_oil_c.1));
                run.trace
            }
        };
        Ok(PlantRun {
            trace,
            metadata: meta,
        })
    }
}
