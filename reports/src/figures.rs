//! One function per figure: plain data in (engineering units, as in the trace schema:
//! seconds, radians, MPa, litres, joules), PNG bytes out.
//!
//! Every function validates its input (equal lengths, at least one finite point) and returns
//! [`Error::Input`] with the lengths or values it found instead of drawing an empty chart.
//! Non-finite samples (gaps in a recording) break a line rather than being joined across.

use plotters::coord::Shift;
use plotters::element::{Circle, PathElement, Rectangle, Text, TriangleMarker};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::font::{self, FAMILY};
use crate::i18n::{num, text};
use crate::{Error, Lang, Result};
use hydrobench_model::trace::Trace;

type DrawResult<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Size of single-panel figures \[px\].
const SIZE: (u32, u32) = (1200, 720);
/// Size of the two-panel design-sweep figure \[px\].
const SWEEP_SIZE: (u32, u32) = (1600, 720);

const TITLE_PX: u32 = 30;
const AXIS_PX: u32 = 22;
const TICK_PX: u32 = 18;
const LEGEND_PX: u32 = 18;

const RED: RGBColor = RGBColor(200, 40, 40);
const BLUE: RGBColor = RGBColor(30, 90, 200);
const GREEN: RGBColor = RGBColor(20, 140, 60);
const ORANGE: RGBColor = RGBColor(230, 130, 0);
const GREY: RGBColor = RGBColor(110, 110, 110);
/// Line colours for series without a fixed meaning (sweep lines), in order.
const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, ORANGE, RGBColor(130, 60, 170), GREY];

/// A curve: `y` sampled at `x`, both the same length.
#[derive(Debug, Clone, Copy)]
pub struct Xy<'a> {
    /// Abscissae (usually time \[s\]).
    pub x: &'a [f64],
    /// Ordinates (in the unit of the figure's y axis).
    pub y: &'a [f64],
}

impl<'a> Xy<'a> {
    /// A curve from two slices (lengths are checked by the figure that draws it).
    pub fn new(x: &'a [f64], y: &'a [f64]) -> Self {
        Xy { x, y }
    }

    /// The column `column` of `trace` over its time column.
    pub fn from_trace(trace: &'a Trace, column: &str) -> Result<Self> {
        let y = trace.column(column).ok_or_else(|| Error::Input {
            what: "trace curve",
            detail: format!(
                "no column {column:?}; the trace has {:?}",
                trace.columns().map(|(n, _)| n).collect::<Vec<_>>()
            ),
        })?;
        Ok(Xy { x: trace.t_s(), y })
    }
}

/// What the stand does during a phase of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhaseKind {
    /// Lifting the load (valve open to lift).
    Lift,
    /// Lowering the load (recuperation cylinder charges the accumulator).
    Lower,
    /// Holding (valve closed).
    Hold,
}

/// A phase of a cycle: `[t_start_s, t_end_s]` of kind `kind`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Start \[s\].
    pub t_start_s: f64,
    /// End \[s\].
    pub t_end_s: f64,
    /// Lift, lower or hold.
    pub kind: PhaseKind,
}

/// A marked peak: the value `p_mpa` \[MPa\] at time `t_s` \[s\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Time of the peak \[s\].
    pub t_s: f64,
    /// Pressure at the peak \[MPa\].
    pub p_mpa: f64,
}

/// One recorded (or simulated) run for [`run_pressures`].
#[derive(Debug, Clone, Copy)]
pub struct RunPlot<'a> {
    /// Run name shown in the title (a file name, for instance). Drawn as pixels, not markup.
    pub name: &'a str,
    /// Time \[s\].
    pub t_s: &'a [f64],
    /// Piston-side line pressure p \[MPa\], same length as `t_s`.
    pub p_piston_mpa: &'a [f64],
    /// Accumulator pressure P_A \[MPa\], same length as `t_s`, if recorded.
    pub p_accumulator_mpa: Option<&'a [f64]>,
    /// Cycle phases to shade.
    pub phases: &'a [Phase],
    /// Per-cycle peaks of the piston-side pressure to mark.
    pub peaks: &'a [Peak],
}

