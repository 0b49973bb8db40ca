//! Model vs experiment: the overlaid traces and the peaks' scatter with Table 2's line.

use plotters::element::{Circle, PathElement};
use plotters::prelude::*;

use super::Xy;
use super::kit::{
    BLUE, GREY, LegendAt, Line, LineChart, RED, SIZE, TITLE_PX, check_len, legend, mesh, padded,
    render,
};
use crate::font::FAMILY;
use crate::i18n::labels;
use crate::number::fixed;
use crate::units::PressureUnit;
use crate::{Error, Lang, Result, Table2};

/// `y` (MPa) in `unit`.
fn in_unit(y: &[f64], unit: PressureUnit) -> Vec<f64> {
    y.iter().map(|v| unit.from_mpa(*v)).collect()
}

/// Model and experiment piston-side pressure \[MPa\] over time \[s\], overlaid.
pub fn model_vs_experiment(model: Xy<'_>, experiment: Xy<'_>, lang: Lang) -> Result<Vec<u8>> {
    model_vs_experiment_in(model, experiment, lang, PressureUnit::MPa)
}

/// [`model_vs_experiment`] (pressures given in MPa) drawn in `unit`.
pub fn model_vs_experiment_in(
    model: Xy<'_>,
    experiment: Xy<'_>,
    lang: Lang,
    unit: PressureUnit,
) -> Result<Vec<u8>> {
    let tx = &labels(lang).figures;
    let (my, ey) = (in_unit(model.y, unit), in_unit(experiment.y, unit));
    let (model, experiment) = (Xy::new(model.x, &my), Xy::new(experiment.x, &ey));
    let chart = LineChart {
        what: "model vs experiment traces",
        title: tx.mve_title.to_owned(),
        x_desc: tx.time_s,
        y_desc: unit.relabel(tx.pressure_mpa, lang),
        lines: vec![
            // Wide and light underneath, so the model drawn on top stays visible.
            Line {
                width: 5,
                ..Line::new(experiment, tx.experiment, RGBColor(160, 160, 160))
            },
            Line::new(model, tx.model, BLUE),
        ],
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}

/// Model against experiment \[MPa\] at every compared sample, with the regression line of Table 2
/// (`table2`'s slope, intercept and R², as the statistics computed them for these pairs) and
/// the line model = experiment (Table 2 as a picture).
pub fn regression_scatter(
    experiment_mpa: &[f64],
    model_mpa: &[f64],
    table2: &Table2,
    lang: Lang,
) -> Result<Vec<u8>> {
    regression_scatter_in(experiment_mpa, model_mpa, table2, lang, PressureUnit::MPa)
}

/// [`regression_scatter`] (pressures and Table 2 in MPa) drawn in `unit`: both axes and the
/// line's intercept scale, its slope and R² do not.
pub fn regression_scatter_in(
    experiment_mpa: &[f64],
    model_mpa: &[f64],
    table2: &Table2,
    lang: Lang,
    unit: PressureUnit,
) -> Result<Vec<u8>> {
    let (experiment, model) = (in_unit(experiment_mpa, unit), in_unit(model_mpa, unit));
    let (experiment_mpa, model_mpa) = (experiment.as_slice(), model.as_slice());
    let what = "regression scatter";
    let tx = &labels(lang).figures;
    check_len(what, "experiment", experiment_mpa, "model", model_mpa)?;
    let n = experiment_mpa.len();
    if n != table2.observations {
        return Err(Error::Input {
            what,
            detail: format!(
                "{n} pairs to draw but Table 2 was computed from {}",
                table2.observations
            ),
        });
    }
    if let Some(i) = experiment_mpa
        .iter()
        .chain(model_mpa)
        .position(|v| !v.is_finite())
    {
        return Err(Error::Input {
            what,
            detail: format!("value {} is not finite", i % n),
        });
    }
    let (slope, intercept) = (table2.slope, unit.from_mpa(table2.intercept));
    if n == 0 || !(slope.is_finite() && intercept.is_finite()) {
        return Err(Error::Input {
            what,
            detail: format!("{n} pairs, line slope {slope}, intercept {intercept}"),
        });
    }
    let all: Vec<f64> = experiment_mpa.iter().chain(model_mpa).copied().collect();
    let (lo, hi) = padded(&all, false);
    let sign = if intercept < 0.0 { "−" } else { "+" };
    let fit_label = format!(
        "{}: y = {} x {sign} {}, R² = {}",
        tx.regression,
        fixed(lang, slope, 3),
        fixed(lang, intercept.abs(), 3),
        fixed(lang, table2.r_squared, 3)
    );
    render(what, SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(tx.scatter_title, (FAMILY, TITLE_PX))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(lo..hi, lo..hi)?;
        mesh(
            &mut chart,
            &unit.relabel(tx.experiment_mpa, lang),
            &unit.relabel(tx.model_mpa, lang),
            lang,
        )?;
        chart
            .draw_series(LineSeries::new([(lo, lo), (hi, hi)], GREY.stroke_width(2)))?
            .label(tx.identity)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], GREY.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                [lo, hi].map(|x| (x, intercept + slope * x)),
                RED.stroke_width(3),
            ))?
            .label(fit_label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], RED.stroke_width(3)));
        chart
            .draw_series(
                experiment_mpa
                    .iter()
                    .zip(model_mpa)
                    .map(|(x, y)| Circle::new((*x, *y), 6, BLUE.filled())),
            )?
            .label(format!("{} (n = {n})", tx.samples))
            .legend(|(x, y)| Circle::new((x + 12, y), 6, BLUE.filled()));
        legend(&mut chart, LegendAt::UpperLeft)?;
        Ok(())
    })
}
