//! `hydrobench diagnose`: the stand's condition from recordings — seals, leakage, the
//! accumulator's precharge and the damper — each verdict with its evidence, the rule and
//! what to do (`hydrobench_analyse::diagnose`). Exit 0 when every verdict is OK, 1 on an
//! ALARM (or a WARN / UNKNOWN with `--strict`), 2 on bad input. `--save-baseline` stores
//! the accepted condition for `hydrobench check --baseline`.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use hydrobench_analyse::diagnose::baseline::{Baseline, file_digest};
use hydrobench_analyse::diagnose::{RunDiagnosis, Verdict, diagnose_path};
use hydrobench_analyse::timings::Timings;
use hydrobench_model::bench::key;
use serde_json::json;

use super::args::ModelInputs;
use super::fit::input_files;
use super::print;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub input: ModelInputs,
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
    /// Print on stderr where the time went, stage by stage (load, cycles, fits).
    #[arg(long)]
    pub timings: bool,
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let params = args.input.params.load()?;
    let baseline = match &args.baseline {
        Some(p) => Some(Baseline::load(p)?),
        None => None,
    };
    let files = input_files(&args.input.recordings.inputs)?;
    let started = std::time::Instant::now();
    // One file per task on all cores; printed in the order given.
    let results = hydrobench_analyse::batch::for_each_file(
        &files,
        &hydrobench_analyse::batch::no_progress,
        |path| {
            let mut timings = Timings::default();
            let d = diagnose_path(path, &params, baseline.as_ref(), &mut timings);
            (d, timings)
        },
    );
    let mut timings = Timings::default();
    let mut bad_input = false;
    let mut done: Vec<(RunDiagnosis, String, Option<String>)> = Vec::new();
    for (path, (result, took)) in files.iter().zip(results) {
        timings.merge(&took);
        match result {
            Ok((run, d)) => {
                if !args.json {
                    print::diagnosis(out, &d)?;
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
                eprintln!("error: {:#}", anyhow::Error::new(e));
            }
        }
    }
    if args.timings {
        print::timings(&timings);
        eprintln!(
            "timings: {} files in {:.3} s of wall time (a stage adds up its files', which run on all cores)",
            files.len(),
            started.elapsed().as_secs_f64()
        );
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
