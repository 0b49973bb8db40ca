//! `hydrobench fit`: fits free model parameters to recorded pressure traces
//! (Levenberg-Marquardt, `hydrobench_model::fit`) and writes the fitted parameter file.
//! Exit 0 with the file written; [`NOT_IDENTIFIABLE`] (3) when two free parameters cannot be
//! told apart from the data (seen on the first Jacobian): the combination they determine is
//! printed and no file is written; 2 on bad input or a fit that fails.
//! Also home of what `check` shares with it: the command-line side of
//! `hydrobench_analyse::replay` (a recording loaded, its warnings printed, cut into
//! replayable cycles).

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use hydrobench_analyse::Error;
use hydrobench_analyse::cycles::{CycleOptions, segment};
use hydrobench_analyse::load::{LoadOptions, LoadedRun, expand_paths, load_recording};
use hydrobench_analyse::replay::{ReplayCycles, replay_cycles};
use hydrobench_model::bench::Accumulator;
use hydrobench_model::fit::{FitOptions, FitReport, NotIdentifiable, STOP_IF_CORRELATED, fit};
use hydrobench_model::params::Params;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use super::args::ModelInputs;

/// Exit code of a fit whose free parameters the data cannot tell apart.
pub const NOT_IDENTIFIABLE: u8 = 3;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The recordings and the parameters the fit starts from.
    #[command(flatten)]
    pub input: ModelInputs,
    /// Free parameters, comma-separated keys of the parameter file (case does not matter):
    /// e.g. E_red,d_ak,c_visc. The others stay fixed.
    #[arg(long, required = true, value_delimiter = ',')]
    pub free: Vec<String>,
    /// Cycles of each recording to fit, 1-based: "1-3", "2,5,7-9" (default: all).
    #[arg(long)]
    pub cycles: Option<String>,
    /// Accumulator connected (on) or not (off); default: the recording's `accumulator`
    /// metadata, else its accumulator pressure.
    #[arg(long, value_parser = accumulator_arg())]
    pub accumulator: Option<Accumulator>,
    /// Where to write the fitted parameter file (readable by simulate, report and check).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `--accumulator on|off` (clap lists the two values in the help and in its error).
pub fn accumulator_arg() -> impl clap::builder::TypedValueParser<Value = Accumulator> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["on", "off"]).try_map(|s| s.parse::<Accumulator>())
}

/// Loads one recording (printing its warnings) and cuts it into the cycles selected by
/// `wanted` (all when None), with the accumulator setting of `accumulator`, else the
/// recording's (`hydrobench_analyse::accumulator::decide`).
pub fn load_cycles(
    path: &Path,
    accumulator: Option<Accumulator>,
    wanted: Option<&BTreeSet<usize>>,
) -> anyhow::Result<(LoadedRun, ReplayCycles)> {
    // Its errors name the file.
    let run = load_recording(path, &LoadOptions::default())?;
    if let Some(damage) = &run.damage {
        eprintln!("warning: {}: {damage}", path.display());
    }
    let segments = segment(&run.trace, &CycleOptions::default())
        .with_context(|| format!("{}: finding the cycles", path.display()))?;
    let cycles = replay_cycles(&run, &segments, accumulator, wanted).map_err(|e| {
        // The flag that resolves it, for the errors one of ours resolves (they have no
        // source to keep).
        let hint = match &e {
            Error::AccumulatorUnknown | Error::RunMeta(_) => "; pass --accumulator on|off",
            Error::NoSuchCycle { .. } => " (--cycles)",
            _ => return anyhow::Error::new(e).context(path.display().to_string()),
        };
        anyhow::anyhow!("{}: {e}{hint}", path.display())
    })?;
    if let Some(w) = &cycles.decision.warning {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok((run, cycles))
}

/// Parses "1-3,5" into cycle numbers.
pub fn parse_cycles(text: &str) -> anyhow::Result<BTreeSet<usize>> {
    let mut out = BTreeSet::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .ok()
                .filter(|n| *n >= 1)
                .with_context(|| {
                    format!("--cycles {text:?}: {s:?} is not a cycle number (1, 2, ...)")
                })
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    bail!("--cycles {text:?}: range {part:?} runs backwards");
                }
                out.extend(a..=b);
            }
            None => {
                out.insert(num(part)?);
            }
        }
    }
    if out.is_empty() {
        bail!("--cycles {text:?} names no cycle");
    }
    Ok(out)
}

