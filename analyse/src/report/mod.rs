//! The report of recordings: loaded, analysed, compared with the model and diagnosed, then
//! mapped into the plain data of hydrobench-reports (which draws and writes them without
//! knowing polars): `index.html`, `summary.json` and the PNG figures in one folder.
//! `hydrobench report` and `hydrobench demo` call [`build`]; so can any other program (a
//! scheduled job, the recorder's report on stop) without running the CLI.
//!
//! The work goes in stages, each timed ([`Built::timings`]): **load** (the recordings on all
//! cores, their hashes), **cycles** (segments, per-cycle quantities, Table 1), **fits** (per
//! run, once: the model's replay of every cycle, shared by Table 2, the residuals and the
//! overlay figure, and the diagnosis' fit), **model** (the paper's lift and the design
//! sweep for Fig. 4, 5 and the sweep figure), **figures** (every PNG, on all cores) and
//! **HTML** (the files written). The catalog's trend report is [`trends`].
//!
//! ```no_run
//! use hydrobench_analyse::report::{ReportOptions, build};
//!
//! let opts = ReportOptions::new("report-out".into());
//! let built = build(&["runs/".into()], &opts, &hydrobench_analyse::batch::no_progress)?;
//! println!("{}", built.index.display());
//! # Ok::<(), hydrobench_analyse::Error>(())
//! ```

use std::path::{Path, PathBuf};

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{Flag, FlagStatus, InputFile, Lang, Report, Software, labels};
use rayon::prelude::*;

use crate::analysis::{self, Analysis};
use crate::batch::OnProgress;
use crate::diagnose::diagnose_replayed;
use crate::load::{self, LoadedRun};
use crate::replay::{self, RunComparison};
use crate::timings::Timings;
use crate::{Error, Result};

mod content;
pub mod design;
mod figures;
pub mod trends;

pub use content::metadata_for_people;

/// What [`build`] needs besides the inputs.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Language of the report.
    pub lang: Lang,
    /// Model parameter file (None: the built-in LV-184A-10).
    pub params: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// The unit the tables and figures show pressures in (`summary.json` stays in MPa).
    pub units: PressureUnit,
    /// The program named in the report (its traceability section).
    pub software: Software,
    /// A `hydrobench design` folder for the Design section (None: no section).
    pub design: Option<PathBuf>,
}

impl ReportOptions {
    /// English, MPa, the built-in parameters, written into `out` by hydrobench of this
    /// version.
    pub fn new(out: PathBuf) -> ReportOptions {
        ReportOptions {
            lang: Lang::default(),
            params: None,
            out,
            units: PressureUnit::default(),
            software: Software::new("hydrobench", env!("CARGO_PKG_VERSION")),
            design: None,
        }
    }
}

/// What [`build`] made.
#[derive(Debug)]
pub struct Built {
    /// The report's index.html.
    pub index: PathBuf,
    /// Everything the report shows (as written into `index.html` and `summary.json`).
    pub report: Report,
    /// The analysis it was made from (Table 1 per series, for the printed key figures).
    pub analysis: Analysis,
    /// Files that could not be used (path, reason naming the path); the report covers the
    /// others.
    pub failed: Vec<(String, String)>,
    /// What the report left out or doubted, one line each, in the order found (a damaged
    /// recording, the accumulator's metadata against its data, a run the model cannot
    /// replay or diagnose cannot judge, the model's figures).
    pub warnings: Vec<String>,
    /// The wall time of each stage.
    pub timings: Timings,
}

/// The parameters of the file `path`, or the built-in ones (LV-184A-10).
pub fn load_params(path: Option<&Path>) -> Result<Params> {
    match path {
        Some(p) => Params::load(p).map_err(step(format!("parameters {}", p.display()))),
        None => Params::lv184a10().map_err(step("built-in parameters")),
    }
}

/// `error` as the cause of the report's step `what` ([`Error::Report`]).
pub(crate) fn step<E>(what: impl Into<String>) -> impl FnOnce(E) -> Error
where
    E: std::error::Error + Send + Sync + 'static,
{
    move |e| Error::Report {
        step: what.into(),
        source: Box::new(e),
    }
}

