//! Argument groups that several commands share, flattened into their `Args`: one flag, one
//! help text, one loader.

use std::path::PathBuf;

use anyhow::Context;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_reports::Lang;
use hydrobench_reports::units::PressureUnit;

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
        Ok(hydrobench_analyse::report::load_params(
            self.params.as_deref(),
        )?)
    }
}

/// The recordings a model command reads and the parameters it starts from (`fit`, `check`,
/// `diagnose`).
#[derive(clap::Args)]
pub struct ModelInputs {
    #[command(flatten)]
    pub recordings: Recordings,
    #[command(flatten)]
    pub params: ParamsFile,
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

/// `--lang` and `--units`: how a command shows its numbers (computation stays in MPa).
#[derive(clap::Args, Clone, Copy)]
pub struct Shown {
    /// Language of the printed tables and of the report: en or ru.
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
    /// Pressure unit of the printed tables and of the report's tables and figures: bar, MPa
    /// or psi (JSON, CSV, Parquet, summary.json and the --xlsx workbook stay in MPa, as their
    /// `_mpa` names and heads say; so does the trend report of a catalog).
    #[arg(long, default_value = "MPa", ignore_case = true, value_parser = super::units_parser())]
    pub units: PressureUnit,
}

/// `--xlsx FILE [--force]`: the results as an Excel workbook (`hydrobench_analyse::xlsx`).
#[derive(clap::Args)]
pub struct WorkbookFile {
    /// Also write an Excel workbook (.xlsx): Table 1 (and the report's Table 2) as Excel's
    /// Data Analysis tools lay them out, the cycles, the energies, the runs' metadata (and the
    /// report's diagnosis); labels in --lang, pressures in MPa and energies in kJ.
    #[arg(long, value_name = "FILE")]
    pub xlsx: Option<PathBuf>,
    /// Overwrite an existing --xlsx FILE (without it an existing file is refused, exit 2).
    #[arg(long, requires = "xlsx")]
    pub force: bool,
}

impl WorkbookFile {
    /// Refuses a bad --xlsx FILE before any work is done (see `xlsx::check_target`).
    pub fn check(&self) -> anyhow::Result<()> {
        if let Some(path) = &self.xlsx {
            hydrobench_analyse::xlsx::check_target(path, self.force)?;
        }
        Ok(())
    }

    /// Writes `workbook` to --xlsx FILE, when given.
    pub fn write(&self, workbook: &hydrobench_analyse::xlsx::Workbook<'_>) -> anyhow::Result<()> {
        if let Some(path) = &self.xlsx {
            workbook.write(path, self.force)?;
        }
        Ok(())
    }
}
