//! The figure kit: canvas sizes, fonts and colours, a line chart with phase shading, peak
//! and point markers and a legend kept off the data, axis meshes, and the PNG encoding.
//! The figures (`model`, `recording`, `compare`, `sweep`) are built from these parts.

use plotters::coord::Shift;
use plotters::element::{Circle, PathElement, Rectangle, TriangleMarker};
use plotters::prelude::*;

use super::{Peak, Phase, PhaseKind, Xy};
use crate::font::{self, FAMILY};
use crate::i18n::labels;
use crate::number;
use crate::{Error, Lang, Result};

/// What drawing returns: plotters' errors, boxed (they carry the backend's type).
pub(super) type DrawResult<T> = std::result::Result<T, DrawError>;
/// A boxed plotters error, kept as the source of [`Error::Draw`].
pub(super) type DrawError = Box<dyn std::error::Error + Send + Sync>;

/// Size of single-panel figures \[px\].
pub(super) const SIZE: (u32, u32) = (1200, 720);
/// Size of the two-panel design-sweep figure \[px\].
pub(super) const SWEEP_SIZE: (u32, u32) = (1600, 720);

pub(super) const TITLE_PX: u32 = 30;
pub(super) const AXIS_PX: u32 = 22;
pub(super) const TICK_PX: u32 = 18;
pub(super) const LEGEND_PX: u32 = 18;

pub(super) const RED: RGBColor = RGBColor(200, 40, 40);
pub(super) const BLUE: RGBColor = RGBColor(30, 90, 200);
pub(super) const GREEN: RGBColor = RGBColor(20, 140, 60);
pub(super) const ORANGE: RGBColor = RGBColor(230, 130, 0);
pub(super) const GREY: RGBColor = RGBColor(110, 110, 110);
/// Line colours for series without a fixed meaning (sweep lines), in order.
pub(super) const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, ORANGE, RGBColor(130, 60, 170), GREY];

/// Where a legend goes (inside the plot, in a corner kept free by the y range).
#[derive(Debug, Clone, Copy)]
pub(super) enum LegendAt {
    UpperLeft,
    UpperRight,
}

/// One curve of a [`LineChart`] with its legend label.
pub(super) struct Line<'a> {
    pub(super) xy: Xy<'a>,
    pub(super) label: String,
    pub(super) color: RGBColor,
    pub(super) width: u32,
}

impl<'a> Line<'a> {
    pub(super) fn new(xy: Xy<'a>, label: &str, color: RGBColor) -> Self {
        Line {
            xy,
            label: label.to_owned(),
            color,
            width: 2,
        }
    }
}

/// A line chart with optional phase shading, peak markers and point markers.
pub(super) struct LineChart<'a> {
    pub(super) what: &'static str,
    pub(super) title: String,
    pub(super) title_px: u32,
    pub(super) x_desc: &'static str,
    pub(super) y_desc: String,
    pub(super) lines: Vec<Line<'a>>,
    pub(super) phases: &'a [Phase],
    pub(super) peaks: &'a [Peak],
    pub(super) markers: bool,
    pub(super) y_from_zero: bool,
    pub(super) legend: Option<LegendAt>,
}

impl Default for LineChart<'_> {
    fn default() -> Self {
        LineChart {
            what: "",
            title: String::new(),
            title_px: TITLE_PX,
            x_desc: "",
            y_desc: String::new(),
            lines: Vec::new(),
            phases: &[],
            peaks: &[],
            markers: false,
            y_from_zero: false,
            legend: Some(LegendAt::UpperRight),
        }
    }
}