/// The recordings named on the command line (folders expanded).
pub fn input_files(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let files = expand_paths(inputs).context("listing the inputs")?;
    if files.is_empty() {
        bail!("no .mcap recordings in {inputs:?}");
    }
    Ok(files)
}

/// The parameter file's key for a name given on the command line (exact, else ignoring
/// case).
fn resolve_key(params: &Params, name: &str) -> anyhow::Result<String> {
    let keys: Vec<&String> = params.entries().keys().collect();
    if keys.iter().any(|k| *k == name) {
        return Ok(name.to_owned());
    }
    let matches: Vec<&&String> = keys
        .iter()
        .filter(|k| k.eq_ignore_ascii_case(name))
        .collect();
    match matches.as_slice() {
        [one] => Ok((**one).clone()),
        _ => bail!(
            "--free: unknown parameter {name:?}; the parameter file has {}",
            keys.iter()
                .map(|k| k.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.5e}"))
}

fn print_report(out: &mut impl Write, r: &FitReport, written: &Path) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<10} {:>13} {:>13} {:>12} {:>29}",
        "parameter", "start", "estimate", "std. error", "95 % interval"
    )?;
    for p in &r.parameters {
        if r.is_unidentifiable(&p.name) {
            writeln!(
                out,
                "{:<10} {:>13.5e} {:>13.5e}   cannot be told apart from the data",
                p.name, p.start, p.estimate
            )?;
        } else {
            writeln!(
                out,
                "{:<10} {:>13.5e} {:>13.5e} {:>12} [{}, {}]{}",
                p.name,
                p.start,
                p.estimate,
                fmt_opt(p.standard_error),
                fmt_opt(p.lower_95),
                fmt_opt(p.upper_95),
                if p.at_bound { " (at its bound)" } else { "" }
            )?;
        }
    }
    for u in &r.unidentifiable {
        writeln!(
            out,
            "not identifiable: {}: {}",
            u.parameters.join(", "),
            u.reason
        )?;
    }
    if let Some(corr) = &r.correlation
        && r.parameters.len() > 1
    {
        writeln!(out, "correlation:")?;
        for (p, row) in r.parameters.iter().zip(corr) {
            let cells: Vec<String> = row
                .iter()
                .map(|c| {
                    if c.is_nan() {
                        format!("{:>7}", "-")
                    } else {
                        format!("{c:>7.3}")
                    }
                })
                .collect();
            writeln!(out, "  {:<10} {}", p.name, cells.join(" "))?;
        }
    }
    let loads: Vec<String> = r
        .loads
        .iter()
        .map(|l| format!("{:.1}", l.estimate))
        .collect();
    writeln!(out, "cycle loads [kg]: {}", loads.join(", "))?;
    let d = &r.valve_delay;
    writeln!(
        out,
        "valve delay: {:.3} ms{}",
        d.estimate * 1e3,
        d.standard_error
            .map_or(String::new(), |se| format!(" (se {:.3} ms)", se * 1e3))
    )?;
    writeln!(
        out,
        "residual RMS: piston {:.4} MPa (noise {:.4}){}; weighted {:.3} (start {:.3})",
        r.piston.rms_mpa,
        r.piston.noise_mpa,
        r.accumulator.map_or(String::new(), |a| format!(
            ", accumulator {:.4} MPa (noise {:.4})",
            a.rms_mpa, a.noise_mpa
        )),
        r.residual_rms,
        r.start_rms
    )?;
    writeln!(
        out,
        "{} cycles, {} residuals, {} iterations, {} evaluations, {} simulations, {:.2} s; {}",
        r.cycles,
        r.residuals,
        r.iterations,
        r.evaluations,
        r.simulations,
        r.wall_time_s,
        r.termination
    )?;
    writeln!(out, "fitted parameters -> {}", written.display())
}

