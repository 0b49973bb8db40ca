//! The model figures: the paper's Figs. 3, 4 and 5.

use super::Xy;
use super::kit::{BLUE, GREEN, Line, LineChart, RED, SIZE};
use crate::i18n::labels;
use crate::units::PressureUnit;
use crate::{Lang, Result};

/// The paper's Fig. 3: sin β of the boom cylinder against the boom angle φ \[rad\] (eq. 3).
pub fn sin_beta_vs_phi(phi_rad: &[f64], sin_beta: &[f64], lang: Lang) -> Result<Vec<u8>> {
    let tx = &labels(lang).figures;
    let line = Line::new(Xy::new(phi_rad, sin_beta), "sin β", BLUE);
    one_line(
        "sin β vs φ",
        tx.fig3_title,
        tx.phi_rad,
        tx.sin_beta,
        line,
        lang,
    )
}

/// The paper's Fig. 4: boom angle φ \[rad\] over time \[s\].
pub fn phi_vs_time(t_s: &[f64], phi_rad: &[f64], lang: Lang) -> Result<Vec<u8>> {
    let tx = &labels(lang).figures;
    let line = Line::new(Xy::new(t_s, phi_rad), "φ", BLUE);
    one_line("φ(t)", tx.fig4_title, tx.time_s, tx.phi_rad, line, lang)
}

/// A chart of one line without a legend (Figs. 3 and 4).
fn one_line(
    what: &'static str,
    title: &str,
    x_desc: &'static str,
    y_desc: &'static str,
    line: Line<'_>,
    lang: Lang,
) -> Result<Vec<u8>> {
    let chart = LineChart {
        what,
        title: title.to_owned(),
        x_desc,
        y_desc: y_desc.to_owned(),
        lines: vec![line],
        legend: None,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}

/// The paper's Fig. 5: piston-side pressure p(t) \[MPa\] without and with the accumulator,
/// optionally with the accumulator pressure P_A(t) \[MPa\] of the run with it.
pub fn pressure_with_without(
    without: Xy<'_>,
    with: Xy<'_>,
    accumulator: Option<Xy<'_>>,
    lang: Lang,
) -> Result<Vec<u8>> {
    pressure_with_without_in(without, with, accumulator, lang, PressureUnit::MPa)
}

/// [`pressure_with_without`] (pressures in MPa) drawn in `unit`.
pub fn pressure_with_without_in(
    without: Xy<'_>,
    with: Xy<'_>,
    accumulator: Option<Xy<'_>>,
    lang: Lang,
    unit: PressureUnit,
) -> Result<Vec<u8>> {
    let conv = |y: &[f64]| -> Vec<f64> { y.iter().map(|v| unit.from_mpa(*v)).collect() };
    let (wo, wi) = (conv(without.y), conv(with.y));
    let acc = accumulator.map(|a| (a.x, conv(a.y)));
    let (without, with) = (Xy::new(without.x, &wo), Xy::new(with.x, &wi));
    let accumulator = acc.as_ref().map(|(x, y)| Xy::new(x, y));
    let tx = &labels(lang).figures;
    let mut lines = vec![
        Line::new(without, tx.without_acc, RED),
        Line::new(with, tx.with_acc, BLUE),
    ];
    if let Some(acc) = accumulator {
        lines.push(Line::new(acc, tx.acc_pressure, GREEN));
    }
    let chart = LineChart {
        what: "p(t) with and without accumulator",
        title: tx.fig5_title.to_owned(),
        x_desc: tx.time_s,
        y_desc: unit.relabel(tx.pressure_mpa, lang),
        lines,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}
