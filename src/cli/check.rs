//! `hydrobench check`: the model against recordings, as a CI gate. Each recorded cycle is
//! simulated from its own initial state and valve command and compared with the
//! measurement, by the path the report uses too (`hydrobench_analyse::replay`): Table 2,
//! NRMSE, peak-pressure and peak-time errors per cycle and overall. Exit 0 when every threshold
//! holds, 1 when one fails (each named) or the model fails on a cycle (it diverged or left
//! its physical state space: a model that does not fit the data is what a gate reports),
//! 2 on bad input (a bad file is reported and the others are still checked).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::compare::Thresholds;
use hydrobench_analyse::diagnose::baseline::Baseline;
use hydrobench_analyse::diagnose::diagnose_with;
use hydrobench_analyse::replay::{RunComparison, compare_run};
use hydrobench_model::bench::Accumulator;
use serde_json::json;

use super::args::ModelInputs;
use super::fit::{accumulator_arg, input_files, load_cycles};
use super::print;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub input: ModelInputs,
    /// Smallest R^2 (model vs measured piston-side pressure) of every cycle and overall.
    #[arg(long, default_value_t = 0.9)]
    pub min_r2: f64,
    /// Largest |peak-pressure error| of every cycle [%].
    #[arg(long, default_value_t = 10.0)]
    pub max_peak_error_pct: f64,
    /// Largest NRMSE (RMSE / measured range) of every cycle and overall.
    #[arg(long, default_value_t = 0.1)]
    pub max_nrmse: f64,
    /// Accumulator connected (on) or not (off); default: the recording's `accumulator`
    /// metadata, else its accumulator pressure.
    #[arg(long, value_parser = accumulator_arg())]
    pub accumulator: Option<Accumulator>,
    /// Also fail when a diagnosed quantity (`hydrobench diagnose`) moved from this baseline
    /// (`diagnose --save-baseline`) beyond its tolerance and `--k` standard errors.
    #[arg(long, value_name = "BASE.toml")]
    pub baseline: Option<PathBuf>,
    /// Standard errors of the difference a baseline quantity may move (with `--baseline`).
    #[arg(long, default_value_t = hydrobench_analyse::diagnose::baseline::DEFAULT_K)]
    pub k: f64,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// True when `e` is the model failing on valid input (it diverged, the solver could not go
/// on, it left the physical state space) rather than bad input.
fn model_failure(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<hydrobench_analyse::Error>()
            .is_some_and(hydrobench_analyse::Error::is_model_failure)
            || c.downcast_ref::<hydrobench_model::Error>()
                .is_some_and(hydrobench_model::Error::is_model_failure)
    })
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let params = args.input.params.load()?;
    let limits = Thresholds {
        min_r2: args.min_r2,
        max_peak_error_pct: args.max_peak_error_pct,
        max_nrmse: args.max_nrmse,
    };
    let baseline = match &args.baseline {
        Some(p) => Some(Baseline::load(p)?),
        None => None,
    };
    let files = input_files(&args.input.recordings.inputs)?;
    let mut bad_input = false;
    let mut failed = 0usize;
    let mut results = Vec::new();
    for path in &files {
        let one = || -> anyhow::Result<(RunComparison, serde_json::Value, Vec<String>)> {
            let (run, cycles) = load_cycles(path, args.accumulator, None)?;
            let cmp = compare_run(&run.trace, &cycles, &params)
                .with_context(|| format!("{}: model vs experiment", path.display()))?;
            let drift = match &baseline {
                Some(b) => {
                    let d = diagnose_with(&run, &params, Some(b)).with_context(|| {
                        format!("{}: diagnosing against the baseline", path.display())
                    })?;
                    b.drift(&d, args.k)
                }
                None => Vec::new(),
            };
            Ok((cmp, serde_json::to_value(&cycles.decision)?, drift))
        };
        match one() {
            Ok((
                RunComparison {
                    comparison: cmp,
                    loads_kg: loads,
                    ..
                },
                decision,
                drift,
            )) => {
                let mut failures = cmp.failures(&limits);
                failures.extend(drift.into_iter().map(|d| format!("baseline: {d}")));
                failed += failures.len();
                if !args.json {
                    print::model_comparison(out, &path.display().to_string(), &cmp, &loads)?;
                    for f in &failures {
                        writeln!(out, "FAIL {}: {f}", path.display())?;
                    }
                }
                results.push(json!({
                    "path": path.display().to_string(),
                    "accumulator": decision,
                    "loads_kg": loads,
                    "comparison": cmp,
                    "failures": failures,
                }));
            }
            Err(e) if model_failure(&e) => {
                failed += 1;
                let why = format!("{e:#}");
                if !args.json {
                    writeln!(out, "FAIL {}: the model failed: {why}", path.display())?;
                }
                results.push(json!({
                    "path": path.display().to_string(),
                    "failures": [format!("the model failed: {why}")],
                    "model_failure": why,
                }));
            }
            Err(e) => {
                bad_input = true;
                eprintln!("error: {e:#}");
                results.push(json!({
                    "path": path.display().to_string(),
                    "error": format!("{e:#}"),
                }));
            }
        }
    }
    let passed = failed == 0 && !bad_input;
    if args.json {
        let v = json!({
            "thresholds": limits,
            "files": results,
            "failures": failed,
            "bad_input": bad_input,
            "passed": passed,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else if passed {
        writeln!(
            out,
            "check passed: {} recordings, every cycle within R^2 >= {}, NRMSE <= {}, |peak error| <= {} %",
            files.len(),
            limits.min_r2,
            limits.max_nrmse,
            limits.max_peak_error_pct
        )?;
    } else if failed > 0 {
        writeln!(out, "check failed: {failed} thresholds not met")?;
    }
    Ok(if bad_input {
        ExitCode::from(2)
    } else if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