impl<'a> RunPlot<'a> {
    /// A run from a trace of the shared schema: its [`P_PISTON_MPA`] column (required) and
    /// [`P_ACCUMULATOR_MPA`] column (if present) over [`T_S`].
    ///
    /// [`P_PISTON_MPA`]: hydrobench_model::trace::P_PISTON_MPA
    /// [`P_ACCUMULATOR_MPA`]: hydrobench_model::trace::P_ACCUMULATOR_MPA
    /// [`T_S`]: hydrobench_model::trace::T_S
    pub fn from_trace(
        name: &'a str,
        trace: &'a Trace,
        phases: &'a [Phase],
        peaks: &'a [Peak],
    ) -> Result<Self> {
        let piston = Xy::from_trace(trace, hydrobench_model::trace::P_PISTON_MPA)?;
        Ok(RunPlot {
            name,
            t_s: piston.x,
            p_piston_mpa: piston.y,
            p_accumulator_mpa: trace.column(hydrobench_model::trace::P_ACCUMULATOR_MPA),
            phases,
            peaks,
        })
    }
}

/// One point of the design sweep for [`design_sweep`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepPoint {
    /// Accumulator volume V0 \[L\].
    pub v0_l: f64,
    /// Precharge pressure P0 \[MPa\].
    pub p0_mpa: f64,
    /// Peak piston-side pressure of the simulated cycle \[MPa\].
    pub peak_mpa: f64,
    /// Energy returned by the accumulator per cycle \[J\].
    pub recovered_j: f64,
}

/// Least-squares line `y = intercept + slope x` and its coefficient of determination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    /// Slope b.
    pub slope: f64,
    /// Intercept a.
    pub intercept: f64,
    /// R² = S_xy² / (S_xx S_yy) (Excel's RSQ).
    pub r_squared: f64,
    /// Number of pairs.
    pub n: usize,
}

