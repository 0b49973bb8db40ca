//! The design's Pareto front: mean cycle peak against the accumulator's energy share, the
//! feasible designs evaluated, the front, the baseline and the chosen design.

use plotters::element::{Circle, TriangleMarker};
use plotters::prelude::*;

use super::kit::{AXIS_PX, PALETTE, SIZE, TICK_PX, TITLE_PX, render};
use crate::font::FAMILY;
use crate::i18n::labels;
use crate::{Error, Lang, Result};

/// What the Pareto figure shows (x: mean peak \[MPa\], y: energy share).
#[derive(Debug, Clone, PartialEq)]
pub struct ParetoFigure {
    /// The labels' language.
    pub lang: Lang,
    /// Feasible designs evaluated.
    pub evaluated: Vec<(f64, f64)>,
    /// The non-dominated ones.
    pub front: Vec<(f64, f64)>,
    /// The parameter file's design.
    pub baseline: (f64, f64),
    /// The chosen design.
    pub chosen: (f64, f64),
}

/// The figure as PNG bytes.
pub fn pareto_png(fig: &ParetoFigure) -> Result<Vec<u8>> {
    let what = "Pareto front";
    let all: Vec<(f64, f64)> = fig
        .evaluated
        .iter()
        .chain(&fig.front)
        .chain([&fig.baseline, &fig.chosen])
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if all.is_empty() {
        return Err(Error::Input {
            what,
            detail: "no design with finite figures".into(),
        });
    }
    let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    let pad = |lo: &mut f64, hi: &mut f64, min: f64| {
        let span = (*hi - *lo).max(min);
        *lo -= 0.08 * span;
        *hi += 0.25 * span;
    };
    pad(&mut x0, &mut x1, 0.1);
    pad(&mut y0, &mut y1, 0.01);
    let w = labels(fig.lang).design.pareto_words;
    render(what, SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(w[0], (FAMILY, TITLE_PX))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(w[1])
            .y_desc(w[2])
            .axis_desc_style((FAMILY, AXIS_PX))
            .label_style((FAMILY, TICK_PX))
            .draw()?;
        let grey = PALETTE[5];
        chart
            .draw_series(
                fig.evaluated
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 3, grey.mix(0.5).filled())),
            )?
            .label(w[3])
            .legend(move |(x, y)| Circle::new((x, y), 4, grey.filled()));
        let mut front = fig.front.clone();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        let blue = PALETTE[0];
        chart
            .draw_series(LineSeries::new(front.iter().copied(), blue.stroke_width(2)))?
            .label(w[4])
            .legend(move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], blue));
        chart.draw_series(
            front
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 5, blue.filled())),
        )?;
        let red = PALETTE[1];
        chart
            .draw_series([TriangleMarker::new(fig.baseline, 10, red.filled())])?
            .label(w[5])
            .legend(move |(x, y)| TriangleMarker::new((x, y), 7, red.filled()));
        let green = PALETTE[2];
        chart
            .draw_series([Circle::new(fig.chosen, 9, green.filled())])?
            .label(w[6])
            .legend(move |(x, y)| Circle::new((x, y), 6, green.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FAMILY, TICK_PX))
            .draw()?;
        Ok(())
    })
}
