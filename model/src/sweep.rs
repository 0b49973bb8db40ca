//! Design sweeps over the accumulator's V0 x P0 x d_ak, in parallel (rayon), with progress.
//!
//! Each point runs the scenario with the accumulator and records the peak pressure, the
//! energy stored (recuperated when lowering) and returned (delivered into the line when
//! lifting), the energy share and the mean lift time: the design chart the paper's purpose
//! (choosing the accumulator) asks for.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::error::Result;
use crate::params::Params;
use crate::scenario::{Output, RunOptions, Scenario, SolverChoice, run_with};

/// The grid: every combination of the three lists (SI: m^3, Pa, m).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGrid {
    /// Accumulator volumes V0 [m^3].
    pub v0_m3: Vec<f64>,
    /// Precharge pressures P0 \[Pa\].
    pub p0_pa: Vec<f64>,
    /// Throttle bores d_ak \[m\].
    pub d_ak_m: Vec<f64>,
}

impl SweepGrid {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.v0_m3.len() * self.p0_pa.len() * self.d_ak_m.len()
    }

    /// True when a list is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn points(&self) -> Vec<(f64, f64, f64)> {
        let mut v = Vec::with_capacity(self.len());
        for &v0 in &self.v0_m3 {
            for &p0 in &self.p0_pa {
                for &d in &self.d_ak_m {
                    v.push((v0, p0, d));
                }
            }
        }
        v
    }
}

/// One design point. Figures are NaN when the point failed; `error` says why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepPoint {
    /// V0 [m^3].
    pub v0_m3: f64,
    /// P0 \[Pa\].
    pub p0_pa: f64,
    /// d_ak \[m\].
    pub d_ak_m: f64,
    /// Peak piston-side pressure \[MPa\].
    pub peak_pressure_mpa: f64,
    /// Energy stored in the accumulator by the recuperation cylinder \[kJ\].
    pub stored_kj: f64,
    /// Accumulator energy delivered into the line during the lifts \[kJ\].
    pub returned_kj: f64,
    /// returned / hydraulic energy delivered to the boom cylinder during the lifts.
    pub energy_share: f64,
    /// Mean lift time \[s\].
    pub lift_time_s: f64,
    /// Why the point failed (invalid parameters, solver failure), if it did.
    pub error: Option<String>,
}

/// All points of a sweep, in grid order (V0 slowest, d_ak fastest).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepResult {
    /// The points.
    pub points: Vec<SweepPoint>,
}

impl SweepResult {
    /// The table as named columns (units in the names: L, MPa, mm, kJ, s), like a trace.
    pub fn columns(&self) -> Vec<(&'static str, Vec<f64>)> {
        let col = |f: &dyn Fn(&SweepPoint) -> f64| self.points.iter().map(f).collect::<Vec<_>>();
        vec![
            ("v0_l", col(&|p| p.v0_m3 * 1e3)),
            ("p0_mpa", col(&|p| p.p0_pa / 1e6)),
            ("d_ak_mm", col(&|p| p.d_ak_m * 1e3)),
            ("peak_pressure_mpa", col(&|p| p.peak_pressure_mpa)),
            ("stored_kj", col(&|p| p.stored_kj)),
            ("returned_kj", col(&|p| p.returned_kj)),
            ("energy_share", col(&|p| p.energy_share)),
            ("lift_time_s", col(&|p| p.lift_time_s)),
        ]
    }

    /// The points that failed.
    pub fn failures(&self) -> impl Iterator<Item = &SweepPoint> {
        self.points.iter().filter(|p| p.error.is_some())
    }
}

fn point(
    params: &Params,
    scenario: &Scenario,
    solver: SolverChoice,
    (v0, p0, d): (f64, f64, f64),
) -> SweepPoint {
    let attempt = || -> Result<SweepPoint> {
        let mut p = params.clone();
        p.set("V0", v0)?;
        p.set("P0", p0)?;
        p.set("d_ak", d)?;
        // Only the summary is kept: no per-sample flows and energies.
        let r = run_with(
            &p,
            scenario,
            &RunOptions::new(true).solver(solver).output(Output::States),
        )?
        .summary;
        Ok(SweepPoint {
            v0_m3: v0,
            p0_pa: p0,
            d_ak_m: d,
            peak_pressure_mpa: r.peak_pressure_mpa,
            stored_kj: r.energies.recuperated_kj,
            returned_kj: r.lift_energies.accumulator_kj,
            energy_share: r.accumulator_energy_share,
            lift_time_s: r.mean_lift_time_s,
            error: None,
        })
    };
    attempt().unwrap_or_else(|e| SweepPoint {
        v0_m3: v0,
        p0_pa: p0,
        d_ak_m: d,
        peak_pressure_mpa: f64::NAN,
        stored_kj: f64::NAN,
        returned_kj: f64::NAN,
        energy_share: f64::NAN,
        lift_time_s: f64::NAN,
        error: Some(e.to_string()),
    })
}

/// Runs every grid point in parallel on all cores; `progress(done, total)` is called after
/// each point (from worker threads). A failing point is recorded, not fatal.
pub fn sweep(
    params: &Params,
    scenario: &Scenario,
    grid: &SweepGrid,
    solver: SolverChoice,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> SweepResult {
    let total = grid.len();
    let done = AtomicUsize::new(0);
    let points = grid
        .points()
        .into_par_iter()
        .map(|pt| {
            let r = point(params, scenario, solver, pt);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            r
        })
        .collect();
    SweepResult { points }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_runs_every_point_and_reports_bad_ones() -> Result<()> {
        let params = Params::lv184a10()?;
        let lift = Scenario::paper_lift()?;
        // 2 x 2 x 1 points, one with P0 = 25 MPa above the 20 MPa relief setting.
        let grid = SweepGrid {
            v0_m3: vec![0.006, 0.010],
            p0_pa: vec![8e6, 2.5e7],
            d_ak_m: vec![0.004],
        };
        let calls = AtomicUsize::new(0);
        let res = sweep(
            &params,
            &lift,
            &grid,
            SolverChoice::default(),
            &|_, total| {
                assert_eq!(total, 4);
                calls.fetch_add(1, Ordering::Relaxed);
            },
        );
        assert_eq!(calls.load(Ordering::Relaxed), 4);
        assert_eq!(res.points.len(), 4);
        assert_eq!(res.failures().count(), 2, "{:?}", res.points);
        let ok = &res.points[2];
        assert_eq!((ok.v0_m3, ok.p0_pa), (0.010, 8e6));
        // The default design point reproduces the default run's peak.
        let direct = crate::scenario::run(&params, &lift, true, SolverChoice::default())?
            .summary
            .peak_pressure_mpa;
        assert!((ok.peak_pressure_mpa - direct).abs() < 1e-9);
        let cols = res.columns();
        assert_eq!(cols.len(), 8);
        assert!(cols.iter().all(|(_, c)| c.len() == 4));
        Ok(())
    }
}
