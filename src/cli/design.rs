//! `hydrobench design`: the accumulator / damper design that lowers the peak pressure (or
//! raises the energy share) on the recorded cycles, within the parameter file's bounds and
//! the named constraints, with a 95 % prediction interval (`hydrobench_analyse::design`).
//! Writes design.toml (a complete parameter file), design.json and pareto.png into `--out`.
//! Exit 0 with a feasible design, 1 when no design keeps the constraints (the closest one
//! is written and reported), 2 on bad input.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use hydrobench_analyse::design::constraint::{Constraint, with_defaults};
use hydrobench_analyse::design::figures::{CycleFigures, DesignCycle, measure, slice};
use hydrobench_analyse::design::pareto::{ParetoPoint, dominates, pareto};
use hydrobench_analyse::design::uncertainty::{Prediction, Spread, predict};
use hydrobench_analyse::design::{Design, Objective, Problem};
use hydrobench_model::fit::{FitOptions, fit};
use hydrobench_store::sink::output;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use super::args::ModelInputs;
use super::fit::{input_files, load_cycles};

/// The `source` prefix `hydrobench fit` gives the parameters it fitted.
const FITTED: &str = "fitted by hydrobench fit";

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The recordings (with the accumulator) and the fitted parameter file.
    #[command(flatten)]
    pub input: ModelInputs,
    /// The design's free parameters, comma-separated: V0, P0, d_ak, d_p (case does not
    /// matter); each moves within the parameter file's bounds.
    #[arg(long, required = true, value_delimiter = ',')]
    pub free: Vec<String>,
    /// What to optimise: the mean cycle peak (peak), the mean energy share (energy), or
    /// the front of both (pareto).
    #[arg(long, default_value = "peak", value_parser = ["peak", "energy", "pareto"])]
    pub objective: String,
    /// A constraint KEY<=VALUE or KEY>=VALUE (repeatable); keys: peak, peak_max,
    /// energy_share, p_accumulator, lift_time, relief_margin, precharge_ratio (MPa or
    /// ratios). Replaces the default on the same key and direction.
    #[arg(long = "constraint")]
    pub constraints: Vec<String>,
    /// Catalogue sizes of V0 in L, comma-separated (default: continuous within its bounds).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Option<Vec<f64>>,
    /// Samples of the fit's uncertainty for the 95 % prediction interval.
    #[arg(long, default_value_t = 200)]
    pub samples: usize,
    /// Seed of the samples (the same seed, the same interval).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Folder for design.toml, design.json and pareto.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite design.toml, design.json and pareto.png in `--out`.
    #[arg(long)]
    pub force: bool,
    /// Print design.json on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// The outputs' names in `--out`.
pub const OUTPUTS: [&str; 3] = ["design.toml", "design.json", "pareto.png"];

