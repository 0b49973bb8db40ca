//! The least-squares problem the fit hands to Levenberg-Marquardt: the unknowns in their
//! transformed coordinates (theta), the samples that enter the residuals and their weights,
//! the weighted residuals of every cycle and their Jacobian by central differences.

// `!(x > y)` is meant: a NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::cell::{Cell, RefCell};

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::scenario::{self, InitialState, Load, Output, RunOptions, SolverChoice};
use crate::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA};

use super::reduced::{Block, Reduced, reduce, reduced_rows};
use super::{FitCycle, FitProgress, MPA};

/// A free parameter with its bounds.
#[derive(Debug, Clone)]
pub(super) struct Free {
    pub(super) key: String,
    pub(super) lo: f64,
    pub(super) hi: f64,
}

impl Free {
    pub(super) fn value(&self, theta: f64) -> f64 {
        self.lo + (self.hi - self.lo) / (1.0 + (-theta).exp())
    }
    pub(super) fn dvalue(&self, theta: f64) -> f64 {
        let s = 1.0 / (1.0 + (-theta).exp());
        (self.hi - self.lo) * s * (1.0 - s)
    }
    pub(super) fn theta(&self, x: f64) -> f64 {
        // Keep the start strictly inside the bounds, where the transform is invertible.
        let s = ((x - self.lo) / (self.hi - self.lo)).clamp(1e-6, 1.0 - 1e-6);
        (s / (1.0 - s)).ln()
    }
}

/// Which samples of a cycle enter the residuals.
#[derive(Debug, Clone)]
pub(super) struct Selected {
    pub(super) times: Vec<f64>,
    /// (index into times, measured MPa, channel 0 piston / 1 accumulator).
    pub(super) points: Vec<(usize, f64, usize)>,
}

/// What the residuals depend on (shared by the parallel simulations).
pub(super) struct Core<'a> {
    pub(super) base: &'a Params,
    pub(super) cycles: &'a [FitCycle],
    pub(super) selected: Vec<Selected>,
    pub(super) free: Vec<Free>,
    pub(super) sigma: [f64; 2],
    pub(super) solver: SolverChoice,
    /// Start-value offsets after the loads: (cycle, 0 = p \[MPa\] / 1 = P_A \[MPa\] / 2 = phi'
    /// \[rad/s\] / 3 = phi \[rad\]); the last unknown is the valve delay \[s\].
    pub(super) starts: Vec<(usize, usize)>,
}

/// The weighted residuals of every cycle at a theta.
pub(super) type Evaluated = (DVector<f64>, Vec<Vec<f64>>);

/// The least-squares problem handed to the LM solver.
pub(super) struct Problem<'a> {
    pub(super) core: Core<'a>,
    pub(super) theta: DVector<f64>,
    /// Residual norm returned for a point where a simulation fails (LM then shrinks the step).
    pub(super) penalty: f64,
    pub(super) iterations: Cell<usize>,
    pub(super) evaluations: Cell<usize>,
    pub(super) simulations: Cell<usize>,
    /// The last two residual evaluations.
    pub(super) seen: RefCell<Vec<Evaluated>>,
    /// The last Jacobian (theta, blocks).
    pub(super) last_jacobian: RefCell<Option<(DVector<f64>, Vec<Block>)>>,
    pub(super) last_error: RefCell<Option<Error>>,
    pub(super) progress: RefCell<&'a mut dyn FnMut(&FitProgress)>,
}

