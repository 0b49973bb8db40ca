//! `hydrobench analyse`: recordings -> cycles -> Table 1 per series, the with/without
//! comparison and the energy figures.

// The argument docs are the --help text, where `[s]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::analysis::{Analysis, Options, analyse_runs_with_progress, cycle_frame};
use hydrobench_analyse::table::write_table;
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_reports::number::precise;
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{Lang, labels};

use super::print;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// MCAP recordings, or folders of them.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Run-metadata key that names a series (repeatable), e.g. `--by accumulator`.
    #[arg(long)]
    pub by: Vec<String>,
    /// Print the whole analysis as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the whole analysis as JSON to this file (the text report still prints).
    #[arg(long, value_name = "FILE")]
    pub json_out: Option<PathBuf>,
    /// Write the per-cycle table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the per-cycle table as Parquet.
    #[arg(long)]
    pub parquet: Option<PathBuf>,
    /// Model parameter file for the energies (default: the built-in LV-184A-10).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Language of the printed row names: en or ru.
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
    /// Pressure unit of the printed tables: bar, MPa or psi (the JSON, CSV and Parquet
    /// outputs stay in MPa, as their `_mpa` names say).
    #[arg(long, default_value = "MPa", ignore_case = true, value_parser = super::units_parser())]
    pub units: PressureUnit,
    /// Detect phases from the boom rate even when the valve command is recorded.
    #[arg(long)]
    pub no_valve: bool,
    /// Shortest lift or lower phase [s] (default 0.5).
    #[arg(long)]
    pub min_phase_s: Option<f64>,
    /// Boom rate that starts a lift or lowering [rad/s] (default 0.02; ends at 0.4 x this).
    #[arg(long)]
    pub rate_on_rad_s: Option<f64>,
    /// Window after a stop for the stop transient and the log decrement [s] (default 2).
    #[arg(long)]
    pub stop_window_s: Option<f64>,
    /// Log decrement at or below which a cycle is flagged for seal wear (default 0.533).
    #[arg(long)]
    pub seal_wear_decrement: Option<f64>,
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let mut opts = Options::new(args.by.clone())?;
    let c = &mut opts.cycles;
    c.use_valve = !args.no_valve;
    if let Some(v) = args.min_phase_s {
        c.min_phase_s = v;
    }
    if let Some(v) = args.rate_on_rad_s {
        c.rate_on_rad_s = v;
        c.rate_off_rad_s = 0.4 * v;
    }
    if let Some(v) = args.stop_window_s {
        c.stop_window_s = v;
    }
    if let Some(v) = args.seal_wear_decrement {
        c.seal_wear_decrement = v;
    }
    if let Some(p) = &args.params {
        opts.params = Params::load(p).with_context(|| format!("parameters {}", p.display()))?;
    }
    let bar = super::progress::bar("recordings");
    let a = analyse_runs_with_progress(&args.paths, &opts, &|p| super::progress::show(&bar, p))?;
    bar.finish_and_clear();
    for r in &a.runs {
        if let Some(d) = &r.damage {
            eprintln!("warning: {}: not read completely: {d}", r.name);
        }
        for (col, f) in &r.flagged {
            eprintln!(
                "warning: {}: {col}: {} flagged samples excluded (error {}, not available {}, out of range {})",
                r.name,
                f.total(),
                f.error,
                f.not_available,
                f.out_of_range
            );
        }
    }
    for (_, err) in &a.failed {
        eprintln!("error: {err}");
    }
    anyhow::ensure!(
        !a.runs.is_empty(),
        "no recording could be read ({} failed)",
        a.failed.len()
    );
    let mut frame = cycle_frame(&a)?;
    for path in [&args.csv, &args.parquet].into_iter().flatten() {
        write_table(path, &mut frame).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.json_out {
        let text = serde_json::to_string_pretty(&a)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&a)?)?;
    } else {
        text(out, &a, args.lang, args.units)?;
    }
    Ok(if a.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The column names of the cycle table: the per-cycle table's (CSV) names, not translated.
const CYCLE_COLUMNS: &str = "run  cycle  t_lift_s  peak_mpa  overshoot_mpa  rise_s  lift_s  angle_deg  p_acc_peak_mpa  log_dec  pump_kj  acc_returned_kj  acc_delivered_kj  acc_share";

/// `<run>: tare subtracted (zero of the first 2000 ms): p_piston 0.1506 MPa, p_rod ...` for
/// a run whose recording had a tare (the loader subtracted it).
fn tare_line(
    out: &mut impl Write,
    r: &hydrobench_analyse::analysis::RunResult,
    lang: Lang,
    unit: PressureUnit,
) -> io::Result<()> {
    if !r.metadata.contains_key(key::TARE_APPLIED) {
        return Ok(());
    }
    let zeros = hydrobench_acquire::tare::offsets(&r.metadata).unwrap_or_default();
    let window = r
        .metadata
        .get(key::TARE_WINDOW_MS)
        .map_or("?", String::as_str);
    let list: Vec<String> = zeros
        .iter()
        .map(|(role, z)| {
            format!(
                "{} {} {}",
                role.key(),
                precise(lang, Some(unit.from_mpa(*z))),
                unit.symbol(lang)
            )
        })
        .collect();
    writeln!(
        out,
        "{}: {} {window} ms): {}",
        r.name,
        labels(lang).analysis.tare_subtracted,
        list.join(", ")
    )
}

/// The analysis as text: the cycles, Table 1 per series, the mean energies and the
/// with/without comparison.
fn text(out: &mut impl Write, a: &Analysis, lang: Lang, unit: PressureUnit) -> io::Result<()> {
    let all = labels(lang);
    let l = &all.analysis;
    let n = |v: Option<f64>| precise(lang, v);
    let p = |v: Option<f64>| precise(lang, v.map(|x| unit.from_mpa(x)));
    writeln!(out, "{}\n{}", l.cycles, unit.relabel(CYCLE_COLUMNS, lang))?;
    for r in &a.runs {
        for c in &r.cycles {
            writeln!(
                out,
                "{}  {}  {}  {}  {}  {}  {}  {}  {}  {}{}  {}  {}  {}  {}",
                r.name,
                c.cycle,
                n(Some(c.t_lift_start_s)),
                p(Some(c.peak_piston_mpa)),
                p(Some(c.overshoot_mpa)),
                n(c.rise_time_s),
                n(Some(c.lift_duration_s)),
                n(Some(c.angle_range_rad.to_degrees())),
                p(c.peak_accumulator_mpa),
                n(c.log_decrement),
                if c.seal_wear { l.seal_wear_mark } else { "" },
                n(Some(c.pump_energy_kj)),
                n(c.accumulator_returned_kj),
                n(c.accumulator_delivered_kj),
                n(c.accumulator_share),
            )?;
        }
    }
    for r in &a.runs {
        tare_line(out, r, lang, unit)?;
    }
    let described: Vec<(String, hydrobench_analyse::stats::Descriptive)> = a
        .series
        .iter()
        .filter_map(|s| s.table1.clone().map(|t| (s.name.to_string(), t)))
        .collect();
    if !described.is_empty() {
        writeln!(out, "\n{}", unit.relabel(l.table1_heading, lang))?;
        print::table1(out, &described, lang, unit)?;
    }
    writeln!(out, "\n{}", l.energy_heading)?;
    let kj = all.kj;
    for s in &a.series {
        writeln!(
            out,
            "{}: {} {} {kj}, {} {} {kj}, {} {} {kj}, {} {} {kj}, {} {}, {} {}",
            s.name,
            l.pump,
            n(s.mean_pump_energy_kj),
            l.stored,
            n(s.mean_accumulator_stored_kj),
            l.returned,
            n(s.mean_accumulator_returned_kj),
            l.delivered,
            n(s.mean_accumulator_delivered_kj),
            l.accumulator_share,
            n(s.mean_accumulator_share),
            l.seal_wear_cycles,
            s.seal_wear_cycles,
        )?;
    }
    if let Some(c) = &a.comparison {
        writeln!(out, "\n{}: {} / {}", l.peaks_compared, c.without, c.with)?;
        print::comparison(
            out,
            &c.without.to_string(),
            &c.with.to_string(),
            &c.peaks,
            lang,
            unit,
        )?;
        writeln!(
            out,
            "{}: {} %",
            l.pump_energy_saved,
            n(c.pump_energy_saved_pct)
        )?;
    }
    Ok(())
}
