//! `hydrobench diagnose`: the stand's condition from recordings — seals, leakage, the
//! accumulator's precharge and the damper — each verdict with its evidence, the rule and
//! what to do (`hydrobench_analyse::diagnose`). Exit 0 when every verdict is OK, 1 on an
//! ALARM (or a WARN / UNKNOWN with `--strict`), 2 on bad input. `--save-baseline` stores
//! the accepted condition for `hydrobench check --baseline`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use hydrobench_analyse::diagnose::baseline::{Baseline, file_digest};
use hydrobench_analyse::diagnose::{Nominal, RunDiagnosis, Verdict, diagnose_run};
use hydrobench_analyse::load::{LoadOptions, LoadedRun, load_recording};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use serde_json::json;

use super::args::{ParamsFile, Recordings};
use super::fit::input_files;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub recordings: Recordings,
    #[command(flatten)]
    pub params: ParamsFile,
    /// Judge against this baseline (from `--save-baseline`) instead of the parameter file's
    /// nominal values.
    #[arg(long, value_name = "BASE.toml")]
    pub baseline: Option<PathBuf>,
    /// Store the diagnosed condition as the accepted baseline.
    #[arg(long, value_name = "BASE.toml")]
    pub save_baseline: Option<PathBuf>,
    /// Exit 1 on a WARN or an UNKNOWN too.
    #[arg(long)]
    pub strict: bool,
    /// Print the diagnosis as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Loads `path` and diagnoses it against `nominal`, refusing a baseline of another stand
/// or parameter file. Errors name the file.
pub fn diagnose_path(
    path: &Path,
    params: &Params,
    baseline: Option<&Baseline>,
) -> anyhow::Result<(LoadedRun, RunDiagnosis)> {
    let run = load_recording(path, &LoadOptions::default())?;
    let d = diagnose_loaded(&run, params, baseline).with_context(|| path.display().to_string())?;
    Ok((run, d))
}

/// [`diagnose_path`] for a run already loaded.
pub fn diagnose_loaded(
    run: &LoadedRun,
    params: &Params,
    baseline: Option<&Baseline>,
) -> anyhow::Result<RunDiagnosis> {
    if let Some(b) = baseline {
        b.check_compatible(run.metadata.get(key::STAND).map(String::as_str), params)?;
    }
    let nominal: &dyn Nominal = match baseline {
        Some(b) => b,
        None => params,
    };
    Ok(diagnose_run(run, params, nominal)?)
}

/// Prints one run's diagnosis.
pub fn print_diagnosis(out: &mut impl Write, d: &RunDiagnosis) -> std::io::Result<()> {
    writeln!(
        out,
        "{} ({} the accumulator, {} cycles): {}",
        d.path,
        if d.accumulator { "with" } else { "without" },
        d.cycles,
        d.worst().label()
    )?;
    for f in &d.findings {
        writeln!(
            out,
            "  {:<7} {:<13} {}",
            f.verdict.label(),
            f.key,
            f.evidence
        )?;
        if !f.rule.is_empty() {
            writeln!(out, "  {:<7} {:<13} rule: {}", "", "", f.rule)?;
        }
        if !f.action.is_empty() {
            writeln!(out, "  {:<7} {:<13} do: {}", "", "", f.action)?;
        }
    }
    Ok(())
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let params = args.params.load()?;
    let baseline = match &args.baseline {
        Some(p) => Some(Baseline::load(p)?),
        None => None,
    };
    let files = input_files(&args.recordings.inputs)?;
    let mut bad_input = false;
    let mut done: Vec<(RunDiagnosis, String, Option<String>)> = Vec::new();
    for path in &files {
        match diagnose_path(path, &params, baseline.as_ref()) {
            Ok((run, d)) => {
                if !args.json {
                    print_diagnosis(out, &d)?;
                }
                let sha = if args.save_baseline.is_some() {
                    file_digest(path)?
                } else {
                    String::new()
                };
                done.push((d, sha, run.metadata.get(key::STAND).cloned()));
            }
            Err(e) => {
                bad_input = true;
                eprintln!("error: {e:#}");
            }
        }
    }
    let worst = done
        .iter()
        .map(|(d, ..)| d.worst())
        .max()
        .unwrap_or(Verdict::Ok);
    if args.json {
        let v = json!({
            "runs": done.iter().map(|(d, ..)| d).collect::<Vec<_>>(),
            "worst": worst,
            "bad_input": bad_input,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    }
    if let Some(path) = &args.save_baseline {
        if bad_input {
            bail!(
                "no baseline written to {}: not every recording could be diagnosed",
                path.display()
            );
        }
        let mut stands: Vec<&String> = done.iter().filter_map(|(.., s)| s.as_ref()).collect();
        stands.dedup();
        if stands.len() > 1 {
            bail!(
                "no baseline written to {}: the recordings are of several stands {stands:?}",
                path.display()
            );
        }
        let runs: Vec<(RunDiagnosis, String)> = done
            .iter()
            .map(|(d, sha, _)| (d.clone(), sha.clone()))
            .collect();
        let b = Baseline::from_diagnoses(&runs, stands.first().map(|s| (*s).clone()), &params);
        std::fs::write(path, b.to_toml_string())
            .with_context(|| format!("writing {}", path.display()))?;
        if !args.json {
            writeln!(
                out,
                "baseline of {} runs ({} quantities) -> {}",
                b.runs.len(),
                b.quantities.len(),
                path.display()
            )?;
        }
    }
    let failing = match worst {
        Verdict::Alarm => true,
        Verdict::Warn | Verdict::Unknown => args.strict,
        Verdict::Ok | Verdict::Info => false,
    };
    Ok(if bad_input {
        ExitCode::from(2)
    } else if failing {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