impl LineChart<'_> {
    /// Checks the data; the ranges (x, y) to draw.
    pub(super) fn ranges(&self) -> Result<((f64, f64), (f64, f64))> {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for l in &self.lines {
            check_len(self.what, "x", l.xy.x, &l.label, l.xy.y)?;
            for (x, y) in l.xy.x.iter().zip(l.xy.y) {
                if x.is_finite() && y.is_finite() {
                    xs.push(*x);
                    ys.push(*y);
                }
            }
        }
        if xs.is_empty() {
            return Err(Error::Input {
                what: self.what,
                detail: format!(
                    "no finite point in {} curve(s) of lengths {:?}",
                    self.lines.len(),
                    self.lines.iter().map(|l| l.xy.x.len()).collect::<Vec<_>>()
                ),
            });
        }
        ys.extend(self.peaks.iter().map(|p| p.p_mpa).filter(|v| v.is_finite()));
        let (x0, x1) = min_max(&xs);
        let x = if x0 == x1 {
            (x0 - 0.5, x1 + 0.5)
        } else {
            (x0, x1)
        };
        // Markers are drawn whole: pad x so the end points are not cut by the axes.
        let x = if self.markers {
            let pad = 0.04 * (x.1 - x.0);
            (x.0 - pad, x.1 + pad)
        } else {
            x
        };
        Ok((x, padded(&ys, self.y_from_zero)))
    }

    /// Legend entries: lines, shaded phase kinds present, peaks.
    pub(super) fn legend_entries(&self) -> usize {
        let kinds = [PhaseKind::Lift, PhaseKind::Lower, PhaseKind::Hold]
            .iter()
            .filter(|k| self.phases.iter().any(|p| p.kind == **k))
            .count();
        self.lines.len() + kinds + usize::from(!self.peaks.is_empty())
    }

    /// Validates the data, then draws the chart alone on a canvas of `size`.
    pub(super) fn render(&self, size: (u32, u32), lang: Lang) -> Result<Vec<u8>> {
        self.ranges()?;
        render(self.what, size, |root| self.draw(root, lang))
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        lang: Lang,
    ) -> DrawResult<()>
    where
        DB::ErrorType: 'static,
    {
        let ((x0, x1), (y0, y1)) = self.ranges()?;
        // Head room above the data, as tall as the legend box, so the legend covers no data:
        // the plot is the area less margins (2 x 20), caption and x label area (70).
        let y1 = if self.legend.is_some() {
            let plot_px = area.dim_in_pixel().1 as f64 - 40.0 - 1.6 * self.title_px as f64 - 70.0;
            let legend_px =
                (self.legend_entries() as f64 * (LEGEND_PX as f64 + 6.0) + 36.0).min(0.6 * plot_px);
            y1 + (y1 - y0) * legend_px / (plot_px - legend_px)
        } else {
            y1
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FAMILY, self.title_px))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        mesh(&mut chart, self.x_desc, &self.y_desc, lang)?;
        let tx = &labels(lang).figures;
        for (kind, label, color) in [
            (PhaseKind::Lift, tx.lift, GREEN),
            (PhaseKind::Lower, tx.lower, BLUE),
            (PhaseKind::Hold, tx.hold, GREY),
        ] {
            let spans: Vec<&Phase> = self.phases.iter().filter(|p| p.kind == kind).collect();
            if spans.is_empty() {
                continue;
            }
            let fill = color.mix(0.12).filled();
            chart
                .draw_series(spans.iter().map(|p| {
                    Rectangle::new([(p.t_start_s.max(x0), y0), (p.t_end_s.min(x1), y1)], fill)
                }))?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 7), (x + 18, y + 7)], color.mix(0.3).filled())
                });
        }
        for l in &self.lines {
            let (color, width) = (l.color, l.width);
            let mut first = true;
            for seg in segments(l.xy) {
                let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(width)))?;
                if first {
                    s.label(l.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(width + 1))
                    });
                    first = false;
                }
            }
            if self.markers {
                chart.draw_series(
                    l.xy.x
                        .iter()
                        .zip(l.xy.y)
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .map(|(x, y)| Circle::new((*x, *y), 5, color.filled())),
                )?;
            }
        }
        if !self.peaks.is_empty() {
            chart
                .draw_series(
                    self.peaks
                        .iter()
                        .filter(|p| p.t_s.is_finite() && p.p_mpa.is_finite())
                        .map(|p| TriangleMarker::new((p.t_s, p.p_mpa), 9, BLACK.filled())),
                )?
                .label(tx.peaks)
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 8, BLACK.filled()));
        }
        if let Some(pos) = self.legend {
            legend(&mut chart, pos)?;
        }
        Ok(())
    }
}

