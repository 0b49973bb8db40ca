//! `hydrobench sweep`: the accumulator design chart, V0 x P0 x d_ak in parallel.

// The argument docs are the --help text, where `[L]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use hydrobench_model::scenario::SolverChoice;
use hydrobench_model::sweep::{SweepGrid, sweep};

use super::args::ModelFiles;
use super::simulate::write_columns;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelFiles,
    /// Accumulator volumes [L], comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [4.0, 6.0, 8.0, 10.0, 12.0])]
    pub v0_l: Vec<f64>,
    /// Precharge pressures [MPa], comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [5.0, 6.0, 7.0, 8.0, 9.0])]
    pub p0_mpa: Vec<f64>,
    /// Throttle bores [mm], comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [4.0])]
    pub d_ak_mm: Vec<f64>,
    /// Relative tolerance of the adaptive solver.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Output table (.csv or .parquet).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (params, scenario) = args.model.load()?;
    let grid = SweepGrid {
        v0_m3: args.v0_l.iter().map(|v| v * 1e-3).collect(),
        p0_pa: args.p0_mpa.iter().map(|v| v * 1e6).collect(),
        d_ak_m: args.d_ak_mm.iter().map(|v| v * 1e-3).collect(),
    };
    if grid.is_empty() {
        bail!("empty grid: give at least one value for --v0-l, --p0-mpa and --d-ak-mm");
    }
    let bar = indicatif::ProgressBar::new(grid.len() as u64);
    let result = sweep(
        &params,
        &scenario,
        &grid,
        SolverChoice::Adaptive { rtol: args.rtol },
        &|done, _| bar.set_position(done as u64),
    );
    bar.finish_and_clear();
    let cols = result.columns();
    let refs: Vec<(&str, &[f64])> = cols.iter().map(|(n, c)| (*n, c.as_slice())).collect();
    write_columns(&args.out, &refs)?;
    let failed: Vec<_> = result.failures().collect();
    for f in &failed {
        eprintln!(
            "point V0 = {} L, P0 = {} MPa, d_ak = {} mm failed: {}",
            f.v0_m3 * 1e3,
            f.p0_pa / 1e6,
            f.d_ak_m * 1e3,
            f.error.as_deref().unwrap_or("")
        );
    }
    eprintln!(
        "{} points ({} failed) -> {}",
        result.points.len(),
        failed.len(),
        args.out.display()
    );
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
