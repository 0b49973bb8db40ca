//! The trend report of a catalog (`hydrobench report LAKE/ --since DATE [--stand NAME]`):
//! figures across its runs from the `runs` table alone (no recording is opened): the peak
//! ratio without / with the accumulator per day, the mean peak, the energy share and the
//! log decrement per run, and the same numbers per day as `trends.csv` and [`Trends::days`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hydrobench_model::bench::SEAL_WEAR_LOG_DECREMENT;
use hydrobench_reports::figures::{Trend, trend};
use hydrobench_reports::{Lang, labels};

use super::step;
use crate::catalog::{Lake, TrendRun, day_number, read_trend_runs};
use crate::{Error, Result};

/// Where and what the trend report draws.
#[derive(Debug, Clone, Copy)]
pub struct TrendOptions<'a> {
    /// The catalog folder.
    pub lake: &'a Path,
    /// First date drawn (inclusive, `YYYY-MM-DD`).
    pub since: Option<&'a str>,
    /// Only this stand (its name as recorded).
    pub stand: Option<&'a str>,
    /// Output folder of the figures and trends.csv.
    pub out: &'a Path,
    /// Language of the figures.
    pub lang: Lang,
}

/// One day's figures (a row of `trends.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct DayRow {
    /// `YYYY-MM-DD`.
    pub date: String,
    /// Runs drawn that day.
    pub runs: usize,
    /// Their cycles.
    pub cycles: i64,
    /// Mean peak over the day's cycles without the accumulator \[MPa\].
    pub mean_peak_off_mpa: Option<f64>,
    /// The same with the accumulator \[MPa\].
    pub mean_peak_on_mpa: Option<f64>,
    /// Their ratio, off / on.
    pub peak_ratio: Option<f64>,
    /// Mean accumulator energy share of the day's runs with the accumulator.
    pub mean_energy_share: Option<f64>,
    /// Mean log decrement of the day's runs.
    pub mean_log_decrement: Option<f64>,
}

/// What [`build`] wrote and found.
#[derive(Debug, Clone, PartialEq)]
pub struct Trends {
    /// Per day, in date order.
    pub days: Vec<DayRow>,
    /// Runs catalogued (in the dates and stand asked for).
    pub runs: usize,
    /// Of them, failed (not drawn).
    pub failed: usize,
    /// The figures written, in order.
    pub figures: Vec<PathBuf>,
}

/// One day's sums.
#[derive(Default)]
struct Day {
    runs: usize,
    cycles: i64,
    /// Sum of peaks and cycles, off and on (the mean over the day's cycles).
    peak_sum: [f64; 2],
    peak_n: [i64; 2],
    share: Vec<f64>,
    decrement: Vec<f64>,
}

/// Days since the first run and the values.
type Points = (Vec<f64>, Vec<f64>);