impl Core<'_> {
    fn n_free(&self) -> usize {
        self.free.len()
    }

    fn params_at(&self, theta: &DVector<f64>) -> Result<Params> {
        let mut p = self.base.clone();
        for (j, f) in self.free.iter().enumerate() {
            p.set(&f.key, f.value(theta[j]))?;
        }
        Ok(p)
    }

    fn load_at(&self, theta: &DVector<f64>, c: usize) -> f64 {
        theta[self.n_free() + c].exp()
    }

    /// Index of the valve delay in theta (the last unknown).
    fn delay_index(&self) -> usize {
        self.n_free() + self.cycles.len() + self.starts.len()
    }

    /// The cycle an unknown belongs to (`None` for one that moves every cycle: a free
    /// parameter or the valve delay).
    fn cycle_of(&self, k: usize) -> Option<usize> {
        let (nf, nc) = (self.n_free(), self.cycles.len());
        if k < nf || k >= self.delay_index() {
            None
        } else if k < nf + nc {
            Some(k - nf)
        } else {
            Some(self.starts[k - nf - nc].0)
        }
    }

    /// Initial state of cycle `c` at `theta` (measured start values + fitted offsets).
    pub(super) fn initial_at(&self, theta: &DVector<f64>, c: usize) -> InitialState {
        let mut init = InitialState {
            load: Load::Mass(self.load_at(theta, c)),
            ..self.cycles[c].initial
        };
        let base = self.n_free() + self.cycles.len();
        for (e, &(cc, ch)) in self.starts.iter().enumerate() {
            if cc == c {
                let d = theta[base + e];
                match ch {
                    0 => init.p_pa += d * MPA,
                    1 => init.p_accumulator_pa += d * MPA,
                    2 => init.omega_rad_s += d,
                    _ => init.phi_rad += d,
                }
            }
        }
        init
    }

    /// Weighted residuals of cycle `c` at `theta`.
    fn cycle_residuals(&self, params: &Params, theta: &DVector<f64>, c: usize) -> Result<Vec<f64>> {
        let cycle = &self.cycles[c];
        let sel = &self.selected[c];
        let initial = self.initial_at(theta, c);
        let delay = theta[self.delay_index()];
        let valve: Vec<(f64, f64)> = cycle.valve.iter().map(|&(t, u)| (t + delay, u)).collect();
        // The residuals need the two pressures only: no flows, no energy integrals.
        let run = scenario::simulate_inputs_at(
            params,
            &initial,
            &valve,
            &sel.times,
            &RunOptions::new(cycle.accumulator)
                .solver(self.solver)
                .output(Output::StatesWithoutEnergies),
        )
        .map_err(|e| Error::FitCycle {
            label: cycle.label.clone(),
            source: Box::new(e),
        })?;
        let sim = [
            run.trace.column(P_PISTON_MPA).unwrap_or(&[]),
            run.trace.column(P_ACCUMULATOR_MPA).unwrap_or(&[]),
        ];
        sel.points
            .iter()
            .map(|&(i, meas, ch)| {
                sim[ch]
                    .get(i)
                    .map(|s| (s - meas) / self.sigma[ch])
                    .ok_or_else(|| {
                        Error::Fit(format!(
                            "{}: the simulation stopped before {} s",
                            cycle.label, sel.times[i]
                        ))
                    })
            })
            .collect()
    }

    fn all_residuals(&self, theta: &DVector<f64>) -> Result<Vec<Vec<f64>>> {
        let params = self.params_at(theta)?;
        (0..self.cycles.len())
            .into_par_iter()
            .map(|c| self.cycle_residuals(&params, theta, c))
            .collect()
    }

    pub(super) fn residual_len(&self) -> usize {
        self.selected.iter().map(|s| s.points.len()).sum()
    }

    /// The unknowns that move cycle `c`, increasing: the free parameters, its load and
    /// start values, the valve delay.
    fn columns_of(&self, c: usize) -> Vec<usize> {
        (0..=self.delay_index())
            .filter(|&k| self.cycle_of(k).is_none_or(|cc| cc == c))
            .collect()
    }

    /// Length of the residual vector LM is handed ([`reduced`](super::reduced)): the rows
    /// the cycles' blocks keep, and one.
    pub(super) fn reduced_len(&self) -> usize {
        (0..self.cycles.len())
            .map(|c| reduced_rows(self.selected[c].points.len(), self.columns_of(c).len()))
            .sum::<usize>()
            + 1
    }

    /// Jacobian of the weighted residuals in theta by central differences, a block per
    /// cycle with the columns of the unknowns that move it (the others are zero).
    fn jacobian_blocks(&self, theta: &DVector<f64>) -> Result<Vec<Block>> {
        let nf = self.n_free();
        let nc = self.cycles.len();
        let n_par = self.delay_index() + 1;
        // (column, cycle) pairs: a free parameter or the valve delay moves every cycle, a
        // load or a start pressure only its own.
        let mut tasks: Vec<(usize, usize)> = Vec::new();
        for k in 0..n_par {
            match self.cycle_of(k) {
                Some(c) => tasks.push((k, c)),
                None => tasks.extend((0..nc).map(|c| (k, c))),
            }
        }
        // theta units: logistic (free), ln kg (load), MPa, rad/s, rad (start values), s
        // (delay).
        let step = |j: usize| if j < nf { 1e-3 } else { 1e-4 };
        let columns: Vec<(usize, usize, Vec<f64>)> = tasks
            .par_iter()
            .map(|&(j, c)| {
                let h = step(j);
                let mut plus = theta.clone();
                plus[j] += h;
                let mut minus = theta.clone();
                minus[j] -= h;
                let rp = self.cycle_residuals(&self.params_at(&plus)?, &plus, c)?;
                let rm = self.cycle_residuals(&self.params_at(&minus)?, &minus, c)?;
                let d: Vec<f64> = rp
                    .iter()
                    .zip(&rm)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect();
                Ok((j, c, d))
            })
            .collect::<Result<_>>()?;
        let mut blocks: Vec<Block> = (0..nc)
            .map(|c| {
                let cols = self.columns_of(c);
                Block {
                    values: DMatrix::zeros(self.selected[c].points.len(), cols.len()),
                    columns: cols,
                }
            })
            .collect();
        for (j, c, d) in columns {
            let b = &mut blocks[c];
            let at = b.columns.iter().position(|&k| k == j).unwrap_or(0);
            b.values.column_mut(at).copy_from_slice(&d);
        }
        Ok(blocks)
    }
}

