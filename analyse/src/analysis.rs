//! The whole analysis of a batch of runs: cycles per run, Table 1 of the peaks per series,
//! the without/with-accumulator comparison and the energy figures. Used by
//! `hydrobench analyse` and by the report and demo commands alike.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hydrobench_model::bench::{Accumulator, Series, key};
use hydrobench_model::params::Params;
use hydrobench_model::trace::Trace;
use polars::prelude::*;
use serde::Serialize;

use crate::batch::{self, OnProgress};
use crate::cycles::{Cycle, CycleOptions, EnergyParams, Segment, cycles, segment};
use crate::load::{Flagged, LoadOptions, LoadedRun, expand_paths, load_recording};
use crate::stats::{Comparison, Descriptive, compare, descriptive};
use crate::{Error, Result, with_causes};

/// Options of [`analyse_runs`] and [`analyse_traces`].
#[derive(Debug, Clone)]
pub struct Options {
    /// Cycle detection and per-cycle measures.
    pub cycles: CycleOptions,
    /// Loader options.
    pub load: LoadOptions,
    /// Run-metadata keys whose values name a series (e.g. `[bench::key::ACCUMULATOR]`);
    /// with none, every run is one series called `all`.
    pub by: Vec<String>,
    /// Model parameters for the energies (pump flow, accumulator P0, V0, K, geometry).
    pub params: Params,
}

impl Options {
    /// Default thresholds, grouping by `by`, the built-in LV-184A-10 parameters.
    pub fn new(by: Vec<String>) -> Result<Options> {
        Ok(Options {
            cycles: CycleOptions::default(),
            load: LoadOptions::default(),
            by,
            params: Params::lv184a10()?,
        })
    }
}

/// One analysed run.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    /// Its file (or name for a simulated trace).
    pub name: String,
    /// The series it belongs to (the values of the `by` keys).
    pub series: Series,
    /// The run metadata.
    pub metadata: BTreeMap<String, String>,
    /// Rows of the trace.
    pub rows: usize,
    /// Flagged samples excluded, per column.
    pub flagged: BTreeMap<String, Flagged>,
    /// What was cut from an unfinished file, or not read for its compression.
    pub damage: Option<String>,
    /// Its lift / lower / hold segments (with [`Options::cycles`]): the cycles, the
    /// model replay and the figures all use these.
    #[serde(skip)]
    pub segments: Vec<Segment>,
    /// The cycles found.
    pub cycles: Vec<Cycle>,
}

/// Figures of one series.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesResult {
    /// The series (`accumulator=on`, or `all`).
    pub name: Series,
    /// Runs in it.
    pub runs: usize,
    /// Cycles in it.
    pub cycles: usize,
    /// Table 1 of the per-cycle peak piston pressures \[MPa\] (`None` without cycles).
    pub table1: Option<Descriptive>,
    /// Mean pump energy per lift \[kJ\].
    pub mean_pump_energy_kj: Option<f64>,
    /// Mean accumulator energy stored per lowering \[kJ\].
    pub mean_accumulator_stored_kj: Option<f64>,
    /// Mean accumulator energy returned (released by the gas) per lift \[kJ\].
    pub mean_accumulator_returned_kj: Option<f64>,
    /// Mean accumulator energy delivered into the line per lift \[kJ\] (returned less the
    /// throttle's loss).
    pub mean_accumulator_delivered_kj: Option<f64>,
    /// Mean share of the lift's cylinder energy delivered by the accumulator.
    pub mean_accumulator_share: Option<f64>,
    /// Cycles flagged for seal wear (log decrement at or below
    /// [`CycleOptions::seal_wear_decrement`], the paper's 0.533 by default).
    pub seal_wear_cycles: usize,
}

/// Without vs with accumulator.
#[derive(Debug, Clone, Serialize)]
pub struct WithWithout {
    /// The series without the accumulator.
    pub without: Series,
    /// The series with it.
    pub with: Series,
    /// Peaks without vs with: ratio of means, Welch, ANOVA.
    pub peaks: Comparison,
    /// Pump energy saved per lift, 1 - mean(with) / mean(without) \[%\].
    pub pump_energy_saved_pct: Option<f64>,
}

/// Everything [`analyse_runs`] finds.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// Per run, in input order.
    pub runs: Vec<RunResult>,
    /// Per series, by name.
    pub series: Vec<SeriesResult>,
    /// Present when the series include `accumulator=off` and `accumulator=on` (alone or
    /// with other keys; the first of each).
    pub comparison: Option<WithWithout>,
    /// Files that could not be analysed, with the error, which names the file too (the
    /// batch went on).
    pub failed: Vec<(String, String)>,
}

