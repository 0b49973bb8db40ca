//! `hydrobench report`: recordings -> analysis -> model comparison -> figures, `index.html`
//! and `summary.json`. `hydrobench demo` ends with the same [`build`].
//!
//! This module is the glue between the analyse crate (which knows polars and statistics)
//! and the reports crate (which only draws plain data): it maps one into the other.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::analysis::{self, Analysis, RunResult};
use hydrobench_analyse::cycles::Phase;
use hydrobench_analyse::diagnose;
use hydrobench_analyse::load::{self, LoadedRun};
use hydrobench_analyse::replay::{self, RunComparison};
use hydrobench_analyse::residuals;
use hydrobench_analyse::stats::Descriptive;
use hydrobench_model::bench::{Accumulator, key};
use hydrobench_model::figures as model_figures;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::sweep::{self, SweepGrid};
use hydrobench_model::trace::P_PISTON_MPA;
use hydrobench_reports::number::fixed;
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{
    ConditionRow, CycleEnergy, CycleRow, DescriptiveStats, Figure, Flag, FlagStatus, InputFile,
    Lang, PhaseKind, Report, ResidualPhase, ResidualRow, RunMeta, RunPlot, SealWear, Software,
    SweepPoint, Table1, Table2, Xy, figures, labels,
};

use super::args::Recordings;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub recordings: Recordings,
    /// Output folder for index.html, summary.json and the PNG figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Model parameter file (default: the built-in data/params/lv184a10.toml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Language of the report.
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
    /// Pressure unit of the report's tables and figures: bar, MPa or psi (summary.json stays
    /// in MPa, as its `_mpa` names say; the trend report of a catalog stays in MPa).
    #[arg(long, default_value = "MPa", ignore_case = true, value_parser = super::units_parser())]
    pub units: PressureUnit,
    /// With a catalog folder (LAKE/, see `hydrobench catalog`): the trends from this date on
    /// (YYYY-MM-DD, inclusive).
    #[arg(long, value_name = "DATE")]
    pub since: Option<String>,
    /// With a catalog folder: only this stand's runs (its name as recorded).
    #[arg(long, value_name = "NAME")]
    pub stand: Option<String>,
}

/// What [`build`] needs besides the inputs.
pub struct ReportOptions {
    /// Language of the report and of the printed tables.
    pub lang: Lang,
    /// Model parameter file (None: built-in).
    pub params: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// The unit the tables and figures show pressures in.
    pub units: PressureUnit,
}

/// What [`build`] made.
pub struct Built {
    /// The report's index.html.
    pub index: PathBuf,
    /// The key figures as printed text, UTF-8 (Table 1 per series, ratio, share, Table 2).
    pub text: Vec<u8>,
    /// Files that could not be used (path, reason naming the path); the report covers the
    /// others.
    pub failed: Vec<(String, String)>,
}