/// A figure's line: legend label, days, values.
type TrendLine = (String, Vec<f64>, Vec<f64>);

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Reads the catalog's runs, writes the trend figures and `trends.csv` into `o.out`.
/// Errors: no catalog, no analysed run in the dates and stand asked for.
pub fn build(o: &TrendOptions<'_>) -> Result<Trends> {
    let lake = Lake::open_existing(o.lake)?;
    let runs = read_trend_runs(lake.root(), o.since, o.stand)?;
    let failed = runs.iter().filter(|r| r.status == "failed").count();
    let used: Vec<&TrendRun> = runs
        .iter()
        .filter(|r| r.status != "failed" && r.peak_mean_mpa.is_some())
        .collect();
    if used.is_empty() {
        return Err(Error::NoTrendRuns(format!(
            "{}: no analysed run{}{} ({} catalogued, {failed} failed)",
            o.lake.display(),
            o.stand
                .map_or(String::new(), |s| format!(" of stand {s:?}")),
            o.since.map_or(String::new(), |s| format!(" since {s}")),
            lake.entries().len()
        )));
    }
    // x: days since the first run (the start time when recorded, else the date's midnight).
    let t_days = |r: &TrendRun| -> Option<f64> {
        match r.started_unix_ns {
            Some(ns) => Some(ns as f64 / 86_400e9),
            None => day_number(&r.date).map(|d| d as f64),
        }
    };
    let t0 = used
        .iter()
        .filter_map(|r| t_days(r))
        .fold(f64::INFINITY, f64::min);
    let first_date = used
        .iter()
        .map(|r| r.date.as_str())
        .min()
        .unwrap_or_default();
    let day0 = day_number(first_date).unwrap_or(0) as f64;
    let series = |acc: &str| -> Vec<&TrendRun> {
        used.iter()
            .copied()
            .filter(|r| r.accumulator.as_deref() == Some(acc))
            .collect()
    };
    let per_run = |acc: &str, y: &dyn Fn(&TrendRun) -> Option<f64>| -> Points {
        series(acc)
            .into_iter()
            .filter_map(|r| Some((t_days(r)? - t0, y(r)?)))
            .unzip()
    };
    let mut days: BTreeMap<&str, Day> = BTreeMap::new();
    for r in &used {
        let d = days.entry(r.date.as_str()).or_default();
        d.runs += 1;
        let n = r.cycles.unwrap_or(0);
        d.cycles += n;
        let slot = match r.accumulator.as_deref() {
            Some("off") => Some(0),
            Some("on") => Some(1),
            _ => None,
        };
        if let (Some(k), Some(p)) = (slot, r.peak_mean_mpa) {
            d.peak_sum[k] += p * n as f64;
            d.peak_n[k] += n;
        }
        if slot == Some(1)
            && let Some(s) = r.accumulator_share
        {
            d.share.push(s);
        }
        if let Some(v) = r.mean_log_decrement {
            d.decrement.push(v);
        }
    }
    let day_mean =
        |d: &Day, k: usize| (d.peak_n[k] > 0).then(|| d.peak_sum[k] / d.peak_n[k] as f64);
    let ratio = |d: &Day| Some(day_mean(d, 0)? / day_mean(d, 1)?);

    let l = labels(o.lang);
    let fl = &l.figures;
    let subtitle = format!(
        "{}{first_date}",
        o.stand.map_or(String::new(), |s| format!("{s}, "))
    );
    std::fs::create_dir_all(o.out).map_err(|source| Error::File {
        action: "creating",
        path: o.out.to_owned(),
        source,
    })?;
    let mut figures: Vec<(&str, Vec<u8>)> = Vec::new();
    let ratio_line: Points = days
        .iter()
        .filter_map(|(date, d)| Some((day_number(date)? as f64 - day0, ratio(d)?)))
        .unzip();
    let lines_of = |pairs: Vec<(&str, Points)>| -> Vec<TrendLine> {
        pairs
            .into_iter()
            .filter(|(_, (x, _))| !x.is_empty())
            .map(|(label, (x, y))| (label.to_owned(), x, y))
            .collect()
    };
    let candidates = [
        (
            "trend-peak-ratio.png",
            Trend::PeakRatio,
            lines_of(vec![(fl.peak_ratio, ratio_line)]),
            None,
        ),
        (
            "trend-peak.png",
            Trend::Peak,
            lines_of(vec![
                (fl.without_acc, per_run("off", &|r| r.peak_mean_mpa)),
                (fl.with_acc, per_run("on", &|r| r.peak_mean_mpa)),
            ]),
            None,
        ),
        (
            "trend-energy-share.png",
            Trend::EnergyShare,
            lines_of(vec![(fl.with_acc, per_run("on", &|r| r.accumulator_share))]),
            None,
        ),
        (
            "trend-decrement.png",
            Trend::Decrement,
            lines_of(vec![
                (fl.without_acc, per_run("off", &|r| r.mean_log_decrement)),
                (fl.with_acc, per_run("on", &|r| r.mean_log_decrement)),
            ]),
            Some(SEAL_WEAR_LOG_DECREMENT),
        ),
        (
            "trend-precharge.png",
            Trend::Precharge,
            lines_of(vec![(
                fl.with_acc,
                per_run("on", &|r| r.precharge_pa.map(|p| p / 1e6)),
            )]),
            None,
        ),
    ];
    for (name, which, lines, limit) in candidates {
        if lines.is_empty() {
            continue;
        }
        let png = trend(which, &subtitle, &lines, limit, o.lang)
            .map_err(step(format!("drawing {name}")))?;
        figures.push((name, png));
    }
    for (name, png) in &figures {
        hydrobench_reports::write_file(&o.out.join(name), png)?;
    }
    let mut csv = String::from(
        "date,runs,cycles,mean_peak_off_mpa,mean_peak_on_mpa,peak_ratio,mean_energy_share,mean_log_decrement\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let mut rows = Vec::new();
    for (date, d) in &days {
        let row = DayRow {
            date: (*date).to_owned(),
            runs: d.runs,
            cycles: d.cycles,
            mean_peak_off_mpa: day_mean(d, 0),
            mean_peak_on_mpa: day_mean(d, 1),
            peak_ratio: ratio(d),
            mean_energy_share: mean(&d.share),
            mean_log_decrement: mean(&d.decrement),
        };
        csv.push_str(&format!(
            "{date},{},{},{},{},{},{},{}\n",
            row.runs,
            row.cycles,
            opt(row.mean_peak_off_mpa),
            opt(row.mean_peak_on_mpa),
            opt(row.peak_ratio),
            opt(row.mean_energy_share),
            opt(row.mean_log_decrement)
        ));
        rows.push(row);
    }
    hydrobench_reports::write_file(&o.out.join("trends.csv"), csv.as_bytes())?;
    Ok(Trends {
        days: rows,
        runs: runs.len(),
        failed,
        figures: figures.iter().map(|(name, _)| o.out.join(name)).collect(),
    })
}
