//! Figures of recordings: a run's pressures, the per-cycle peaks as box plots (Table 1 as
//! a picture) and the energy per cycle.

use plotters::element::{Circle, PathElement, Rectangle, Text};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::kit::{
    AXIS_PX, BLUE, GREEN, GREY, LEGEND_PX, LegendAt, Line, LineChart, ORANGE, RED, SIZE, TICK_PX,
    TITLE_PX, finite_sorted, legend, padded, quantile_inc, render,
};
use super::{Peak, RunPlot, Xy};
use crate::font::FAMILY;
use crate::i18n::labels;
use crate::number::fixed;
use crate::units::PressureUnit;
use crate::{CycleEnergy, Error, Lang, Result};

/// Pressure traces of one run: piston side and accumulator \[MPa\] over time \[s\], the cycle
/// phases shaded (lift, lower, hold) and the per-cycle peaks marked.
pub fn run_pressures(run: &RunPlot<'_>, lang: Lang) -> Result<Vec<u8>> {
    run_pressures_in(run, lang, PressureUnit::MPa)
}

/// [`run_pressures`] (pressures in MPa) drawn in `unit`.
pub fn run_pressures_in(run: &RunPlot<'_>, lang: Lang, unit: PressureUnit) -> Result<Vec<u8>> {
    let tx = &labels(lang).figures;
    let conv = |y: &[f64]| -> Vec<f64> { y.iter().map(|v| unit.from_mpa(*v)).collect() };
    let piston = conv(run.p_piston_mpa);
    let acc = run.p_accumulator_mpa.map(conv);
    let peaks: Vec<Peak> = run
        .peaks
        .iter()
        .map(|p| Peak {
            t_s: p.t_s,
            p_mpa: unit.from_mpa(p.p_mpa),
        })
        .collect();
    let mut lines = vec![Line::new(Xy::new(run.t_s, &piston), tx.piston, RED)];
    if let Some(acc) = &acc {
        lines.push(Line::new(Xy::new(run.t_s, acc), tx.accumulator, GREEN));
    }
    for p in run.phases {
        if !(p.t_start_s.is_finite() && p.t_end_s.is_finite() && p.t_start_s <= p.t_end_s) {
            return Err(Error::Input {
                what: "run pressures",
                detail: format!(
                    "phase {:?} has start {} s and end {} s",
                    p.kind, p.t_start_s, p.t_end_s
                ),
            });
        }
    }
    let chart = LineChart {
        what: "run pressures",
        title: format!("{} {}", tx.run_title, run.name),
        x_desc: tx.time_s,
        y_desc: unit.relabel(tx.pressure_mpa, lang),
        lines,
        phases: run.phases,
        peaks: &peaks,
        y_from_zero: true,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}

/// Per-cycle peaks \[MPa\] of the series without and with the accumulator as box plots
/// (Table 1 as a picture): box from the first to the third quartile (Excel QUARTILE.INC),
/// median line, whiskers to the minimum and maximum, mean as a diamond, every cycle's peak
/// as a dot.
pub fn peak_boxplots(without_mpa: &[f64], with_mpa: &[f64], lang: Lang) -> Result<Vec<u8>> {
    peak_boxplots_in(without_mpa, with_mpa, lang, PressureUnit::MPa)
}

/// [`peak_boxplots`] (peaks in MPa) drawn in `unit`.
pub fn peak_boxplots_in(
    without_mpa: &[f64],
    with_mpa: &[f64],
    lang: Lang,
    unit: PressureUnit,
) -> Result<Vec<u8>> {
    let conv = |y: &[f64]| -> Vec<f64> { y.iter().map(|v| unit.from_mpa(*v)).collect() };
    let (without, with) = (conv(without_mpa), conv(with_mpa));
    let (without_mpa, with_mpa) = (without.as_slice(), with.as_slice());
    let what = "peak box plots";
    let tx = &labels(lang).figures;
    let groups = [
        (
            tx.without_acc,
            finite_sorted(what, "without", without_mpa)?,
            RED,
        ),
        (tx.with_acc, finite_sorted(what, "with", with_mpa)?, BLUE),
    ];
    let all: Vec<f64> = groups.iter().flat_map(|g| g.1.iter().copied()).collect();
    let (y0, y1) = padded(&all, false);
    render(what, SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(tx.box_title, (FAMILY, TITLE_PX))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d(-0.5f64..1.5f64, y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc(unit.relabel(tx.peak_mpa, lang))
            .axis_desc_style((FAMILY, AXIS_PX))
            .label_style((FAMILY, TICK_PX))
            .y_label_formatter(&|v| fixed(lang, *v, 1))
            .draw()?;
        for (i, (label, values, color)) in groups.iter().enumerate() {
            let x = i as f64;
            let q1 = quantile_inc(values, 0.25);
            let q2 = quantile_inc(values, 0.5);
            let q3 = quantile_inc(values, 0.75);
            let (lo, hi) = (values[0], values[values.len() - 1]);
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let w = 0.25;
            chart.draw_series([
                Rectangle::new([(x - w, q1), (x + w, q3)], color.mix(0.18).filled()),
                Rectangle::new([(x - w, q1), (x + w, q3)], color.stroke_width(2)),
            ])?;
            chart.draw_series([
                PathElement::new(vec![(x - w, q2), (x + w, q2)], color.stroke_width(4)),
                PathElement::new(vec![(x, q3), (x, hi)], color.stroke_width(2)),
                PathElement::new(vec![(x, q1), (x, lo)], color.stroke_width(2)),
                PathElement::new(
                    vec![(x - w / 2.0, hi), (x + w / 2.0, hi)],
                    color.stroke_width(2),
                ),
                PathElement::new(
                    vec![(x - w / 2.0, lo), (x + w / 2.0, lo)],
                    color.stroke_width(2),
                ),
            ])?;
            // Dots beside the box, spread so equal values stay visible.
            let n = values.len();
            chart.draw_series(values.iter().enumerate().map(|(k, v)| {
                let dx = 0.33 + 0.08 * (k as f64 / n.max(2) as f64 - 0.5);
                Circle::new((x + dx, *v), 5, BLACK.mix(0.75).filled())
            }))?;
            chart.draw_series([EmptyElement::at((x, mean))
                + Polygon::new(vec![(0, -9), (9, 0), (0, 9), (-9, 0)], BLACK.filled())])?;
            let (px, _) = chart.backend_coord(&(x, y0));
            root.draw(&Text::new(
                format!("{label} (n = {n})"),
                (px, root.dim_in_pixel().1 as i32 - 62),
                TextStyle::from((FAMILY, AXIS_PX).into_font())
                    .pos(Pos::new(HPos::Center, VPos::Top)),
            ))?;
            let (bx, py) = chart.backend_coord(&(x - w, mean));
            root.draw(&Text::new(
                format!("{} {}", labels(lang).mean, fixed(lang, mean, 3)),
                (bx - 12, py),
                TextStyle::from((FAMILY, LEGEND_PX).into_font())
                    .pos(Pos::new(HPos::Right, VPos::Center)),
            ))?;
        }
        Ok(())
    })
}

/// Energy per cycle \[J in, kJ drawn\] as grouped bars: the hydraulic work of the lift, the
/// energy stored in the accumulator when lowering and the energy it returned on the lift.
pub fn energy_per_cycle(cycles: &[CycleEnergy], lang: Lang) -> Result<Vec<u8>> {
    let what = "energy per cycle";
    let tx = &labels(lang).figures;
    if cycles.is_empty() {
        return Err(Error::Input {
            what,
            detail: "no cycles".into(),
        });
    }
    let bars = |c: &CycleEnergy| [c.lift_j, c.stored_j, c.returned_j];
    if let Some(c) = cycles
        .iter()
        .find(|c| bars(c).iter().any(|v| !v.is_finite()))
    {
        return Err(Error::Input {
            what,
            detail: format!("cycle {} has a non-finite energy: {c:?}", c.cycle),
        });
    }
    let max_kj = cycles.iter().flat_map(bars).fold(0.0f64, f64::max) / 1e3;
    let min_kj = cycles.iter().flat_map(bars).fold(0.0f64, f64::min) / 1e3;
    let span = (max_kj - min_kj).max(1e-9);
    let names = [tx.lift_energy, tx.stored_energy, tx.returned_energy];
    let colors = [GREY, ORANGE, GREEN];
    let n = cycles.len();
    render(what, SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(tx.energy_title, (FAMILY, TITLE_PX))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d(
                0.4f64..n as f64 + 0.6,
                (min_kj - 0.02 * span).min(0.0)..max_kj + 0.25 * span,
            )?;
        let ticks = n.min(20);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(ticks)
            .x_label_formatter(&|v| {
                if (v - v.round()).abs() < 1e-6 && *v >= 1.0 {
                    cycles
                        .get(v.round() as usize - 1)
                        .map(|c| c.cycle.to_string())
                        .unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_desc(labels(lang).cycle)
            .y_desc(tx.energy_kj)
            .axis_desc_style((FAMILY, AXIS_PX))
            .label_style((FAMILY, TICK_PX))
            .y_label_formatter(&|v| fixed(lang, *v, 1))
            .draw()?;
        let w = 0.8 / 3.0;
        for (k, (name, color)) in names.iter().zip(colors).enumerate() {
            chart
                .draw_series(cycles.iter().enumerate().map(|(i, c)| {
                    let x0 = i as f64 + 1.0 - 0.4 + k as f64 * w;
                    Rectangle::new(
                        [(x0, 0.0), (x0 + w * 0.92, bars(c)[k] / 1e3)],
                        color.filled(),
                    )
                }))?
                .label(*name)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 7), (x + 18, y + 7)], color.filled())
                });
        }
        legend(&mut chart, LegendAt::UpperRight)?;
        Ok(())
    })
}