/// Ordinary least squares of `y` on `x` (Excel's SLOPE, INTERCEPT, RSQ).
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LinearFit> {
    let what = "linear fit";
    check_len(what, "x", x, "y", y)?;
    let n = x.len();
    if n < 2 {
        return Err(Error::Input {
            what,
            detail: format!("needs at least 2 pairs, found {n}"),
        });
    }
    if let Some(i) = x.iter().chain(y).position(|v| !v.is_finite()) {
        return Err(Error::Input {
            what,
            detail: format!("value {} is not finite", i % n),
        });
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxx += (a - mx) * (a - mx);
        sxy += (a - mx) * (b - my);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 {
        return Err(Error::Input {
            what,
            detail: format!("all {n} x values equal {mx}: the slope is undefined"),
        });
    }
    let slope = sxy / sxx;
    let r_squared = if syy == 0.0 {
        1.0
    } else {
        sxy * sxy / (sxx * syy)
    };
    Ok(LinearFit {
        slope,
        intercept: my - slope * mx,
        r_squared,
        n,
    })
}

// ----------------------------------------------------------------------------------------
// Model figures (paper, Figs. 3-5)

/// The paper's Fig. 3: sin β of the boom cylinder against the boom angle φ \[rad\] (eq. 3).
pub fn sin_beta_vs_phi(phi_rad: &[f64], sin_beta: &[f64], lang: Lang) -> Result<Vec<u8>> {
    let tx = text(lang);
    let chart = LineChart {
        what: "sin β vs φ",
        title: tx.fig3_title.to_owned(),
        x_desc: tx.phi_rad,
        y_desc: tx.sin_beta,
        lines: vec![Line::new(Xy::new(phi_rad, sin_beta), "sin β", BLUE)],
        legend: None,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}

/// The paper's Fig. 4: boom angle φ \[rad\] over time \[s\].
pub fn phi_vs_time(t_s: &[f64], phi_rad: &[f64], lang: Lang) -> Result<Vec<u8>> {
    let tx = text(lang);
    let chart = LineChart {
        what: "φ(t)",
        title: tx.fig4_title.to_owned(),
        x_desc: tx.time_s,
        y_desc: tx.phi_rad,
        lines: vec![Line::new(Xy::new(t_s, phi_rad), "φ", BLUE)],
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
    let tx = text(lang);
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
        y_desc: tx.pressure_mpa,
        lines,
        ..LineChart::default()
    };
    chart.render(SIZE, lang)
}

// ----------------------------------------------------------------------------------------
// Recording figures

/// Pressure traces of one run: piston side and accumulator \[MPa\] over time \[s\], the cycle
/// phases shaded (lift, lower, hold) and the per-cycle peaks marked.
pub fn run_pressures(run: &RunPlot<'_>, lang: Lang) -> Result<Vec<u8>> {
    let tx = text(lang);
    let mut lines = vec![Line::new(
        Xy::new(run.t_s, run.p_piston_mpa),
        tx.piston,
        RED,
    )];
    if let Some(acc) = run.p_accumulator_mpa {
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
        y_desc: tx.pressure_mpa,
        lines,
        phases: run.phases,
        peaks: run.peaks,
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
    let what = "peak box plots";
    let tx = text(lang);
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
            .y_desc(tx.peak_mpa)
            .axis_desc_style((FAMILY, AXIS_PX))
            .label_style((FAMILY, TICK_PX))
            .y_label_formatter(&|v| num(lang, *v, 1))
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
                format!("{} {}", tx.mean, num(lang, mean, 3)),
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
pub fn energy_per_cycle(cycles: &[crate::CycleEnergy], lang: Lang) -> Result<Vec<u8>> {
    let what = "energy per cycle";
    let tx = text(lang);
    if cycles.is_empty() {
        return Err(Error::Input {
            what,
            detail: "no cycles".into(),
        });
    }
    let bars = |c: &crate::CycleEnergy| [c.lift_j, c.stored_j, c.returned_j];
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
        let labels = n.min(20);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(labels)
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
            .x_desc(tx.cycle)
            .y_desc(tx.energy_kj)
            .axis_desc_style((FAMILY, AXIS_PX))
            .label_style((FAMILY, TICK_PX))
            .y_label_formatter(&|v| num(lang, *v, 1))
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

// ----------------------------------------------------------------------------------------
// Model vs experiment

/// Model and experiment piston-side pressure \[MPa\] over time \[s\], overlaid.
pub fn model_vs_experiment(model: Xy<'_>, experiment: Xy<'_>, lang: Lang) -> Result<Vec<u8>> {
    let tx = text(lang);
    let chart = LineChart {
        what: "model vs experiment traces",
        title: tx.mve_title.to_owned(),
        x_desc: tx.time_s,
        y_desc: tx.pressure_mpa,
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

/// Per-cycle peaks, model against experiment \[MPa\], with the least-squares line
/// ([`linear_fit`]), its R² and the line model = experiment (Table 2 as a picture).
pub fn regression_scatter(
    experiment_mpa: &[f64],
    model_mpa: &[f64],
    lang: Lang,
) -> Result<Vec<u8>> {
    let what = "regression scatter";
    let tx = text(lang);
    let fit = linear_fit(experiment_mpa, model_mpa)?;
    let all: Vec<f64> = experiment_mpa.iter().chain(model_mpa).copied().collect();
    let (lo, hi) = padded(&all, false);
    let sign = if fit.intercept < 0.0 { "−" } else { "+" };
    let fit_label = format!(
        "{}: y = {} x {sign} {}, R² = {}",
        tx.regression,
        num(lang, fit.slope, 3),
        num(lang, fit.intercept.abs(), 3),
        num(lang, fit.r_squared, 3)
    );
    render(what, SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(tx.scatter_title, (FAMILY, TITLE_PX))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(lo..hi, lo..hi)?;
        mesh(&mut chart, tx.experiment_mpa, tx.model_mpa, lang)?;
        chart
            .draw_series(LineSeries::new([(lo, lo), (hi, hi)], GREY.stroke_width(2)))?
            .label(tx.identity)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], GREY.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                [lo, hi].map(|x| (x, fit.intercept + fit.slope * x)),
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
            .label(format!("{} (n = {})", tx.cycle_peaks, fit.n))
            .legend(|(x, y)| Circle::new((x + 12, y), 6, BLUE.filled()));
        legend(&mut chart, LegendAt::UpperLeft)?;
        Ok(())
    })
}

/// The design sweep: peak pressure \[MPa\] (left) and recovered energy \[kJ\] (right) over the
/// accumulator volume V0 \[L\], one line per precharge P0 \[MPa\].
pub fn design_sweep(points: &[SweepPoint], lang: Lang) -> Result<Vec<u8>> {
    let what = "design sweep";
    let tx = text(lang);
    if let Some(p) = points.iter().find(|p| {
        ![p.v0_l, p.p0_mpa, p.peak_mpa, p.recovered_j]
            .iter()
            .all(|v| v.is_finite())
    }) {
        return Err(Error::Input {
            what,
            detail: format!("non-finite sweep point {p:?}"),
        });
    }
    let mut p0s: Vec<f64> = points.iter().map(|p| p.p0_mpa).collect();
    p0s.sort_by(f64::total_cmp);
    p0s.dedup();
    let mut by_p0: Vec<(f64, Vec<SweepPoint>)> = p0s
        .iter()
        .map(|p0| {
            (
                *p0,
                points.iter().filter(|p| p.p0_mpa == *p0).copied().collect(),
            )
        })
        .collect();
    for (_, pts) in &mut by_p0 {
        pts.sort_by(|a, b| a.v0_l.total_cmp(&b.v0_l));
    }
    let v0: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.v0_l).collect())
        .collect();
    let peak: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.peak_mpa).collect())
        .collect();
    let kj: Vec<Vec<f64>> = by_p0
        .iter()
        .map(|(_, p)| p.iter().map(|p| p.recovered_j / 1e3).collect())
        .collect();
    let labels: Vec<String> = by_p0
        .iter()
        .map(|(p0, _)| format!("P0 = {} {}", num(lang, *p0, 1), tx.mpa))
        .collect();
    let left = sweep_panel(
        tx.sweep_peak_title,
        tx.v0_l,
        tx.peak_mpa,
        &v0,
        &peak,
        &labels,
    );
    let right = sweep_panel(
        tx.sweep_energy_title,
        tx.v0_l,
        tx.recovered_kj,
        &v0,
        &kj,
        &labels,
    );
    left.ranges()?;
    right.ranges()?;
    render(what, SWEEP_SIZE, |root| {
        let root = root
            .margin(12, 0, 0, 0)
            .titled(tx.sweep_title, (FAMILY, TITLE_PX))?;
        let panels = root.split_evenly((1, 2));
        left.draw(&panels[0], lang)?;
        right.draw(&panels[1], lang)?;
        Ok(())
    })
}

fn sweep_panel<'a>(
    title: &'static str,
    x_desc: &'static str,
    y_desc: &'static str,
    xs: &'a [Vec<f64>],
    ys: &'a [Vec<f64>],
    labels: &[String],
) -> LineChart<'a> {
    LineChart {
        what: "design sweep",
        title: title.to_owned(),
        x_desc,
        y_desc,
        lines: xs
            .iter()
            .zip(ys)
            .zip(labels)
            .enumerate()
            .map(|(i, ((x, y), label))| Line {
                xy: Xy::new(x, y),
                label: label.clone(),
                color: PALETTE[i % PALETTE.len()],
                width: 2,
            })
            .collect(),
        markers: true,
        title_px: AXIS_PX + 2,
        ..LineChart::default()
    }
}