/// Loads and analyses MCAP files and folders of them, one file per task on all cores; a
/// file that fails is listed in [`Analysis::failed`] and the others are analysed.
pub fn analyse_runs(paths: &[PathBuf], opts: &Options) -> Result<Analysis> {
    analyse_runs_with_progress(paths, opts, &batch::no_progress)
}

/// [`analyse_runs`] calling `progress` after each file (from the worker threads).
///
/// Memory holds the traces of the files in flight (one per thread) and the cycles and
/// segments of every run, not every trace.
pub fn analyse_runs_with_progress(
    paths: &[PathBuf],
    opts: &Options,
    progress: OnProgress<'_>,
) -> Result<Analysis> {
    let files = expand_paths(paths)?;
    let energy = EnergyParams::from_params(&opts.params);
    let results = batch::for_each_file(&files, progress, |f| analyse_file(f, opts, &energy));
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    for (f, r) in files.iter().zip(results) {
        match r {
            Ok(r) => runs.push(r),
            Err(e) => failed.push((f.display().to_string(), with_causes(&e))),
        }
    }
    let mut a = summarise(runs, opts)?;
    a.failed = failed;
    Ok(a)
}

fn analyse_file(path: &Path, opts: &Options, energy: &EnergyParams) -> Result<RunResult> {
    let run = load_recording(path, &opts.load)?;
    run_result(
        path.display().to_string(),
        &run.trace,
        run.metadata,
        run.flagged,
        run.damage,
        opts,
        energy,
    )
    .map_err(|e| Error::in_file(path, e))
}

/// One run's segments and cycles, once.
fn run_result(
    name: String,
    trace: &Trace,
    metadata: BTreeMap<String, String>,
    flagged: BTreeMap<String, Flagged>,
    damage: Option<String>,
    opts: &Options,
    energy: &EnergyParams,
) -> Result<RunResult> {
    let segments = segment(trace, &opts.cycles)?;
    Ok(RunResult {
        name,
        series: Series::of(&metadata, &opts.by),
        rows: trace.len(),
        cycles: cycles(trace, &segments, &opts.cycles, energy)?,
        segments,
        metadata,
        flagged,
        damage,
    })
}

/// The segments and cycles of one recording already loaded (the catalog's per-file step).
pub fn analyse_loaded_run(run: &LoadedRun, opts: &Options) -> Result<RunResult> {
    loaded_run_result(run, opts, &EnergyParams::from_params(&opts.params))
}

fn loaded_run_result(run: &LoadedRun, opts: &Options, energy: &EnergyParams) -> Result<RunResult> {
    run_result(
        run.path.display().to_string(),
        &run.trace,
        run.metadata.clone(),
        run.flagged.clone(),
        run.damage.clone(),
        opts,
        energy,
    )
}

/// Analyses recordings already loaded ([`crate::load::load_recording`]).
pub fn analyse_loaded(loaded: &[LoadedRun], opts: &Options) -> Result<Analysis> {
    let energy = EnergyParams::from_params(&opts.params);
    let runs = loaded
        .iter()
        .map(|run| loaded_run_result(run, opts, &energy))
        .collect::<Result<Vec<_>>>()?;
    summarise(runs, opts)
}