/// Runs the command: exit 0 when every input was used, 1 when some were not (each named on
/// stderr; the report covers the others), as `analyse` and `catalog` do.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let inputs = &args.recordings.inputs;
    if let [lake] = inputs.as_slice()
        && lake.join(hydrobench_analyse::catalog::MANIFEST).is_file()
    {
        return super::trends::run(
            &super::trends::TrendOptions {
                lake,
                since: args.since.as_deref(),
                stand: args.stand.as_deref(),
                out: &args.out,
                lang: args.lang,
            },
            out,
        );
    }
    anyhow::ensure!(
        args.since.is_none() && args.stand.is_none(),
        "--since and --stand need one catalog folder (LAKE/ with {}, see `hydrobench catalog`)",
        hydrobench_analyse::catalog::MANIFEST
    );
    let opts = ReportOptions {
        lang: args.lang,
        params: args.params,
        out: args.out,
        units: args.units,
    };
    let built = build(&args.recordings.inputs, &opts)?;
    out.write_all(&built.text)?;
    writeln!(out, "report: {}", built.index.display())?;
    for (_, why) in &built.failed {
        eprintln!("error: {why}");
    }
    Ok(if built.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Loads, analyses and compares the recordings and writes the report into `opts.out`.
pub fn build(inputs: &[PathBuf], opts: &ReportOptions) -> anyhow::Result<Built> {
    let lang = opts.lang;
    let params = super::args::ParamsFile {
        params: opts.params.clone(),
    }
    .load()?;
    let files = load::expand_paths(inputs).context("listing the inputs")?;
    let mut loaded = Vec::new();
    let mut failed = Vec::new();
    // One file per task on all cores; the figures need every trace, so all stay loaded.
    let bar = super::progress::bar("recordings");
    let results = hydrobench_analyse::batch::for_each_file(
        &files,
        &|p| super::progress::show(&bar, p),
        |f| load::load_recording(f, &load::LoadOptions::default()),
    );
    bar.finish_and_clear();
    for (f, result) in files.iter().zip(results) {
        match result {
            Ok(run) => {
                if let Some(damage) = &run.damage {
                    eprintln!("warning: {}: {damage}", f.display());
                }
                loaded.push(run);
            }
            Err(e) => failed.push((f.display().to_string(), format!("{e:#}"))),
        }
    }
    anyhow::ensure!(
        !loaded.is_empty(),
        "no recording could be read: {}",
        failed
            .iter()
            .map(|(_, e)| e.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    );
    let aopts = analysis::Options {
        params: params.clone(),
        ..analysis::Options::new(vec![key::ACCUMULATOR.into()]).context("analysis options")?
    };
    let analysis = analysis::analyse_loaded(&loaded, &aopts).context("analysing")?;
    // A run the model cannot replay (it leaves the cylinder's stroke, say) loses its model vs
    // experiment, not the report: its Table 1 row, energies and figures need no model. A run
    // whose metadata cannot be read (bad input) still stops the report.
    let mut missing = Vec::new();
    let comparisons: Vec<Option<RunComparison>> = analysis
        .runs
        .iter()
        .zip(&loaded)
        .map(|(result, run)| {
            let context = || format!("model vs experiment for {}", run.path.display());
            // The same decision and cycles as `hydrobench check` (no flag here).
            let cycles =
                replay::replay_cycles(run, &result.segments, None, None).with_context(context)?;
            if let Some(w) = &cycles.decision.warning {
                eprintln!("warning: {}: {w}", run.path.display());
            }
            Ok(match replay::compare_run(&run.trace, &cycles, &params) {
                Ok(c) => Some(c),
                Err(e) => {
                    let reason = format!("{:#}", anyhow::Error::new(e));
                    eprintln!(
                        "warning: {}: model vs experiment left out: {reason}",
                        run.path.display()
                    );
                    missing.push((run.path.clone(), reason));
                    None
                }
            })
        })
        .collect::<anyhow::Result<_>>()?;

    let mut report = Report {
        lang,
        software: Some(Software::new("hydrobench", env!("CARGO_PKG_VERSION"))),
        generated: now_utc(),
        seal_wear_limit: Some(aopts.cycles.seal_wear_decrement),
        condition: condition_rows(&analysis, &loaded, &params),
        units: opts.units,
        ..Report::default()
    };
    for f in &files {
        report
            .inputs
            .push(InputFile::hash(f).with_context(|| format!("hashing {}", f.display()))?);
    }
    if let Some(p) = &opts.params {
        report
            .inputs
            .push(InputFile::hash(p).with_context(|| format!("hashing {}", p.display()))?);
    }
    fill_runs(
        &mut report,
        &analysis,
        &loaded,
        aopts.cycles.seal_wear_decrement,
        lang,
    )?;
    fill_series(
        &mut report,
        &analysis,
        params.get("p_relief").map(|p| p / 1e6),
        lang,
    )?;
    for (path, reason) in &missing {
        let tx = &labels(lang).flags;
        report.flags.push(Flag {
            status: FlagStatus::Warning,
            quantity: format!(
                "{}: {}",
                tx.comparison,
                path.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
            value: labels(lang).report.not_available.to_owned(),
            limit: String::new(),
            message: format!("{}: {reason}", tx.comparison_missing),
        });
    }
    let compared: Vec<(&LoadedRun, &RunComparison)> = loaded
        .iter()
        .zip(&comparisons)
        .filter_map(|(run, c)| c.as_ref().map(|c| (run, c)))
        .collect();
    fill_comparison(&mut report, &compared, lang)?;
    if let Some(reason) = fill_model_figures(&mut report, &params, lang)? {
        eprintln!("warning: the model's figures (Fig. 4, 5) left out: {reason}");
        let tx = &labels(lang).flags;
        report.flags.push(Flag {
            status: FlagStatus::Warning,
            quantity: tx.model_figures.to_owned(),
            value: labels(lang).report.not_available.to_owned(),
            limit: String::new(),
            message: format!("{}: {reason}", tx.model_figures_missing),
        });
    }

    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    for (i, fig) in report.figures.iter().enumerate() {
        let path = opts.out.join(format!("figure-{}.png", i + 1));
        std::fs::write(&path, &fig.png).with_context(|| format!("writing {}", path.display()))?;
    }
    let index = hydrobench_reports::write_report(&opts.out, &report)?;
    let summary = hydrobench_reports::summary_json(&report)?;
    hydrobench_reports::write_summary(&opts.out, &summary)?;
    failed.extend(analysis.failed.iter().cloned());
    let mut text = Vec::new();
    key_figures(&mut text, &analysis, &report, lang)?;
    Ok(Built {
        index,
        text,
        failed,
    })
}

/// Run metadata, per-cycle peaks, energies, flags and one pressure figure per run.
/// `seal_wear_limit` is the decrement limit the analysis flagged the cycles with.
fn fill_runs(
    report: &mut Report,
    analysis: &Analysis,
    loaded: &[LoadedRun],
    seal_wear_limit: f64,
    lang: Lang,
) -> anyhow::Result<()> {
    let l = labels(lang);
    for (run, data) in analysis.runs.iter().zip(loaded) {
        let series = series_label(run);
        report.runs.push(RunMeta {
            name: file_name(&run.name),
            series: series.clone(),
            cycles: run.cycles.len(),
            metadata: run
                .metadata
                .iter()
                .map(|(k, v)| (k.clone(), metadata_for_people(k, v, lang)))
                .collect(),
        });
        for c in &run.cycles {
            report.cycles.push(CycleRow {
                series: series.clone(),
                run: file_name(&run.name),
                cycle: c.cycle as u32,
                peak_mpa: c.peak_piston_mpa,
            });
            if series == "with" {
                report.energy.push(CycleEnergy {
                    cycle: c.cycle as u32,
                    lift_j: c.cylinder_energy_kj * 1e3,
                    stored_j: c.accumulator_stored_kj.unwrap_or(f64::NAN) * 1e3,
                    returned_j: c.accumulator_returned_kj.unwrap_or(f64::NAN) * 1e3,
                    delivered_j: c.accumulator_delivered_kj.unwrap_or(f64::NAN) * 1e3,
                });
            }
            if let (true, Some(d)) = (c.seal_wear, c.log_decrement) {
                let seal = SealWear {
                    log_decrement: d,
                    worn: c.seal_wear,
                    limit: seal_wear_limit,
                };
                let mut flag = Flag::seal_wear(seal, lang);
                flag.quantity = format!(
                    "{}: {}, {} {}",
                    flag.quantity,
                    file_name(&run.name),
                    l.flags.cycle,
                    c.cycle
                );
                report.flags.push(flag);
            }
        }
        // The analysis' own segments (its options), not a second segmentation.
        let phases: Vec<hydrobench_reports::Phase> = run
            .segments
            .iter()
            .map(|s| hydrobench_reports::Phase {
                t_start_s: s.t_start_s,
                t_end_s: s.t_end_s,
                kind: match s.phase {
                    Phase::Lift => PhaseKind::Lift,
                    Phase::Lower => PhaseKind::Lower,
                    Phase::Hold => PhaseKind::Hold,
                },
            })
            .collect();
        let peaks: Vec<hydrobench_reports::Peak> = run
            .cycles
            .iter()
            .map(|c| hydrobench_reports::Peak {
                t_s: c.t_peak_s,
                p_mpa: c.peak_piston_mpa,
            })
            .collect();
        let name = file_name(&run.name);
        let plot = RunPlot::from_trace(&name, &data.trace, &phases, &peaks)?;
        report.figures.push(Figure {
            caption: format!("{} {name}", l.captions.run),
            png: figures::run_pressures_in(&plot, lang, report.units)?,
        });
    }
    Ok(())
}

/// Table 1 per series, the ratio, the share, the peak box plots and the energy figure.
fn fill_series(
    report: &mut Report,
    analysis: &Analysis,
    relief_mpa: Option<f64>,
    lang: Lang,
) -> anyhow::Result<()> {
    let find = |a: Accumulator| {
        analysis
            .series
            .iter()
            .find(|s| s.name.accumulator() == Some(a))
    };
    if let (Some(off), Some(on)) = (find(Accumulator::Off), find(Accumulator::On)) {
        if let (Some(a), Some(b)) = (&off.table1, &on.table1) {
            report.table1 = Some(Table1 {
                without: stats_row(a),
                with: stats_row(b),
            });
        }
        report.accumulator_energy_share = on.mean_accumulator_share;
    }
    if let Some(c) = &analysis.comparison {
        report.peak_ratio = Some(c.peaks.ratio_of_means);
    }
    let max_peak = report
        .cycles
        .iter()
        .map(|c| c.peak_mpa)
        .fold(f64::NAN, f64::max);
    if let (true, Some(relief)) = (max_peak.is_finite(), relief_mpa) {
        report
            .flags
            .push(Flag::relief_valve_in(max_peak, relief, lang, report.units));
    }
    let peaks = |s: &str| -> Vec<f64> {
        report
            .cycles
            .iter()
            .filter(|c| c.series == s)
            .map(|c| c.peak_mpa)
            .collect()
    };
    let (without, with) = (peaks("without"), peaks("with"));
    if !without.is_empty() && !with.is_empty() {
        let png = figures::peak_boxplots_in(&without, &with, lang, report.units)?;
        report.figures.push(Figure {
            caption: labels(lang).captions.peaks.into(),
            png,
        });
    }
    if !report.energy.is_empty() {
        let png = figures::energy_per_cycle(&report.energy, lang)?;
        report.figures.push(Figure {
            caption: labels(lang).captions.energy.into(),
            png,
        });
    }
    Ok(())
}

/// Model vs experiment: Table 2 over all runs, an overlay and a scatter.
fn fill_comparison(
    report: &mut Report,
    compared: &[(&LoadedRun, &RunComparison)],
    lang: Lang,
) -> anyhow::Result<()> {
    let (mut measured, mut simulated) = (Vec::new(), Vec::new());
    for (_, c) in compared {
        measured.extend_from_slice(&c.measured_mpa);
        simulated.extend_from_slice(&c.simulated_mpa);
    }
    if measured.len() < 3 {
        return Ok(());
    }
    let r = hydrobench_analyse::stats::regression(&measured, &simulated)
        .context("Table 2 of model vs experiment")?;
    let (pearson, _) = hydrobench_analyse::stats::pearson(&measured, &simulated)?;
    let (spearman, _) = hydrobench_analyse::stats::spearman(&measured, &simulated)?;
    report.table2 = Some(Table2 {
        multiple_r: r.multiple_r,
        r_squared: r.r_squared,
        spearman,
        pearson,
        observations: r.observations,
        f: r.f,
        significance_f: r.significance_f,
        slope: r.slope,
        intercept: r.intercept,
    });
    let mut sums = residuals::Residuals::default();
    for (run, c) in compared {
        sums.add(&residuals::by_phase(
            &run.trace,
            &c.t_s,
            &c.measured_mpa,
            &c.simulated_mpa,
        ));
    }
    report.residuals = residuals::Phase::ALL
        .iter()
        .zip([
            ResidualPhase::Lift,
            ResidualPhase::Ringing,
            ResidualPhase::Lowering,
            ResidualPhase::Hold,
        ])
        .filter(|(p, _)| sums.get(**p).n > 0)
        .map(|(&p, phase)| {
            let s = sums.get(p);
            ResidualRow {
                phase,
                samples: s.n,
                rms_mpa: s.rms(),
                mean_mpa: s.mean(),
                share: sums.share(p),
            }
        })
        .collect();
    if let Some((run, c)) = compared.last() {
        let png = figures::model_vs_experiment_in(
            Xy::new(&c.t_s, &c.simulated_mpa),
            Xy::new(&c.t_s, &c.measured_mpa),
            lang,
            report.units,
        )?;
        report.figures.push(Figure {
            caption: format!(
                "{} {}",
                labels(lang).captions.overlay,
                run.path
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
            png,
        });
    }
    if let Some(t2) = &report.table2 {
        let png = figures::regression_scatter_in(&measured, &simulated, t2, lang, report.units)?;
        report.figures.push(Figure {
            caption: labels(lang).captions.scatter.into(),
            png,
        });
    }
    Ok(())
}

/// The condition of the stand per run: `hydrobench diagnose` against the parameter file's
/// nominal values. A run diagnose cannot judge (damaged, a role missing) is said on stderr
/// and left out of the section; the rest of the report does not need it.
fn condition_rows(analysis: &Analysis, loaded: &[LoadedRun], params: &Params) -> Vec<ConditionRow> {
    let mut rows = Vec::new();
    for (result, run) in analysis.runs.iter().zip(loaded) {
        let name = run.path.file_name().map_or_else(
            || run.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        match diagnose::diagnose_analysed(run, result, params, params) {
            Ok(d) => rows.extend(d.findings.iter().map(|f| ConditionRow {
                run: name.clone(),
                accumulator: d.accumulator,
                quantity: f.key.to_owned(),
                estimate: f.estimate,
                se: f.se,
                nominal: f.nominal,
                unit: f.unit.to_owned(),
                verdict: f.verdict.label().to_owned(),
                rule: f.rule.clone(),
                evidence: f.evidence.clone(),
                action: f.action.clone(),
            })),
            Err(e) => eprintln!(
                "warning: {}: condition of the stand left out: {:#}",
                run.path.display(),
                anyhow::Error::new(e)
            ),
        }
    }
    rows
}

/// The paper's model figures (Fig. 3, 4, 5) and the design sweep. Returns why Fig. 4 and 5
/// are left out when the model cannot simulate the paper's lift with `params` (a parameter
/// file far from the built-in one: the report keeps everything else).
fn fill_model_figures(
    report: &mut Report,
    params: &Params,
    lang: Lang,
) -> anyhow::Result<Option<String>> {
    let captions = &labels(lang).captions;
    let lift = Scenario::paper_lift().context("built-in paper-lift scenario")?;
    let fig3 = model_figures::figure3(params, 0.0, 1.4, 200);
    let (phi, sb): (Vec<f64>, Vec<f64>) = fig3.into_iter().unzip();
    report.figures.push(Figure {
        caption: captions.fig3.into(),
        png: figures::sin_beta_vs_phi(&phi, &sb, lang)?,
    });
    let lifts = scenario::run(params, &lift, true, SolverChoice::default()).and_then(|with| {
        scenario::run(params, &lift, false, SolverChoice::default()).map(|without| (with, without))
    });
    let (with, without) = match lifts {
        Ok(both) => both,
        Err(e) => return Ok(Some(format!("{:#}", anyhow::Error::new(e)))),
    };
    let fig4 = model_figures::figure4(&with.trace);
    let (t, phi): (Vec<f64>, Vec<f64>) = fig4.into_iter().unzip();
    report.figures.push(Figure {
        caption: captions.fig4.into(),
        png: figures::phi_vs_time(&t, &phi, lang)?,
    });
    report.figures.push(Figure {
        caption: captions.fig5.into(),
        png: figures::pressure_with_without_in(
            Xy::from_trace(&without.trace, P_PISTON_MPA)?,
            Xy::from_trace(&with.trace, P_PISTON_MPA)?,
            None,
            lang,
            report.units,
        )?,
    });
    let mut bench = Scenario::bench_series().context("built-in bench-series scenario")?;
    bench.cycles = bench.cycles.min(2);
    bench.loads_kg.truncate(bench.cycles);
    // A small grid around the built-in design (NOTES.md: 4-10 L, precharge 5-8 MPa).
    let grid = SweepGrid {
        v0_m3: vec![0.004, 0.006, 0.008, 0.010, 0.012],
        p0_pa: vec![5.0e6, 6.5e6, 8.0e6],
        d_ak_m: vec![params.get("d_ak").context("parameter d_ak")?],
    };
    let result = sweep::sweep(params, &bench, &grid, SolverChoice::default(), &|_, _| {});
    let points: Vec<SweepPoint> = result
        .points
        .iter()
        .filter(|p| p.error.is_none())
        .map(|p| SweepPoint {
            v0_l: p.v0_m3 * 1e3,
            p0_mpa: p.p0_pa / 1e6,
            peak_mpa: p.peak_pressure_mpa,
            recovered_j: p.returned_kj * 1e3,
        })
        .collect();
    if !points.is_empty() {
        report.figures.push(Figure {
            caption: captions.sweep.into(),
            png: figures::design_sweep(&points, lang)?,
        });
    }
    Ok(None)
}

fn stats_row(d: &Descriptive) -> DescriptiveStats {
    DescriptiveStats {
        mean: d.mean,
        standard_error: d.standard_error,
        median: d.median,
        mode: d.mode,
        standard_deviation: d.standard_deviation,
        sample_variance: d.sample_variance,
        kurtosis: d.kurtosis,
        skewness: d.skewness,
        range: d.range,
        minimum: d.minimum,
        maximum: d.maximum,
        sum: d.sum,
        count: d.count,
        confidence_level_95: d.confidence_level_95,
    }
}

/// "without" / "with" from the run's series (its accumulator metadata), else the series
/// name.
fn series_label(run: &RunResult) -> String {
    match run.series.accumulator() {
        Some(Accumulator::Off) => "without".into(),
        Some(Accumulator::On) => "with".into(),
        None => run.series.to_string(),
    }
}

fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or_else(|| path.to_owned(), |n| n.to_string_lossy().into_owned())
}

/// The figures the demo and the report print: Table 1 per series, the peak ratio, the
/// accumulator's share and the model's Table 2.
fn key_figures(
    out: &mut impl Write,
    analysis: &Analysis,
    report: &Report,
    lang: Lang,
) -> std::io::Result<()> {
    let l = &labels(lang).key_figures;
    let series: Vec<(String, Descriptive)> = analysis
        .series
        .iter()
        .filter_map(|s| s.table1.clone().map(|t| (s.name.to_string(), t)))
        .collect();
    super::print::table1(out, &series, lang, report.units)?;
    if let Some(r) = report.peak_ratio {
        writeln!(out, "{}: {}", l.peak_ratio, fixed(lang, r, 3))?;
    }
    if let Some(s) = report.accumulator_energy_share {
        writeln!(
            out,
            "{}: {} %",
            l.lift_energy_share,
            fixed(lang, s * 100.0, 1)
        )?;
    }
    if let Some(t) = &report.table2 {
        let f = |v: f64| fixed(lang, v, 4);
        writeln!(
            out,
            "{}: {} {}, {} {}, {} {}, {} {} ({} {})",
            l.model_vs_experiment,
            l.multiple_r,
            f(t.multiple_r),
            l.r_squared,
            f(t.r_squared),
            l.pearson,
            f(t.pearson),
            l.spearman,
            f(t.spearman),
            t.observations,
            l.points
        )?;
    }
    Ok(())
}

/// Current UTC time as `YYYY-MM-DD HH:MM:SS UTC` (no clock crate needed for one line).
/// A run-metadata value as people read it: the recording's Unix times in ns as UTC dates,
/// long decimals (a noise level computed in radians, say) to 4 significant digits; the
/// file keeps the exact text.
fn metadata_for_people(key: &str, value: &str, lang: Lang) -> String {
    if [key::RECORDING_STARTED_UNIX_NS, key::TRACE_ORIGIN_NS].contains(&key)
        && let Ok(ns) = value.parse::<i128>()
    {
        let (date, time) = hydrobench_analyse::catalog::utc(ns);
        return format!("{date} {time} UTC");
    }
    match value.parse::<f64>() {
        Ok(x) if x.is_finite() && value.contains('.') && value.len() > 8 => {
            hydrobench_reports::number::significant(lang, x, 4)
        }
        _ => value.to_owned(),
    }
}

fn now_utc() -> String {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    let (date, time) = hydrobench_analyse::catalog::utc(ns);
    format!("{date} {time} UTC")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_is_shown_as_dates_and_at_a_readable_precision() {
        // 1 797 498 000 s = 2026-12-17 09:00:00 UTC (date -u -d @1797498000).
        let ns = "1797498000000000000";
        for k in [key::RECORDING_STARTED_UNIX_NS, key::TRACE_ORIGIN_NS] {
            assert_eq!(
                metadata_for_people(k, ns, Lang::En),
                "2026-12-17 09:00:00 UTC"
            );
        }
        // 0.05 degree in radians.
        assert_eq!(
            metadata_for_people("noise.phi", "0.0008726646259971648", Lang::En),
            "0.0008727"
        );
        assert_eq!(
            metadata_for_people("noise.phi", "0.0008726646259971648", Lang::Ru),
            "0,0008727"
        );
        for plain in ["LV-184A-10", "250", "0.02", "on"] {
            assert_eq!(metadata_for_people("x", plain, Lang::En), plain);
        }
    }
}