/// One run's model work, done once: the comparison (Table 2, residuals, overlay) and the
/// condition rows, or why each is left out.
struct Fitted {
    comparison: std::result::Result<RunComparison, String>,
    condition: std::result::Result<Vec<hydrobench_reports::ConditionRow>, String>,
    decision_warning: Option<String>,
}

/// Loads, analyses, compares and diagnoses the recordings (files or folders of them) and
/// writes the report into `opts.out`. `progress` is called after each recording is loaded.
///
/// A recording that cannot be read is one of [`Built::failed`]; none readable is an error
/// ([`Error::NoRecording`]). A run the model cannot replay loses its model vs experiment
/// (a warning and a flag), not the report; a run whose metadata cannot be read stops it.
pub fn build(inputs: &[PathBuf], opts: &ReportOptions, progress: OnProgress<'_>) -> Result<Built> {
    let lang = opts.lang;
    let mut timings = Timings::default();
    let mut warnings = Vec::new();
    let (params, files, loaded, mut failed) = timings.time("load", || -> Result<_> {
        let params = load_params(opts.params.as_deref())?;
        let files = load::expand_paths(inputs).map_err(step("listing the inputs"))?;
        // One file per task on all cores; the figures need every trace, so all stay loaded.
        let results = crate::batch::for_each_file(&files, progress, |f| {
            load::load_recording(f, &load::LoadOptions::default())
        });
        let (mut loaded, mut failed) = (Vec::new(), Vec::new());
        for (f, result) in files.iter().zip(results) {
            match result {
                Ok(run) => loaded.push(run),
                Err(e) => failed.push((f.display().to_string(), e.to_string())),
            }
        }
        Ok((params, files, loaded, failed))
    })?;
    for run in &loaded {
        if let Some(damage) = &run.damage {
            warnings.push(format!("{}: {damage}", run.path.display()));
        }
    }
    if loaded.is_empty() {
        return Err(Error::NoRecording(
            failed.into_iter().map(|(_, e)| e).collect(),
        ));
    }
    let inputs_hashed = timings.time("load", || hash_inputs(&files, opts.params.as_deref()))?;

    let aopts = analysis::Options {
        params: params.clone(),
        ..analysis::Options::new(vec![key::ACCUMULATOR.into()]).map_err(step("analysis options"))?
    };
    let analysis = timings.time("cycles", || {
        analysis::analyse_loaded(&loaded, &aopts).map_err(step("analysing"))
    })?;

    // Each run's model work once, the runs on all cores.
    let fitted: Vec<Fitted> = timings.time("fits", || {
        analysis
            .runs
            .par_iter()
            .zip(&loaded)
            .map(|(result, run)| fit_run(run, result, &params))
            .collect::<Result<_>>()
    })?;

    let mut report = Report {
        lang,
        software: Some(opts.software.clone()),
        generated: content::now_utc(),
        seal_wear_limit: Some(aopts.cycles.seal_wear_decrement),
        units: opts.units,
        inputs: inputs_hashed,
        ..Report::default()
    };
    let mut missing = Vec::new();
    for (f, run) in fitted.iter().zip(&loaded) {
        if let Some(w) = &f.decision_warning {
            warnings.push(format!("{}: {w}", run.path.display()));
        }
        if let Err(reason) = &f.comparison {
            warnings.push(format!(
                "{}: model vs experiment left out: {reason}",
                run.path.display()
            ));
            missing.push((run.path.clone(), reason.clone()));
        }
    }
    for (f, run) in fitted.iter().zip(&loaded) {
        match &f.condition {
            Ok(rows) => report.condition.extend(rows.iter().cloned()),
            Err(e) => warnings.push(format!(
                "{}: condition of the stand left out: {e}",
                run.path.display()
            )),
        }
    }
    let model = timings.time("model", || figures::model_runs(&params))?;
    let mut jobs = figures::Jobs::new(lang, opts.units);
    content::fill_runs(
        &mut report,
        &mut jobs,
        &analysis,
        &loaded,
        aopts.cycles.seal_wear_decrement,
    );
    content::fill_series(
        &mut report,
        &mut jobs,
        &analysis,
        params.get("p_relief").map(|p| p / 1e6),
    );
    for (path, reason) in &missing {
        report.flags.push(left_out_flag(
            lang,
            format!(
                "{}: {}",
                labels(lang).flags.comparison,
                path.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
            labels(lang).flags.comparison_missing,
            reason,
        ));
    }
    let compared: Vec<(&LoadedRun, &RunComparison)> = loaded
        .iter()
        .zip(&fitted)
        .filter_map(|(run, f)| f.comparison.as_ref().ok().map(|c| (run, c)))
        .collect();
    timings.time("fits", || {
        content::fill_comparison(&mut report, &mut jobs, &compared)
    })?;
    if let Err(reason) = &model.lifts {
        warnings.push(format!(
            "the model's figures (Fig. 4, 5) left out: {reason}"
        ));
        report.flags.push(left_out_flag(
            lang,
            labels(lang).flags.model_figures.to_owned(),
            labels(lang).flags.model_figures_missing,
            reason,
        ));
    }
    model.add_jobs(&mut jobs);
    report.figures = timings.time("figures", || jobs.draw())?;
    report.design = opts
        .design
        .as_deref()
        .map(|dir| design::load(dir, lang))
        .transpose()?;
    drop(jobs);

    let index = timings.time("HTML", || -> Result<PathBuf> {
        std::fs::create_dir_all(&opts.out).map_err(|source| Error::File {
            action: "creating",
            path: opts.out.clone(),
            source,
        })?;
        for (i, fig) in report.figures.iter().enumerate() {
            let path = opts.out.join(format!("figure-{}.png", i + 1));
            std::fs::write(&path, &fig.png).map_err(|source| Error::File {
                action: "writing",
                path,
                source,
            })?;
        }
        let index = hydrobench_reports::write_report(&opts.out, &report)?;
        let summary = hydrobench_reports::summary_json(&report)?;
        hydrobench_reports::write_summary(&opts.out, &summary)?;
        Ok(index)
    })?;
    failed.extend(analysis.failed.iter().cloned());
    Ok(Built {
        index,
        report,
        analysis,
        failed,
        warnings,
        timings,
    })
}

/// Every input with its SHA-256: the recordings, then the parameter file.
fn hash_inputs(files: &[PathBuf], params: Option<&Path>) -> Result<Vec<InputFile>> {
    files
        .iter()
        .map(PathBuf::as_path)
        .chain(params)
        .map(|f| InputFile::hash(f).map_err(step(format!("hashing {}", f.display()))))
        .collect()
}

/// The model's work on one run: the replay of its cycles (cut once, shared by the
/// comparison and the diagnosis), the comparison, the diagnosis against the parameter
/// file's nominal values. Only a run whose metadata cannot be read is an error.
fn fit_run(run: &LoadedRun, result: &analysis::RunResult, params: &Params) -> Result<Fitted> {
    // The same decision and cycles as `hydrobench check` (no flag here).
    let cycles = replay::replay_cycles(run, &result.segments, None, None).map_err(step(
        format!("model vs experiment for {}", run.path.display()),
    ))?;
    let decision_warning = cycles.decision.warning.clone();
    let (comparison, diagnosis) = rayon::join(
        || replay::compare_run(&run.trace, &cycles, params),
        || diagnose_replayed(run, result, &cycles, params, params),
    );
    let name = run.path.file_name().map_or_else(
        || run.path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    Ok(Fitted {
        comparison: comparison.map_err(|e| crate::with_causes(&e)),
        condition: diagnosis
            .map(|d| content::condition_rows(&name, &d))
            .map_err(|e| crate::with_causes(&e)),
        decision_warning,
    })
}

/// A warning flag for a part of the report left out, with the reason.
fn left_out_flag(lang: Lang, quantity: String, missing: &str, reason: &str) -> Flag {
    Flag {
        status: FlagStatus::Warning,
        quantity,
        value: labels(lang).report.not_available.to_owned(),
        limit: String::new(),
        message: format!("{missing}: {reason}"),
    }
}