/// Analyses traces already in memory (simulated runs): (name, trace, run metadata).
pub fn analyse_traces(
    traces: &[(String, Trace, BTreeMap<String, String>)],
    opts: &Options,
) -> Result<Analysis> {
    let energy = EnergyParams::from_params(&opts.params);
    let runs = traces
        .iter()
        .map(|(name, trace, meta)| {
            run_result(
                name.clone(),
                trace,
                meta.clone(),
                BTreeMap::new(),
                None,
                opts,
                &energy,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    summarise(runs, opts)
}

fn mean_of(v: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn summarise(runs: Vec<RunResult>, opts: &Options) -> Result<Analysis> {
    // In the order of their text, as the series were named before they were typed.
    let mut names: Vec<Series> = runs.iter().map(|r| r.series.clone()).collect();
    names.sort_by_cached_key(Series::to_string);
    names.dedup();
    let mut series = Vec::new();
    for name in &names {
        let members: Vec<&RunResult> = runs.iter().filter(|r| &r.series == name).collect();
        let cs: Vec<&Cycle> = members.iter().flat_map(|r| r.cycles.iter()).collect();
        let peaks: Vec<f64> = cs.iter().map(|c| c.peak_piston_mpa).collect();
        series.push(SeriesResult {
            name: name.clone(),
            runs: members.len(),
            cycles: cs.len(),
            table1: if peaks.is_empty() {
                None
            } else {
                Some(descriptive(&peaks)?)
            },
            mean_pump_energy_kj: mean_of(cs.iter().map(|c| c.pump_energy_kj)),
            mean_accumulator_stored_kj: mean_of(cs.iter().filter_map(|c| c.accumulator_stored_kj)),
            mean_accumulator_returned_kj: mean_of(
                cs.iter().filter_map(|c| c.accumulator_returned_kj),
            ),
            mean_accumulator_delivered_kj: mean_of(
                cs.iter().filter_map(|c| c.accumulator_delivered_kj),
            ),
            mean_accumulator_share: mean_of(cs.iter().filter_map(|c| c.accumulator_share)),
            seal_wear_cycles: cs.iter().filter(|c| c.seal_wear).count(),
        });
    }
    let comparison = with_without(&runs, &series, opts)?;
    Ok(Analysis {
        runs,
        series,
        comparison,
        failed: Vec::new(),
    })
}

fn with_without(
    runs: &[RunResult],
    series: &[SeriesResult],
    opts: &Options,
) -> Result<Option<WithWithout>> {
    if !opts.by.iter().any(|k| k == key::ACCUMULATOR) {
        return Ok(None);
    }
    let find = |a: Accumulator| series.iter().find(|s| s.name.accumulator() == Some(a));
    let (Some(off), Some(on)) = (find(Accumulator::Off), find(Accumulator::On)) else {
        return Ok(None);
    };
    let peaks = |s: &SeriesResult| -> Vec<f64> {
        runs.iter()
            .filter(|r| r.series == s.name)
            .flat_map(|r| r.cycles.iter().map(|c| c.peak_piston_mpa))
            .collect()
    };
    let (a, b) = (peaks(off), peaks(on));
    if a.len() < 2 || b.len() < 2 {
        return Ok(None);
    }
    Ok(Some(WithWithout {
        without: off.name.clone(),
        with: on.name.clone(),
        peaks: compare(&a, &b)?,
        pump_energy_saved_pct: match (off.mean_pump_energy_kj, on.mean_pump_energy_kj) {
            (Some(w), Some(x)) if w > 0.0 => Some((1.0 - x / w) * 100.0),
            _ => None,
        },
    }))
}

/// The per-cycle table: `run`, `series`, the run metadata of the `by` keys, and one column
/// per [`Cycle`] field (missing values are nulls).
pub fn cycle_frame(a: &Analysis) -> Result<DataFrame> {
    let all: Vec<(&RunResult, &Cycle)> = a
        .runs
        .iter()
        .flat_map(|r| r.cycles.iter().map(move |c| (r, c)))
        .collect();
    let text = |name: &str, f: &dyn Fn(&RunResult) -> String| {
        Column::new(
            name.into(),
            all.iter().map(|(r, _)| f(r)).collect::<Vec<_>>(),
        )
    };
    let num = |name: &str, f: &dyn Fn(&Cycle) -> Option<f64>| {
        Column::new(
            name.into(),
            all.iter().map(|(_, c)| f(c)).collect::<Vec<Option<f64>>>(),
        )
    };
    let cols = vec![
        text("run", &|r| r.name.clone()),
        text("series", &|r| r.series.to_string()),
        Column::new(
            "cycle".into(),
            all.iter().map(|(_, c)| c.cycle as u32).collect::<Vec<_>>(),
        ),
        num("t_lift_start_s", &|c| Some(c.t_lift_start_s)),
        num("lift_duration_s", &|c| Some(c.lift_duration_s)),
        num("angle_range_rad", &|c| Some(c.angle_range_rad)),
        num("peak_piston_mpa", &|c| Some(c.peak_piston_mpa)),
        num("t_peak_s", &|c| Some(c.t_peak_s)),
        num("steady_lift_mpa", &|c| Some(c.steady_lift_mpa)),
        num("overshoot_mpa", &|c| Some(c.overshoot_mpa)),
        num("overshoot_pct", &|c| Some(c.overshoot_pct)),
        num("rise_time_s", &|c| c.rise_time_s),
        num("peak_accumulator_mpa", &|c| c.peak_accumulator_mpa),
        num("log_decrement", &|c| c.log_decrement),
        num("ringing_period_s", &|c| c.ringing_period_s),
        Column::new(
            "seal_wear".into(),
            all.iter().map(|(_, c)| c.seal_wear).collect::<Vec<_>>(),
        ),
        num("pump_energy_kj", &|c| Some(c.pump_energy_kj)),
        num("cylinder_energy_kj", &|c| Some(c.cylinder_energy_kj)),
        num("accumulator_stored_kj", &|c| c.accumulator_stored_kj),
        num("accumulator_returned_kj", &|c| c.accumulator_returned_kj),
        num("accumulator_delivered_kj", &|c| c.accumulator_delivered_kj),
        num("accumulator_share", &|c| c.accumulator_share),
    ];
    Ok(DataFrame::new(all.len(), cols)?)
}