fn bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template(&format!("{{spinner}} design: {{pos}} {what} [{{elapsed}}]"))
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let params = args.input.params.load()?;
    let objective: Objective = args.objective.parse()?;
    let given = args
        .constraints
        .iter()
        .map(|c| Constraint::parse(c))
        .collect::<Result<Vec<_>, _>>()?;
    let constraints = with_defaults(given);
    let sizes_m3: Option<Vec<f64>> = match &args.sizes {
        Some(s) if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) => {
            bail!("--sizes {s:?}: sizes are volumes in L, positive numbers")
        }
        Some(s) => Some(s.iter().map(|l| l / 1e3).collect()),
        None => None,
    };
    if args.samples == 0 {
        bail!("--samples 0: the interval needs at least one sample (default 200)");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for name in OUTPUTS {
        let path = args.out.join(name);
        if output::refuse_existing(&path, args.force).is_err() {
            bail!(
                "{} exists: refusing to overwrite it (--force overwrites it)",
                path.display()
            );
        }
    }
    let fitted: Vec<String> = params
        .entries()
        .iter()
        .filter(|(_, e)| e.source.starts_with(FITTED))
        .map(|(k, _)| k.clone())
        .collect();
    let params_name = args
        .input
        .params
        .params
        .as_ref()
        .map_or("the built-in parameters".to_owned(), |p| {
            p.display().to_string()
        });
    if fitted.is_empty() {
        eprintln!(
            "warning: {params_name}: never fitted (no parameter's source says \
             \"{FITTED}\"): the design trusts the file's values, and the interval holds \
             only the model's scatter on the recordings; run `hydrobench fit` first"
        );
    }
    // The recordings, cut into the cycles the fit replays.
    let files = input_files(&args.input.recordings.inputs)?;
    let mut cycles = Vec::new();
    let mut measured_raw = Vec::new();
    let mut follows = Vec::new();
    for path in &files {
        let (run, rec) = load_cycles(path, None, None)?;
        if !rec.decision.accumulator.is_connected() {
            bail!(
                "{}: recorded without the accumulator; an accumulator design needs \
                 recordings with it connected",
                path.display()
            );
        }
        for (k, s) in rec.spans.iter().enumerate() {
            follows.push(k > 0);
            measured_raw.push((
                format!("{} cycle {}", path.display(), s.cycle),
                slice(&run.trace, s.t_start_s, s.t_end_s),
            ));
        }
        cycles.extend(rec.cycles);
    }
    // Loads, start states and valve delay of each cycle, and the fitted constants'
    // covariance: the fit again from the file's values (it starts at its optimum).
    let spinner = bar("fit evaluations (loads, start states, covariance)");
    let keys: Vec<&str> = fitted.iter().map(String::as_str).collect();
    let options = FitOptions {
        max_iterations: 3,
        ..FitOptions::new(&keys)
    };
    let report = fit(&params, &cycles, &options, &mut |p| {
        spinner.set_position(p.evaluations as u64);
    })
    .context("fitting the cycles' loads and start states")?;
    spinner.finish_and_clear();
    let spread = (!fitted.is_empty()).then(|| Spread::from_fit(&report));
    let design_cycles: Vec<DesignCycle> = cycles
        .iter()
        .zip(&report.initial_states)
        .zip(&follows)
        .map(|((c, i), f)| DesignCycle::new(c, *i, report.valve_delay.estimate, *f))
        .collect();
    let measured: Vec<CycleFigures> = measured_raw
        .iter()
        .map(|(label, t)| measure(t, &params, None).with_context(|| label.clone()))
        .collect::<anyhow::Result<_>>()?;
    let free: Vec<&str> = args.free.iter().map(|s| s.trim()).collect();
    let progress = bar("designs replayed on every cycle");
    let tick = || progress.inc(1);
    let problem = Problem::new(
        &params,
        &free,
        sizes_m3.as_deref(),
        design_cycles,
        constraints,
        objective,
        &|| {},
    )?;
    let (chosen, front) = match objective {
        Objective::Pareto => {
            let front = pareto(&problem, &tick)?;
            let best = problem.optimise(&tick)?;
            (best, front)
        }
        _ => (problem.optimise(&tick)?, Vec::new()),
    };
    progress.finish_and_clear();
    let sampling = ProgressBar::new(args.samples as u64);
    sampling.set_style(
        ProgressStyle::with_template("{bar:40} design: {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let prediction = predict(
        &problem,
        &chosen,
        spread.as_ref(),
        &measured,
        args.samples,
        args.seed,
        &|| sampling.inc(1),
    )?;
    sampling.finish_and_clear();
    let feasible = chosen.violation <= hydrobench_analyse::design::constraint::TOLERANCE;
    // design.toml: the file with the chosen values.
    let mut design_params = problem.params_at(&chosen.values)?;
    for (k, v) in problem.free.iter().zip(&chosen.values) {
        design_params.annotate(
            &k.key,
            format!(
                "chosen by hydrobench design ({:?} objective) on {} cycles; was {}",
                objective,
                problem.cycles.len(),
                params.get(&k.key).unwrap_or(*v)
            ),
        )?;
    }
    let header = format!(
        "Designed by hydrobench design ({}) from {params_name} on {} cycles of {}\nfree: {}; \
         objective {}; {}",
        env!("CARGO_PKG_VERSION"),
        problem.cycles.len(),
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        problem
            .free
            .iter()
            .map(|k| k.key.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        args.objective,
        if feasible {
            "every constraint kept"
        } else {
            "INFEASIBLE: the closest design"
        }
    );
    let doc = document(
        &problem,
        &chosen,
        &prediction,
        &front,
        feasible,
        &args,
        &params_name,
    );
    write_output(
        &args.out.join("design.toml"),
        args.force,
        design_params.to_toml_string(&header).as_bytes(),
    )?;
    write_output(
        &args.out.join("design.json"),
        args.force,
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    let png = hydrobench_reports::design::pareto_png(&pareto_figure(&problem, &chosen, &front))?;
    write_output(&args.out.join("pareto.png"), args.force, &png)?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
    } else {
        print_summary(
            out,
            &problem,
            &chosen,
            &prediction,
            &front,
            feasible,
            &args.out,
        )?;
    }
    if !feasible {
        let broken: Vec<String> = problem
            .status(&chosen)
            .into_iter()
            .filter(|s| !s.satisfied)
            .map(|s| format!("{} (value {:.4})", s.name, s.value))
            .collect();
        eprintln!(
            "error: no design keeps every constraint; the closest breaks {}; it is written to {}",
            broken.join(", "),
            args.out.display()
        );
    }
    Ok(if feasible {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn write_output(path: &Path, force: bool, bytes: &[u8]) -> anyhow::Result<()> {
    let mut f = output::create(path, force)
        .with_context(|| format!("{} (--force overwrites it)", path.display()))?;
    f.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))
}

fn pareto_figure(
    problem: &Problem,
    chosen: &Design,
    front: &[ParetoPoint],
) -> hydrobench_reports::design::ParetoFigure {
    hydrobench_reports::design::ParetoFigure {
        lang: hydrobench_reports::Lang::En,
        evaluated: problem
            .archive()
            .iter()
            .filter(|d| d.violation <= hydrobench_analyse::design::constraint::TOLERANCE)
            .map(|d| (d.figures.peak_mpa, d.figures.energy_share))
            .collect(),
        front: front.iter().map(|p| (p.peak_mpa, p.energy_share)).collect(),
        baseline: (
            problem.baseline.figures.peak_mpa,
            problem.baseline.figures.energy_share,
        ),
        chosen: (chosen.figures.peak_mpa, chosen.figures.energy_share),
    }
}

/// design.json.
fn document(
    problem: &Problem,
    chosen: &Design,
    prediction: &Prediction,
    front: &[ParetoPoint],
    feasible: bool,
    args: &Args,
    params_name: &str,
) -> serde_json::Value {
    let values = |d: &[f64]| -> serde_json::Map<String, serde_json::Value> {
        problem
            .free
            .iter()
            .zip(d)
            .map(|(k, v)| (k.key.clone(), json!(v)))
            .collect()
    };
    let base = (
        problem.baseline.figures.peak_mpa,
        problem.baseline.figures.energy_share,
    );
    json!({
        "params": params_name,
        "objective": problem.objective,
        "feasible": feasible,
        "free": problem.free,
        "chosen": values(&chosen.values),
        "figures": chosen.figures,
        "prediction": prediction,
        "constraints": problem.status(chosen),
        "baseline": {
            "values": values(&problem.baseline.values),
            "figures": problem.baseline.figures,
            "constraints": problem.status(&problem.baseline),
            "dominated_by_front": front.iter().any(|p| dominates((p.peak_mpa, p.energy_share), base)),
        },
        "pareto": front.iter().map(|p| json!({
            "values": values(&p.values),
            "peak_mpa": p.peak_mpa,
            "energy_share": p.energy_share,
        })).collect::<Vec<_>>(),
        "designs_evaluated": problem.archive().len(),
        "cycles": problem.cycles.iter().map(|c| c.label.clone()).collect::<Vec<_>>(),
        "samples": args.samples,
        "seed": args.seed,
    })
}

fn print_summary(
    out: &mut impl Write,
    problem: &Problem,
    chosen: &Design,
    p: &Prediction,
    front: &[ParetoPoint],
    feasible: bool,
    dir: &Path,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<8} {:>14} {:>14} {:>14} {:>14}",
        "param", "baseline", "chosen", "min", "max"
    )?;
    for (i, k) in problem.free.iter().enumerate() {
        writeln!(
            out,
            "{:<8} {:>14.5e} {:>14.5e} {:>14.5e} {:>14.5e}",
            k.key, problem.baseline.values[i], chosen.values[i], k.min, k.max
        )?;
    }
    let (b, c) = (&problem.baseline.figures, &chosen.figures);
    writeln!(
        out,
        "mean peak: baseline {:.3} MPa, chosen {:.3} MPa, 95 % prediction interval \
         [{:.3}, {:.3}] (model error on the recordings: RMS {:.3} MPa, bias {:+.3})",
        b.peak_mpa,
        c.peak_mpa,
        p.peak_mpa.lower_95,
        p.peak_mpa.upper_95,
        p.peak_scatter.rms,
        p.peak_scatter.bias
    )?;
    writeln!(
        out,
        "energy share: baseline {:.3}, chosen {:.3}, 95 % prediction interval [{:.3}, {:.3}] \
         (model error: RMS {:.3}, bias {:+.3})",
        b.energy_share,
        c.energy_share,
        p.energy_share.lower_95,
        p.energy_share.upper_95,
        p.energy_share_scatter.rms,
        p.energy_share_scatter.bias
    )?;
    writeln!(out, "constraints:")?;
    for s in problem.status(chosen) {
        writeln!(
            out,
            "  {:<24} value {:>9.4}  {}{}",
            s.name,
            s.value,
            if s.satisfied { "kept" } else { "BROKEN" },
            if s.active { ", active" } else { "" }
        )?;
    }
    if !front.is_empty() {
        writeln!(out, "Pareto front: {} designs", front.len())?;
    }
    writeln!(
        out,
        "{} designs evaluated on {} cycles; {} samples ({} failed); {}",
        problem.archive().len(),
        problem.cycles.len(),
        p.samples,
        p.failed,
        if feasible {
            "every constraint kept"
        } else {
            "no design keeps every constraint: the closest one is written"
        }
    )?;
    writeln!(out, "design -> {}", dir.display())
}