// ----------------------------------------------------------------------------------------
// Shared drawing

/// Where a legend goes (inside the plot, in a corner kept free by the y range).
#[derive(Debug, Clone, Copy)]
enum LegendAt {
    UpperLeft,
    UpperRight,
}

struct Line<'a> {
    xy: Xy<'a>,
    label: String,
    color: RGBColor,
    width: u32,
}

impl<'a> Line<'a> {
    fn new(xy: Xy<'a>, label: &str, color: RGBColor) -> Self {
        Line {
            xy,
            label: label.to_owned(),
            color,
            width: 2,
        }
    }
}

/// A line chart with optional phase shading, peak markers and point markers.
struct LineChart<'a> {
    what: &'static str,
    title: String,
    title_px: u32,
    x_desc: &'static str,
    y_desc: &'static str,
    lines: Vec<Line<'a>>,
    phases: &'a [Phase],
    peaks: &'a [Peak],
    markers: bool,
    y_from_zero: bool,
    legend: Option<LegendAt>,
}

impl Default for LineChart<'_> {
    fn default() -> Self {
        LineChart {
            what: "",
            title: String::new(),
            title_px: TITLE_PX,
            x_desc: "",
            y_desc: "",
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
    fn ranges(&self) -> Result<((f64, f64), (f64, f64))> {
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
    fn legend_entries(&self) -> usize {
        let kinds = [PhaseKind::Lift, PhaseKind::Lower, PhaseKind::Hold]
            .iter()
            .filter(|k| self.phases.iter().any(|p| p.kind == **k))
            .count();
        self.lines.len() + kinds + usize::from(!self.peaks.is_empty())
    }

    /// Validates the data, then draws the chart alone on a canvas of `size`.
    fn render(&self, size: (u32, u32), lang: Lang) -> Result<Vec<u8>> {
        self.ranges()?;
        render(self.what, size, |root| self.draw(root, lang))
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, lang: Lang) -> DrawResult<()>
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
        mesh(&mut chart, self.x_desc, self.y_desc, lang)?;
        let tx = text(lang);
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

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn mesh<'a, DB: DrawingBackend + 'a>(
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
        .x_label_formatter(&|v| tick(lang, *v))
        .y_label_formatter(&|v| tick(lang, *v))
        .draw()?;
    Ok(())
}

fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, pos: LegendAt) -> DrawResult<()>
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

/// A tick label: as few decimals as the value needs (up to 3), locale separator.
fn tick(lang: Lang, v: f64) -> String {
    let decimals = (0..=3)
        .find(|d| {
            let f = 10f64.powi(*d);
            ((v * f).round() - v * f).abs() < 1e-6 * f.max(1.0)
        })
        .unwrap_or(3) as usize;
    num(lang, v, decimals)
}

/// Contiguous runs of finite points.
fn segments(xy: Xy<'_>) -> Vec<Vec<(f64, f64)>> {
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

fn check_len(what: &'static str, xn: &str, x: &[f64], yn: &str, y: &[f64]) -> Result<()> {
    if x.len() != y.len() {
        return Err(Error::Input {
            what,
            detail: format!("{xn} has {} values but {yn} has {}", x.len(), y.len()),
        });
    }
    Ok(())
}

fn finite_sorted(what: &'static str, name: &str, v: &[f64]) -> Result<Vec<f64>> {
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
fn quantile_inc(sorted: &[f64], q: f64) -> f64 {
    let pos = (sorted.len() - 1) as f64 * q;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + frac * (next - sorted[i]),
        None => sorted[i],
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        })
}

/// Range of `v` with 5 % padding (or from zero), never empty.
fn padded(v: &[f64], from_zero: bool) -> (f64, f64) {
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
fn render(
    what: &'static str,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult<()>,
) -> Result<Vec<u8>> {
    font::ensure_registered().map_err(|d| Error::Draw {
        what,
        detail: d.to_owned(),
    })?;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let drawn = root
            .fill(&WHITE)
            .map_err(|e| -> Box<dyn std::error::Error> { Box::new(e) })
            .and_then(|()| draw(&root))
            .and_then(|()| root.present().map_err(|e| e.into()));
        drawn.map_err(|e| Error::Draw {
            what,
            detail: e.to_string(),
        })?;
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
        // Table 1 "with accumulator" peaks, sorted (reports/tests/data/table1-peaks.csv).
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
    fn linear_fit_matches_hand_arithmetic() {
        // x = 1..4, y = 2,4,5,8: mean x 2.5, mean y 4.75, Sxx = 5, Sxy = 9.5, Syy = 18.75,
        // slope 1.9, intercept 4.75 - 1.9 * 2.5 = 0, R² = 9.5² / (5 * 18.75) = 0.962666...
        let f = linear_fit(&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.0, 5.0, 8.0]).expect("fit");
        assert!((f.slope - 1.9).abs() < 1e-12);
        assert!(f.intercept.abs() < 1e-12);
        assert!((f.r_squared - 90.25 / 93.75).abs() < 1e-12);
    }

    #[test]
    fn gaps_split_lines() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        let s = segments(Xy::new(&x, &y));
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn russian_ticks_use_decimal_comma() {
        assert_eq!(tick(Lang::Ru, 2.5), "2,5");
        assert_eq!(tick(Lang::En, 2.5), "2.5");
        assert_eq!(tick(Lang::En, 10.0), "10");
    }
}
