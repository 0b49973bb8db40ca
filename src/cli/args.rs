//! Argument groups that several commands share, flattened into their `Args`: one flag, one
//! help text, one loader.

use std::path::PathBuf;

use anyhow::Context;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;

/// The recordings a command reads: MCAP files, or folders of them (positional).
#[derive(clap::Args)]
pub struct Recordings {
    /// MCAP recordings (.mcap), or folders of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
}

/// `--params FILE`: the model's parameter file.
#[derive(clap::Args)]
pub struct ParamsFile {
    /// Parameter file (default: the built-in data/params/lv184a10.toml).
    #[arg(long)]
    pub params: Option<PathBuf>,
}

impl ParamsFile {
    /// The parameters of the file, or the built-in ones.
    pub fn load(&self) -> anyhow::Result<Params> {
        match &self.params {
            Some(p) => Params::load(p).with_context(|| format!("parameters {}", p.display())),
            None => Params::lv184a10().context("built-in parameters"),
        }
    }
}

/// `--params FILE --scenario FILE`: what the model runs.
#[derive(clap::Args)]
pub struct ModelFiles {
    #[command(flatten)]
    pub params: ParamsFile,
    /// Scenario file (data/scenarios/paper-lift.toml, the paper's lift, or
    /// bench-series.toml, the bench's cycles with stored and returned energy).
    #[arg(long)]
    pub scenario: PathBuf,
}

impl ModelFiles {
    /// The parameters and the scenario.
    pub fn load(&self) -> anyhow::Result<(Params, Scenario)> {
        let params = self.params.load()?;
        let scenario = Scenario::load(&self.scenario)
            .with_context(|| format!("scenario {}", self.scenario.display()))?;
        Ok((params, scenario))
    }
}