impl Problem<'_> {
    /// The weighted residuals of every cycle at `theta` (the last two evaluations are
    /// kept: LM asks again for the point it accepted, the fit for its optimum).
    pub(super) fn all_residuals(&self, theta: &DVector<f64>) -> Result<Vec<Vec<f64>>> {
        if let Some((_, r)) = self.seen.borrow().iter().find(|(t, _)| t == theta) {
            return Ok(r.clone());
        }
        self.simulations
            .set(self.simulations.get() + self.core.cycles.len());
        let r = self.core.all_residuals(theta)?;
        let mut seen = self.seen.borrow_mut();
        if seen.len() == 2 {
            seen.remove(0);
        }
        seen.push((theta.clone(), r.clone()));
        Ok(r)
    }

    /// The Jacobian's blocks at `theta` (the last one is kept: the fit asks again at
    /// LM's last point).
    pub(super) fn jacobian_blocks(&self, theta: &DVector<f64>) -> Result<Vec<Block>> {
        if let Some((t, b)) = &*self.last_jacobian.borrow()
            && t == theta
        {
            return Ok(b.clone());
        }
        let n = self.core.cycles.len();
        let own = n + self.core.starts.len();
        self.simulations
            .set(self.simulations.get() + 2 * (n * (self.core.free.len() + 1) + own));
        let blocks = self.core.jacobian_blocks(theta)?;
        *self.last_jacobian.borrow_mut() = Some((theta.clone(), blocks.clone()));
        Ok(blocks)
    }

    /// The reduced problem at `theta` ([`reduce`]): S with S^T S = J^T J, v with |v| = |r|.
    pub(super) fn reduced(&self, theta: &DVector<f64>) -> Result<Reduced> {
        let blocks = self.jacobian_blocks(theta)?;
        let r = self.all_residuals(theta)?;
        Ok(reduce(&blocks, &r, theta.len()))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.theta.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.evaluations.set(self.evaluations.get() + 1);
        let m = self.core.residual_len();
        // LM sees |r| e_1 (see `reduced`); a trial point where the model fails gets a large
        // norm, which makes LM reject the step and shrink its trust region.
        let norm = match self.all_residuals(&self.theta) {
            Ok(r) => r.iter().flatten().map(|x| x * x).sum::<f64>().sqrt(),
            Err(e) => {
                *self.last_error.borrow_mut() = Some(e);
                self.penalty
            }
        };
        let mut r = DVector::zeros(self.core.reduced_len());
        r[0] = norm;
        let rms = norm / (m as f64).sqrt();
        let p = FitProgress {
            iterations: self.iterations.get(),
            evaluations: self.evaluations.get(),
            rms,
        };
        (self.progress.borrow_mut())(&p);
        Some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.iterations.set(self.iterations.get() + 1);
        match self.reduced(&self.theta) {
            Ok(red) => Some(red.rotated()),
            Err(e) => {
                *self.last_error.borrow_mut() = Some(e);
                None
            }
        }
    }
}

