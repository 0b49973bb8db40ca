//! `hydrobench demo`: the main job from end to end on the built-in virtual stand.
//!
//! 1. The stand twin (acquire's `twin`: the paper's model plus seal friction, valve
//!    dynamics, entrained air, oil temperature, transducer lag and pump ripple) runs the
//!    bench series (11 cycles of lower-with-load then lift) without and with the
//!    accumulator, in the condition `--condition` asks for (healthy by default).
//! 2. The virtual stand turns each simulated run into the CAN frames the stand would send
//!    (DBC-encoded, sensor noise, quantisation) and records them through the same
//!    decode -> MCAP path as a live recording (`runs/bench-off.mcap`, `runs/bench-on.mcap`).
//! 3. The paper's model is fitted to the first cycles of both recordings (`hydrobench fit
//!    --free c_visc,E_red --cycles 1-4`, written to `fitted-params.toml`).
//! 4. The recordings are analysed, compared with the fitted model and reported exactly as
//!    `hydrobench report runs/ --params fitted-params.toml` would do it: model vs experiment
//!    is the paper's model against a plant it does not contain.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use hydrobench_model::bench::{Accumulator, RunMeta};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_reports::Lang;
use hydrobench_stand::twin::TwinArgs;
use hydrobench_stand::virtual_stand::{self, VirtualStandOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::report;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder: recordings under `runs/`, the report as `index.html` + `summary.json`.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Language of the report and the printed tables.
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
    /// Seed of the virtual stand's sensor noise and the twin's operator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The plant, the twin's file and the stand's condition.
    #[command(flatten)]
    pub plant: TwinArgs,
}

/// The model parameters the demo fits before the report: the paper's model has one viscous
/// damping and one reduced bulk modulus where the twin has seal friction, a spool and
/// entrained air (docs/twin.md, "Model vs experiment").
const FIT_FREE: [&str; 2] = ["c_visc", "E_red"];
/// The cycles of each run the fit uses (the report compares all of them).
const FIT_CYCLES: &str = "1-4";

/// Runs the demo.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let runs_dir = args.out.join("runs");
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("creating output folder {}", runs_dir.display()))?;
    let params = Params::lv184a10().context("built-in parameters")?;
    let scenario = Scenario::bench_series().context("built-in bench-series scenario")?;

    let mut recordings = Vec::new();
    for accumulator in [false, true] {
        let label = Accumulator::from_connected(accumulator);
        let path = runs_dir.join(format!("bench-{label}.mcap"));
        eprintln!(
            "demo: simulating {} cycles on the {} ({}) with the accumulator {label}",
            scenario.cycles,
            args.plant.plant.as_str(),
            args.plant.condition
        );
        let seed = args.seed + u64::from(accumulator);
        let sim = args
            .plant
            .simulate(&params, &scenario, accumulator, seed)
            .with_context(|| format!("simulating the bench series, accumulator {label}"))?;
        let options = VirtualStandOptions {
            seed,
            ..VirtualStandOptions::default()
        };
        let mut meta = virtual_stand::run_metadata(&scenario, accumulator, &options);
        let about = RunMeta {
            operator: Some("hydrobench demo".into()),
            notes: Some(format!(
                "virtual stand, bench series, accumulator {label}; plant: {} ({}), design data: the built-in parameters",
                args.plant.plant.as_str(),
                args.plant.condition
            )),
            ..RunMeta::default()
        };
        meta.extend(about.to_map());
        meta.extend(sim.metadata.clone());
        record(&sim.trace, &options, meta, &path)?;
        recordings.push(path);
    }

    // The paper's model against the twin's recordings, as a user of the bench would do it:
    // fit the model's damping and line stiffness (what the paper's equations lump the twin's
    // friction, spool and air into) to a few cycles of each run, then report with the fit.
    let fitted = args.out.join("fitted-params.toml");
    writeln!(
        out,
        "demo: fitting the paper's model to cycles {FIT_CYCLES} of each run (free: {})",
        FIT_FREE.join(", ")
    )?;
    let fit_args = super::fit::Args {
        input: super::args::ModelInputs {
            recordings: super::args::Recordings {
                inputs: recordings.clone(),
            },
            params: super::args::ParamsFile { params: None },
        },
        free: FIT_FREE.iter().map(|s| (*s).to_owned()).collect(),
        cycles: Some(FIT_CYCLES.to_owned()),
        accumulator: None,
        out: fitted.clone(),
        json: false,
    };
    super::fit::run(fit_args, out).context("fitting the paper's model to the demo's runs")?;
    let shown = super::args::Shown {
        lang: args.lang,
        units: Default::default(),
    };
    let opts = report::options(args.out.clone(), Some(fitted), shown);
    let summary = report::build(&recordings, &opts, out, false)?;
    writeln!(
        out,
        "demo: report {} ({:.1} s)",
        summary.index.display(),
        started.elapsed().as_secs_f64()
    )?;
    Ok(ExitCode::SUCCESS)
}

/// Records one simulated run through the virtual stand, with a progress bar on a TTY.
fn record(
    trace: &hydrobench_model::trace::Trace,
    options: &VirtualStandOptions,
    meta: BTreeMap<String, String>,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {percent:>3}% {per_sec}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(format!("recording {}", path.display()));
    let mut progress = |sent: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(sent);
    };
    // The demo rewrites its own simulated runs (runs/bench-off.mcap, runs/bench-on.mcap)
    // each time; it writes no other recording.
    let how = virtual_stand::RecordOptions {
        tare: None,
        overwrite: true,
    };
    let counters =
        virtual_stand::record_run_with(trace, options, meta, path, &how, Some(&mut progress))
            .with_context(|| format!("recording {}", path.display()))?;
    bar.finish_and_clear();
    eprintln!(
        "demo: recorded {} ({} frames)",
        path.display(),
        counters.frames()
    );
    Ok(())
}