pub(super) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

pub(super) fn mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x_desc: &str,
    y_desc: &str,
    lang: Lang,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FAMILY, AXIS_PX))
        .label_style((FAMILY, TICK_PX))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| number::tick(lang, *v))
        .y_label_formatter(&|v| number::tick(lang, *v))
        .draw()?;
    Ok(())
}

pub(super) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    pos: LegendAt,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(match pos {
            LegendAt::UpperLeft => SeriesLabelPosition::UpperLeft,
            LegendAt::UpperRight => SeriesLabelPosition::UpperRight,
        })
        .label_font((FAMILY, LEGEND_PX))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.4))
        .margin(12)
        .draw()?;
    Ok(())
}

/// Contiguous runs of finite points.
pub(super) fn segments(xy: Xy<'_>) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (x, y) in xy.x.iter().zip(xy.y) {
        if x.is_finite() && y.is_finite() {
            cur.push((*x, *y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

pub(super) fn check_len(
    what: &'static str,
    xn: &str,
    x: &[f64],
    yn: &str,
    y: &[f64],
) -> Result<()> {
    if x.len() != y.len() {
        return Err(Error::Input {
            what,
            detail: format!("{xn} has {} values but {yn} has {}", x.len(), y.len()),
        });
    }
    Ok(())
}

pub(super) fn finite_sorted(what: &'static str, name: &str, v: &[f64]) -> Result<Vec<f64>> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(Error::Input {
            what,
            detail: format!("series {name}: value {i} is {}", v[i]),
        });
    }
    if v.is_empty() {
        return Err(Error::Input {
            what,
            detail: format!("series {name} is empty"),
        });
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Ok(s)
}

/// Excel QUARTILE.INC / numpy's default: linear interpolation at position (n-1) q of the
/// sorted values.
pub(super) fn quantile_inc(sorted: &[f64], q: f64) -> f64 {
    let pos = (sorted.len() - 1) as f64 * q;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

pub(super) fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        })
}

/// Range of `v` with 5 % padding (or from zero), never empty.
pub(super) fn padded(v: &[f64], from_zero: bool) -> (f64, f64) {
    let (mut lo, hi) = min_max(v);
    if from_zero {
        lo = lo.min(0.0);
    }
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    let lo = if from_zero && lo == 0.0 {
        0.0
    } else {
        lo - 0.05 * span
    };
    (lo, hi + 0.05 * span)
}

/// Draws with `draw` on a white RGB canvas of `size` and encodes it as PNG.
pub(super) fn render(
    what: &'static str,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult<()>,
) -> Result<Vec<u8>> {
    font::ensure_registered()?;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let drawn = root
            .fill(&WHITE)
            .map_err(|e| -> DrawError { Box::new(e) })
            .and_then(|()| draw(&root))
            .and_then(|()| root.present().map_err(|e| e.into()));
        drawn.map_err(|source| Error::Draw { what, source })?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|source| Error::Png { what, source })?;
        writer
            .write_image_data(&rgb)
            .map_err(|source| Error::Png { what, source })?;
        writer
            .finish()
            .map_err(|source| Error::Png { what, source })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_match_excel_quartile_inc() {
        // Table 1 "with accumulator" peaks, sorted (tests/data/table1-peaks.csv).
        // Q1 at position 10 * 0.25 = 2.5: 9.875 + 0.5 * (9.916 - 9.875) = 9.8955;
        // median at 5: 10.235; Q3 at 7.5: 10.377 + 0.5 * (11.659 - 10.377) = 11.018.
        let v = [
            8.742, 9.823, 9.875, 9.916, 9.953, 10.235, 10.266, 10.377, 11.659, 11.977, 12.241,
        ];
        assert!((quantile_inc(&v, 0.25) - 9.8955).abs() < 1e-12);
        assert!((quantile_inc(&v, 0.5) - 10.235).abs() < 1e-12);
        assert!((quantile_inc(&v, 0.75) - 11.018).abs() < 1e-12);
    }

    #[test]
    fn gaps_split_lines() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        let s = segments(Xy::new(&x, &y));
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