/// Robust noise of a sampled signal: 1.4826 median |x_{i+1} - 2 x_i + x_{i-1}| / sqrt 6
/// (the MAD of white noise seen through second differences, whose variance is 6 sigma^2;
/// a linear trend cancels and slow curvature barely moves it).
pub fn noise_sigma(values: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = values
        .windows(3)
        .filter(|w| w.iter().all(|x| x.is_finite()))
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.4826 * *m / 6f64.sqrt())
}

/// Samples of every cycle that enter the residuals, at most `max_rate_hz`.
pub(super) fn select(cycles: &[FitCycle], max_rate_hz: f64) -> Vec<Selected> {
    cycles
        .iter()
        .map(|c| {
            let n = c.t_s.len();
            let span = c.t_s[n - 1] - c.t_s[0];
            let dt = if n > 1 { span / (n - 1) as f64 } else { 1.0 };
            let stride = ((1.0 / max_rate_hz) / dt).floor().max(1.0) as usize;
            let mut times = Vec::new();
            let mut points = Vec::new();
            for i in (0..n).step_by(stride) {
                let k = times.len();
                let mut any = false;
                if c.p_piston_mpa[i].is_finite() {
                    points.push((k, c.p_piston_mpa[i], 0));
                    any = true;
                }
                if let Some(pa) = &c.p_accumulator_mpa
                    && pa[i].is_finite()
                {
                    points.push((k, pa[i], 1));
                    any = true;
                }
                if any {
                    times.push(c.t_s[i]);
                }
            }
            // Channel-major order inside a cycle is not needed: residual k is points[k].
            Selected { times, points }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_of_a_ramp_with_alternating_noise() {
        // x_i = 0.001 i + 0.02 (-1)^i: every second difference is -+0.08 (the ramp
        // cancels), so sigma = 1.4826 * 0.08 / sqrt 6 = 0.048422.
        let x: Vec<f64> = (0..100)
            .map(|i| 0.001 * i as f64 + if i % 2 == 0 { 0.02 } else { -0.02 })
            .collect();
        let s = noise_sigma(&x).expect("values");
        assert!((s - 0.048_422).abs() < 1e-6, "{s}");
    }

    #[test]
    fn logistic_transform_round_trips_inside_the_bounds() {
        let f = Free {
            key: "x".into(),
            lo: 5e8,
            hi: 1.7e9,
        };
        let th = f.theta(1.0e9);
        assert!((f.value(th) - 1.0e9).abs() < 1e-3);
        let h = 1e-6;
        let d = (f.value(th + h) - f.value(th - h)) / (2.0 * h);
        assert!((d / f.dvalue(th) - 1.0).abs() < 1e-6);
    }
}
