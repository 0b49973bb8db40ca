//! `hydrobench simulate`: runs a scenario with the paper's model and writes the trace.

// The argument docs are the --help text, where `[s]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_model::bench::Accumulator;
use hydrobench_model::scenario::{self, Run, SolverChoice};
use serde_json::json;

use super::args::ModelFiles;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelFiles,
    /// Run only with (on) or without (off) the accumulator; both when omitted.
    #[arg(long, value_parser = super::fit::accumulator_arg())]
    pub accumulator: Option<Accumulator>,
    /// Integrator: adaptive (Rosenbrock, default) or paper (the paper's explicit scheme).
    #[arg(long, default_value = "adaptive", value_parser = ["adaptive", "paper"])]
    pub solver: String,
    /// Step of the paper's scheme [s].
    #[arg(long, default_value_t = 1e-4)]
    pub step: f64,
    /// Relative tolerance of the adaptive solver.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Output trace (.csv or .parquet). With both configurations, `-with` and `-without` are
    /// appended to the file stem. Without it (only with `--json`) no trace is written.
    #[arg(long, required_unless_present = "json")]
    pub out: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Writes named columns to .csv or .parquet (by extension) through the analyse crate's
/// table writer, the one path every table output of hydrobench takes.
pub fn write_columns(path: &Path, columns: &[(&str, &[f64])]) -> anyhow::Result<()> {
    hydrobench_analyse::table::write_columns(path, columns)
        .with_context(|| format!("writing {}", path.display()))
}

fn out_path(out: &Path, suffix: Option<&str>) -> PathBuf {
    match suffix {
        None => out.to_path_buf(),
        Some(s) => {
            let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("trace");
            let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("csv");
            out.with_file_name(format!("{stem}-{s}.{ext}"))
        }
    }
}

fn summary_json(r: &Run, path: Option<&Path>) -> serde_json::Value {
    let s = &r.summary;
    json!({
        "out": path.map(|p| p.display().to_string()),
        "peak_pressure_mpa": s.peak_pressure_mpa,
        "peak_time_s": s.peak_time_s,
        "accumulator_energy_share": s.accumulator_energy_share,
        "energies_kj": s.energies,
        "lift_energies_kj": s.lift_energies,
        "energy_balance_residual": s.max_balance_residual,
        "mean_lift_time_s": s.mean_lift_time_s,
        "cycle_peaks_mpa": s.cycles.iter().map(|c| c.peak_pressure_mpa).collect::<Vec<_>>(),
        "solver": s.stats,
    })
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let (params, scenario) = args.model.load()?;
    let solver = match args.solver.as_str() {
        "paper" => SolverChoice::Paper { h: args.step },
        _ => SolverChoice::Adaptive { rtol: args.rtol },
    };
    let configs: Vec<bool> = match args.accumulator {
        Some(a) => vec![a.is_connected()],
        None => vec![true, false],
    };
    let mut report = serde_json::Map::new();
    let mut peaks = (None, None);
    for &acc in &configs {
        let name = if acc { "with" } else { "without" };
        let r = scenario::run(&params, &scenario, acc, solver)
            .with_context(|| format!("simulating {} {name} accumulator", scenario.name))?;
        let path = args
            .out
            .as_deref()
            .map(|o| out_path(o, (configs.len() > 1).then_some(name)));
        if let Some(path) = &path {
            let cols: Vec<(&str, &[f64])> = r.trace.columns().collect();
            write_columns(path, &cols)?;
        }
        if acc {
            peaks.0 = Some(r.summary.peak_pressure_mpa);
        } else {
            peaks.1 = Some(r.summary.peak_pressure_mpa);
        }
        if !args.json {
            eprintln!(
                "{} {name} accumulator: peak {:.3} MPa, energy share {:.3}, {} steps ({} rejected), {:.1} ms -> {}",
                scenario.name,
                r.summary.peak_pressure_mpa,
                r.summary.accumulator_energy_share,
                r.summary.stats.steps,
                r.summary.stats.rejected,
                r.summary.stats.wall_time_s * 1e3,
                path.as_ref()
                    .map_or("(not written)".into(), |p| p.display().to_string())
            );
        }
        report.insert(name.to_owned(), summary_json(&r, path.as_deref()));
    }
    let mut peak_obj = serde_json::Map::new();
    if let Some(p) = peaks.0 {
        peak_obj.insert("with".into(), json!(p));
    }
    if let Some(p) = peaks.1 {
        peak_obj.insert("without".into(), json!(p));
    }
    report.insert(
        "peak_pressure_mpa".into(),
        serde_json::Value::Object(peak_obj),
    );
    if let (Some(with), Some(without)) = peaks {
        report.insert("peak_ratio".into(), json!(without / with));
    }
    if let Some(with) = report
        .get("with")
        .and_then(|w| w.get("accumulator_energy_share"))
        .cloned()
    {
        report.insert("accumulator_energy_share".into(), with);
    }
    report.insert("scenario".into(), json!(scenario.name));
    if args.json {
        writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&serde_json::Value::Object(report))?
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
