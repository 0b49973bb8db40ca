//! Trends across runs of the catalog: one quantity over the days since the first run, one
//! line of points per series (accumulator off / on), and an optional limit line.

use super::Xy;
use super::kit::{GREY, Line, LineChart, PALETTE, SIZE};
use crate::i18n::labels;
use crate::{Lang, Result};

/// Which trend: its title and y axis from the label table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trend {
    /// Mean peak without over mean peak with the accumulator, per day.
    PeakRatio,
    /// Mean peak piston-side pressure per run \[MPa\].
    Peak,
    /// The accumulator's energy share per run.
    EnergyShare,
    /// The mean log decrement per run (with the seal-wear limit as `limit`).
    Decrement,
    /// The diagnosed precharge P0 per run \[MPa\] (`catalog --diagnose`).
    Precharge,
}

/// The trend figure: `lines` are (legend label, days since the first run, values);
/// `limit` draws a horizontal line at that value (the seal-wear decrement); `subtitle`
/// follows the title (the stand, the first date).
pub fn trend(
    which: Trend,
    subtitle: &str,
    lines: &[(String, Vec<f64>, Vec<f64>)],
    limit: Option<f64>,
    lang: Lang,
) -> Result<Vec<u8>> {
    let tx = &labels(lang).figures;
    let (what, title, y_desc) = match which {
        Trend::PeakRatio => ("peak ratio trend", tx.trend_peak_ratio_title, tx.peak_ratio),
        Trend::Peak => ("peak trend", tx.trend_peak_title, tx.peak_mpa),
        Trend::EnergyShare => ("energy share trend", tx.trend_share_title, tx.energy_share),
        Trend::Decrement => (
            "decrement trend",
            tx.trend_decrement_title,
            tx.log_decrement,
        ),
        Trend::Precharge => (
            "precharge trend",
            tx.trend_precharge_title,
            tx.precharge_mpa,
        ),
    };
    let mut chart_lines: Vec<Line<'_>> = lines
        .iter()
        .zip(PALETTE.iter().cycle())
        .map(|((label, x, y), color)| Line::new(Xy::new(x, y), label, *color))
        .collect();
    let x_all: Vec<f64> = lines
        .iter()
        .flat_map(|(_, x, _)| x.iter().copied())
        .collect();
    let (lo, hi) = x_all
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let limit_xy;
    if let (Some(v), true) = (limit, lo.is_finite()) {
        limit_xy = ([lo, hi], [v, v]);
        chart_lines.push(Line::new(
            Xy::new(&limit_xy.0, &limit_xy.1),
            tx.seal_wear_limit,
            GREY,
        ));
    }
    let chart = LineChart {
        what,
        title: format!("{title} ({subtitle})"),
        x_desc: tx.days_since_first,
        y_desc: y_desc.to_owned(),
        lines: chart_lines,
        markers: true,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}
