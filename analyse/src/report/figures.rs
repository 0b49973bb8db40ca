//! The report's figures: each one a job (its caption and how to draw it from data already
//! computed), drawn together on all cores in the report's order; and the model runs the
//! paper's figures need (Fig. 3, 4, 5, the design sweep).

use hydrobench_model::figures as model_figures;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_model::sweep::{self, SweepGrid};
use hydrobench_model::trace::{P_PISTON_MPA, Trace};
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{Figure, Lang, SweepPoint, Xy, figures, labels};
use rayon::prelude::*;

use super::step;
use crate::{Error, Result};

/// How a figure is drawn (into PNG bytes).
type Draw<'a> = Box<dyn Fn() -> hydrobench_reports::Result<Vec<u8>> + Send + Sync + 'a>;

/// The figures of a report in their order, not drawn yet, and the language and pressure
/// unit they are drawn in.
pub(super) struct Jobs<'a> {
    pub(super) lang: Lang,
    pub(super) unit: PressureUnit,
    jobs: Vec<(String, Draw<'a>)>,
}

impl<'a> Jobs<'a> {
    /// No figure yet.
    pub(super) fn new(lang: Lang, unit: PressureUnit) -> Jobs<'a> {
        Jobs {
            lang,
            unit,
            jobs: Vec::new(),
        }
    }

    /// Adds a figure captioned `caption`, drawn by `draw`.
    pub(super) fn push(
        &mut self,
        caption: impl Into<String>,
        draw: impl Fn() -> hydrobench_reports::Result<Vec<u8>> + Send + Sync + 'a,
    ) {
        self.jobs.push((caption.into(), Box::new(draw)));
    }

    /// Every figure drawn, on all cores, in the order added.
    pub(super) fn draw(&self) -> Result<Vec<Figure>> {
        self.jobs
            .par_iter()
            .map(|(caption, draw)| {
                Ok(Figure {
                    caption: caption.clone(),
                    png: draw()?,
                })
            })
            .collect()
    }
}

/// What the paper's figures need from the model.
pub(super) struct ModelRuns {
    /// Fig. 3: sin(beta) over phi.
    fig3: (Vec<f64>, Vec<f64>),
    /// The paper's lift with and without the accumulator (Fig. 4, 5), or why the model
    /// cannot simulate it with these parameters.
    pub(super) lifts: std::result::Result<(Trace, Trace), String>,
    /// The design sweep's points that simulated.
    sweep: Vec<SweepPoint>,
}

/// The model runs of the paper's figures (Fig. 3, 4, 5) and the design sweep with
/// `params`. A lift the model cannot simulate (a parameter file far from the built-in one)
/// is `lifts`' reason, not an error: the report keeps everything else.
pub(super) fn model_runs(params: &Params) -> Result<ModelRuns> {
    let lift = Scenario::paper_lift().map_err(step("built-in paper-lift scenario"))?;
    let fig3 = model_figures::figure3(params, 0.0, 1.4, 200)
        .into_iter()
        .unzip();
    let mut bench = Scenario::bench_series().map_err(step("built-in bench-series scenario"))?;
    bench.cycles = bench.cycles.min(2);
    bench.loads_kg.truncate(bench.cycles);
    // A small grid around the built-in design (docs/model.md: 4-10 L, precharge 5-8 MPa).
    let grid = SweepGrid {
        v0_m3: vec![0.004, 0.006, 0.008, 0.010, 0.012],
        p0_pa: vec![5.0e6, 6.5e6, 8.0e6],
        d_ak_m: vec![params.get("d_ak").ok_or_else(|| Error::Report {
            step: "parameter d_ak".into(),
            source: "the parameter file has none".into(),
        })?],
    };
    let run = |with: bool| scenario::run(params, &lift, with, SolverChoice::default());
    let (lifts, result) = rayon::join(
        || -> std::result::Result<(Trace, Trace), String> {
            let (with, without) = rayon::join(|| run(true), || run(false));
            let reason = |e: hydrobench_model::Error| crate::with_causes(&e);
            Ok((with.map_err(reason)?.trace, without.map_err(reason)?.trace))
        },
        || sweep::sweep(params, &bench, &grid, SolverChoice::default(), &|_, _| {}),
    );
    let sweep = result
        .points
        .iter()
        .filter(|p| p.error.is_none())
        .map(|p| SweepPoint {
            v0_l: p.v0_m3 * 1e3,
            p0_mpa: p.p0_pa / 1e6,
            peak_mpa: p.peak_pressure_mpa,
            recovered_j: p.returned_kj * 1e3,
        })
        .collect();
    Ok(ModelRuns { fig3, lifts, sweep })
}

impl ModelRuns {
    /// Fig. 3, and Fig. 4, 5 and the sweep when the model ran them.
    pub(super) fn add_jobs<'a>(&'a self, jobs: &mut Jobs<'a>) {
        let (lang, unit) = (jobs.lang, jobs.unit);
        let captions = &labels(lang).captions;
        let (phi, sb) = &self.fig3;
        jobs.push(captions.fig3, move || {
            figures::sin_beta_vs_phi(phi, sb, lang)
        });
        let Ok((with, without)) = &self.lifts else {
            return;
        };
        jobs.push(captions.fig4, move || {
            let (t, phi): (Vec<f64>, Vec<f64>) = model_figures::figure4(with).into_iter().unzip();
            figures::phi_vs_time(&t, &phi, lang)
        });
        jobs.push(captions.fig5, move || {
            figures::pressure_with_without_in(
                Xy::from_trace(without, P_PISTON_MPA)?,
                Xy::from_trace(with, P_PISTON_MPA)?,
                None,
                lang,
                unit,
            )
        });
        if !self.sweep.is_empty() {
            jobs.push(captions.sweep, move || {
                figures::design_sweep(&self.sweep, lang)
            });
        }
    }
}