fn print_not_identifiable(
    out: &mut impl Write,
    v: &NotIdentifiable,
    not_written: &Path,
) -> std::io::Result<()> {
    let c = &v.combination;
    let [a, b] = &v.parameters;
    writeln!(
        out,
        "not identifiable: {a} and {b} cannot be told apart from these data \
         (correlation {:.4} on the first Jacobian, limit {})",
        v.correlation, v.limit
    )?;
    writeln!(
        out,
        "the data determine {} = {:.5e} {}{}",
        c.expression,
        c.value,
        c.unit,
        c.standard_error
            .map_or(String::new(), |se| format!(" (se {se:.2e})"))
    )?;
    writeln!(
        out,
        "  exponent {:.4} (measured on the Jacobian: {:.4}); with {} held at {:.5e}: {} = {:.5e}{}",
        c.exponent,
        c.exponent_from_data,
        c.held,
        c.held_value,
        c.parameter,
        c.at_held.estimate,
        c.at_held
            .standard_error
            .map_or(String::new(), |se| format!(" (se {se:.2e})"))
    )?;
    writeln!(out, "to separate them: {}", v.separate_with)?;
    writeln!(
        out,
        "{} simulations, {:.2} s; no parameter file written ({})",
        v.simulations,
        v.wall_time_s,
        not_written.display()
    )
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let params = args.input.params.load()?;
    let free: Vec<String> = args
        .free
        .iter()
        .map(|n| resolve_key(&params, n.trim()))
        .collect::<anyhow::Result<_>>()?;
    let wanted = args.cycles.as_deref().map(parse_cycles).transpose()?;
    let mut cycles = Vec::new();
    let files = input_files(&args.input.recordings.inputs)?;
    for path in &files {
        let (_, rec) = load_cycles(path, args.accumulator, wanted.as_ref())?;
        cycles.extend(rec.cycles);
    }
    let bar = ProgressBar::new_spinner();
    bar.set_style(ProgressStyle::with_template(
        "{spinner} fit {msg} [{elapsed}]",
    )?);
    let free_refs: Vec<&str> = free.iter().map(String::as_str).collect();
    let options = FitOptions {
        stop_if_correlated: Some(STOP_IF_CORRELATED),
        ..FitOptions::new(&free_refs)
    };
    let fitted = fit(&params, &cycles, &options, &mut |p| {
        bar.set_message(format!(
            "iteration {}, evaluation {}, weighted RMS {:.3}",
            p.iterations, p.evaluations, p.rms
        ));
        bar.tick();
    });
    bar.finish_and_clear();
    let report = match fitted {
        Err(hydrobench_model::Error::NotIdentifiable(verdict)) => {
            // No file: one of the two would be an arbitrary point of a line.
            if args.json {
                let v = json!({
                    "out": null,
                    "verdict": "not_identifiable",
                    "not_identifiable": verdict,
                });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                print_not_identifiable(out, &verdict, &args.out)?;
            }
            return Ok(ExitCode::from(NOT_IDENTIFIABLE));
        }
        other => other.context("fitting")?,
    };
    let header = format!(
        "Fitted by hydrobench fit ({}) to {} cycles of {}\nfree: {}; weighted residual RMS {:.4}, {} iterations, {}",
        env!("CARGO_PKG_VERSION"),
        report.cycles,
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        free.join(", "),
        report.residual_rms,
        report.iterations,
        report.termination
    );
    std::fs::write(&args.out, report.fitted.to_toml_string(&header))
        .with_context(|| format!("writing {}", args.out.display()))?;
    if args.json {
        let v = json!({
            "out": args.out.display().to_string(),
            "verdict": "fitted",
            "fit": report,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        print_report(out, &report, &args.out)?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycle_lists_parse() {
        let c = parse_cycles("1-3, 5,7-8").expect("valid");
        assert_eq!(c.into_iter().collect::<Vec<_>>(), [1, 2, 3, 5, 7, 8]);
        assert!(parse_cycles("3-1").is_err());
        assert!(parse_cycles("0").is_err());
        assert!(parse_cycles("x").is_err());
    }
}
