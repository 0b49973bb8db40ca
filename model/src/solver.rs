//! Two integrators for `y' = f(t, y)` with quadratures `z' = g(t, y)`:
//!
//! - [`Rosenbrock`]: an adaptive, linearly implicit (stiff) 4th-order Rosenbrock method with
//!   an embedded 3rd-order error estimate (Kaps-Rentrop form with Shampine's 1982
//!   coefficients, as in Numerical Recipes' `stiff`), the system's closed-form Jacobian
//!   ([`Ode::jacobian`]) or finite differences, stage solves with the iteration matrix's
//!   inverse (Gauss-Jordan, partial pivoting), cubic Hermite dense output and event
//!   location. The accurate reference and the default.
//! - [`paper_scheme`]: the paper's forward differences on a uniform grid (eq. 6) iterated as
//!   second-order recurrences, with divergence detection.
//!
//! Both feed every step to a sink as a [`Step`], which can be evaluated anywhere inside.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use crate::error::{Error, Result};

/// A system `y' = f(t, y)` of `N` states with `Q` quadratures `z' = g(t, y)` (integrals
/// such as energies that do not feed back into `y`).
pub trait Ode<const N: usize, const Q: usize> {
    /// Evaluates `f` into `dy` and `g` into `dz`.
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], dz: &mut [f64; Q]);

    /// True when `f` and `g` do not depend on `t` (an autonomous system, or a segment with
    /// constant inputs): the Rosenbrock step then takes the time derivatives as zero instead
    /// of differencing them, one right-hand side less per step with the same result.
    fn autonomous(&self) -> bool {
        false
    }

    /// The Jacobians and time derivatives of `f` and `g` at (`t`, `y`) in closed form, when
    /// the system has them; `None` (the default): the solver differences `rhs` instead
    /// (N + 1 evaluations). Time derivatives are taken from the right, as the forward
    /// differences are.
    fn jacobian(&self, _t: f64, _y: &[f64; N]) -> Option<Jacobian<N, Q>> {
        None
    }

    /// [`Ode::rhs`] and [`Ode::jacobian`] at one point (a system that shares work between
    /// them overrides this).
    fn rhs_and_jacobian(
        &self,
        t: f64,
        y: &[f64; N],
        dy: &mut [f64; N],
        dz: &mut [f64; Q],
    ) -> Option<Jacobian<N, Q>> {
        self.rhs(t, y, dy, dz);
        self.jacobian(t, y)
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error too large).
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Jacobian evaluations.
    pub jacobians: usize,
    /// Wall-clock time \[s\].
    pub wall_time_s: f64,
}

impl SolverStats {
    /// Adds another run's counters to these.
    pub fn add(&mut self, other: &SolverStats) {
        self.steps += other.steps;
        self.rejected += other.rejected;
        self.rhs_evals += other.rhs_evals;
        self.jacobians += other.jacobians;
        self.wall_time_s += other.wall_time_s;
    }
}

/// One accepted step with what is needed to evaluate the solution inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<const N: usize, const Q: usize> {
    /// Start time.
    pub t0: f64,
    /// End time.
    pub t1: f64,
    /// State at `t0`.
    pub y0: [f64; N],
    /// State at `t1`.
    pub y1: [f64; N],
    /// Derivative at `t0`.
    pub f0: [f64; N],
    /// Derivative at `t1`.
    pub f1: [f64; N],
    /// Quadratures at `t0`.
    pub z0: [f64; Q],
    /// Quadratures at `t1`.
    pub z1: [f64; Q],
    /// Quadrature integrands at `t0`.
    pub g0: [f64; Q],
    /// Quadrature integrands at `t1`.
    pub g1: [f64; Q],
    /// Interpolate linearly (grid methods) instead of cubic Hermite.
    pub linear: bool,
}

fn hermite(s: f64, h: f64, a: f64, b: f64, fa: f64, fb: f64) -> f64 {
    let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    let h10 = s * (1.0 - s) * (1.0 - s);
    let h01 = s * s * (3.0 - 2.0 * s);
    let h11 = s * s * (s - 1.0);
    h00 * a + h10 * h * fa + h01 * b + h11 * h * fb
}

impl<const N: usize, const Q: usize> Step<N, Q> {
    /// The step's length h and where `t` lies in it, s = (t - t0) / h in [0, 1].
    fn position(&self, t: f64) -> (f64, f64) {
        let h = self.t1 - self.t0;
        let s = if h > 0.0 {
            ((t - self.t0) / h).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (h, s)
    }

    /// The states at `t` in `[t0, t1]` (the first half of [`Step::at`], without the
    /// quadratures).
    pub fn states_at(&self, t: f64) -> [f64; N] {
        let (h, s) = self.position(t);
        let mut y = [0.0; N];
        for i in 0..N {
            y[i] = if self.linear {
                self.y0[i] + s * (self.y1[i] - self.y0[i])
            } else {
                hermite(s, h, self.y0[i], self.y1[i], self.f0[i], self.f1[i])
            };
        }
        y
    }

    /// The solution at `t` in `[t0, t1]`.
    pub fn at(&self, t: f64) -> ([f64; N], [f64; Q]) {
        let (h, s) = self.position(t);
        let y = self.states_at(t);
        let mut z = [0.0; Q];
        for i in 0..Q {
            z[i] = if self.linear {
                self.z0[i] + s * (self.z1[i] - self.z0[i])
            } else {
                hermite(s, h, self.z0[i], self.z1[i], self.g0[i], self.g1[i])
            };
        }
        (y, z)
    }
}

/// An event: integration stops where `g(y)` crosses zero from below.
pub type Event<'a, const N: usize> = &'a dyn Fn(&[f64; N]) -> f64;

/// Where an integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<const N: usize, const Q: usize> {
    /// Final time.
    pub t: f64,
    /// Final state.
    pub y: [f64; N],
    /// Final quadratures.
    pub z: [f64; Q],
    /// True when the event stopped the integration before `t_end`.
    pub event: bool,
    /// Step size proposed for a continuation.
    pub h_next: f64,
}

/// Settings of the adaptive Rosenbrock integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rosenbrock<const N: usize> {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance per state (in the state's unit).
    pub atol: [f64; N],
    /// Largest step \[s\].
    pub h_max: f64,
    /// Largest number of steps (accepted + rejected) per call.
    pub max_steps: usize,
    /// Typical magnitude of each state, for finite-difference increments.
    pub scale: [f64; N],
}

// Shampine (1982) parameters of the Kaps-Rentrop scheme (Numerical Recipes, `stiff`).
const GAM: f64 = 0.5;
const A21: f64 = 2.0;
const A31: f64 = 48.0 / 25.0;
const A32: f64 = 6.0 / 25.0;
const C21: f64 = -8.0;
const C31: f64 = 372.0 / 25.0;
const C32: f64 = 12.0 / 5.0;
const C41: f64 = -112.0 / 125.0;
const C42: f64 = -54.0 / 125.0;
const C43: f64 = -2.0 / 5.0;
const B1: f64 = 19.0 / 9.0;
const B2: f64 = 0.5;
const B3: f64 = 25.0 / 108.0;
const B4: f64 = 125.0 / 108.0;
const E1: f64 = 17.0 / 54.0;
const E2: f64 = 7.0 / 36.0;
const E3: f64 = 0.0;
const E4: f64 = 125.0 / 108.0;
const C1X: f64 = 0.5;
const C2X: f64 = -1.5;
const C3X: f64 = 121.0 / 50.0;
const C4X: f64 = 29.0 / 250.0;
const A2X: f64 = 1.0;
const A3X: f64 = 3.0 / 5.0;

/// The inverse of an N x N matrix by Gauss-Jordan elimination with partial pivoting (one
/// pass, the rows' updates independent of each other), or None when a pivot is zero or not
/// finite.
fn invert<const N: usize>(mut a: [[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut inv = [[0.0; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..N {
        let mut piv = col;
        for row in col + 1..N {
            if a[row][col].abs() > a[piv][col].abs() {
                piv = row;
            }
        }
        if a[piv][col] == 0.0 || !a[piv][col].is_finite() {
            return None;
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / a[col][col];
        for c in 0..N {
            a[col][c] *= d;
            inv[col][c] *= d;
        }
        for row in 0..N {
            if row == col {
                continue;
            }
            let f = a[row][col];
            for c in 0..N {
                a[row][c] -= f * a[col][c];
                inv[row][c] -= f * inv[col][c];
            }
        }
    }
    Some(inv)
}

/// The product of a matrix and a vector.
fn mat_vec<const N: usize>(a: &[[f64; N]; N], x: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        for j in 0..N {
            y[i] += a[i][j] * x[j];
        }
    }
    y
}

/// The linearisation of an [`Ode`] at (t, y): Jacobians and time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jacobian<const N: usize, const Q: usize> {
    /// df_i/dy_j.
    pub jy: [[f64; N]; N],
    /// dg_i/dy_j.
    pub jz: [[f64; N]; Q],
    /// df_i/dt.
    pub ft: [f64; N],
    /// dg_i/dt.
    pub gt: [f64; Q],
}

fn linearise<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    g: &[f64; Q],
    scale: &[f64; N],
    evals: &mut usize,
) -> Jacobian<N, Q> {
    let mut lin = Jacobian {
        jy: [[0.0; N]; N],
        jz: [[0.0; N]; Q],
        ft: [0.0; N],
        gt: [0.0; Q],
    };
    let sqrt_eps = f64::EPSILON.sqrt();
    let mut dy = [0.0; N];
    let mut dz = [0.0; Q];
    for j in 0..N {
        let mut yp = *y;
        let delta = sqrt_eps * y[j].abs().max(scale[j]);
        yp[j] += delta;
        let delta = yp[j] - y[j];
        sys.rhs(t, &yp, &mut dy, &mut dz);
        *evals += 1;
        for i in 0..N {
            lin.jy[i][j] = (dy[i] - f[i]) / delta;
        }
        for i in 0..Q {
            lin.jz[i][j] = (dz[i] - g[i]) / delta;
        }
    }
    if sys.autonomous() {
        // f(t + dt, y) = f(t, y) exactly: the differences below would be zero.
        return lin;
    }
    let dt = sqrt_eps * t.abs().max(1.0);
    sys.rhs(t + dt, y, &mut dy, &mut dz);
    *evals += 1;
    for i in 0..N {
        lin.ft[i] = (dy[i] - f[i]) / dt;
    }
    for i in 0..Q {
        lin.gt[i] = (dz[i] - g[i]) / dt;
    }
    lin
}

impl<const N: usize> Rosenbrock<N> {
    /// Integrates from (`t0`, `y0`, `z0`) to `t_end` or to the event, passing each accepted
    /// step to `sink`. `h0` is the first step to try.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate<S: Ode<N, Q>, const Q: usize>(
        &self,
        sys: &S,
        t0: f64,
        y0: [f64; N],
        z0: [f64; Q],
        t_end: f64,
        h0: f64,
        event: Option<Event<'_, N>>,
        stats: &mut SolverStats,
        sink: &mut dyn FnMut(&Step<N, Q>),
    ) -> Result<Outcome<N, Q>> {
        let started = Instant::now();
        let mut t = t0;
        let mut y = y0;
        let mut z = z0;
        let mut f = [0.0; N];
        let mut g = [0.0; Q];
        // The linearisation at (t, y), when known: a closed form taken with the derivative
        // (here and at the end of every step), or the one of a rejected step (same point,
        // new h). Otherwise each attempt differences the right-hand side.
        let mut lin_at_t = sys.rhs_and_jacobian(t, &y, &mut f, &mut g);
        stats.rhs_evals += 1;
        stats.jacobians += usize::from(lin_at_t.is_some());
        let mut h = h0.min(self.h_max).max(1e-12);
        let mut tries = 0usize;
        let result = loop {
            // Steps at h_max add up with rounding: six steps of 0.05 s end at 0.3, 6 * 0.05 is
            // 0.30000000000000004. A remainder below the step-size floor is no interval left
            // (the state would move by |f| * 5.6e-17); stepping over it would fail as an
            // underflow.
            if t >= t_end || t_end - t < 1e-14 * t.abs().max(1.0) {
                break Ok(Outcome {
                    t: t.max(t_end),
                    y,
                    z,
                    event: false,
                    h_next: h,
                });
            }
            tries += 1;
            if tries > self.max_steps {
                break Err(Error::SolverFailed {
                    t_s: t,
                    reason: format!("more than {} steps", self.max_steps),
                });
            }
            let last = t + h >= t_end;
            let h_step = if last { t_end - t } else { h };
            if h_step < 1e-14 * t.abs().max(1.0) {
                break Err(Error::SolverFailed {
                    t_s: t,
                    reason: format!("step size underflow (h = {h_step:e} s)"),
                });
            }
            let lin = match lin_at_t.take() {
                Some(lin) => lin,
                None => {
                    stats.jacobians += 1;
                    linearise(sys, t, &y, &f, &g, &self.scale, &mut stats.rhs_evals)
                }
            };
            let mut w = [[0.0; N]; N];
            for i in 0..N {
                for j in 0..N {
                    w[i][j] = -lin.jy[i][j];
                }
                w[i][i] += 1.0 / (GAM * h_step);
            }
            let Some(w_inv) = invert(w) else {
                break Err(Error::SolverFailed {
                    t_s: t,
                    reason: format!("singular iteration matrix at h = {h_step:e} s"),
                });
            };
            match self.attempt(sys, &w_inv, &lin, t, h_step, &y, &z, &f, &g, stats) {
                Some((y1, z1, err)) if err <= 1.0 => {
                    let t1 = t + h_step;
                    let mut f1 = [0.0; N];
                    let mut g1 = [0.0; Q];
                    let lin1 = sys.rhs_and_jacobian(t1, &y1, &mut f1, &mut g1);
                    stats.rhs_evals += 1;
                    stats.jacobians += usize::from(lin1.is_some());
                    let step = Step {
                        t0: t,
                        t1,
                        y0: y,
                        y1,
                        f0: f,
                        f1,
                        z0: z,
                        z1,
                        g0: g,
                        g1,
                        linear: false,
                    };
                    stats.steps += 1;
                    let grow = if err > 0.0 {
                        // err^(-1/4) by square roots: a power costs as much as the model's.
                        (0.9 / err.sqrt().sqrt()).min(1.5)
                    } else {
                        1.5
                    };
                    let h_next = (h_step * grow).min(self.h_max);
                    if let Some(ev) = event
                        && ev(&y) < 0.0
                        && ev(&y1) >= 0.0
                    {
                        {
                            let te = locate(&step, ev);
                            let (ye, ze) = step.at(te);
                            let mut fe = [0.0; N];
                            let mut ge = [0.0; Q];
                            sys.rhs(te, &ye, &mut fe, &mut ge);
                            stats.rhs_evals += 1;
                            let cut = Step {
                                t1: te,
                                y1: ye,
                                z1: ze,
                                f1: fe,
                                g1: ge,
                                ..step
                            };
                            // The cut step keeps the cubic of the whole step on [t0, te].
                            sink(&Step { ..cut });
                            break Ok(Outcome {
                                t: te,
                                y: ye,
                                z: ze,
                                event: true,
                                h_next,
                            });
                        }
                    }
                    sink(&step);
                    t = t1;
                    y = y1;
                    z = z1;
                    f = f1;
                    g = g1;
                    lin_at_t = lin1;
                    h = if last { h.max(h_next) } else { h_next };
                }
                Some((_, _, err)) => {
                    stats.rejected += 1;
                    lin_at_t = Some(lin);
                    h = h_step * (0.9 / err.cbrt()).clamp(0.1, 0.5);
                }
                None => {
                    stats.rejected += 1;
                    lin_at_t = Some(lin);
                    h = h_step * 0.25;
                }
            }
        };
        stats.wall_time_s += started.elapsed().as_secs_f64();
        result
    }

    /// One Rosenbrock step of size `h`: new state, quadratures and scaled error norm, or
    /// `None` when a stage is not finite.
    #[allow(clippy::too_many_arguments)]
    fn attempt<S: Ode<N, Q>, const Q: usize>(
        &self,
        sys: &S,
        w_inv: &[[f64; N]; N],
        lin: &Jacobian<N, Q>,
        t: f64,
        h: f64,
        y: &[f64; N],
        z: &[f64; Q],
        f: &[f64; N],
        g: &[f64; Q],
        stats: &mut SolverStats,
    ) -> Option<([f64; N], [f64; Q], f64)> {
        // Stage i solves W k_i = r_i with W = I/(gam h) - J for the states; for the
        // quadratures (whose Jacobian column block is zero) k_z = gam h (r_z + Jz k_y).
        let stage = |ry: [f64; N], rz: [f64; Q]| -> ([f64; N], [f64; Q]) {
            let ky = mat_vec(w_inv, &ry);
            let mut kz = [0.0; Q];
            for i in 0..Q {
                let mut s = rz[i];
                for j in 0..N {
                    s += lin.jz[i][j] * ky[j];
                }
                kz[i] = GAM * h * s;
            }
            (ky, kz)
        };
        let inv_h = 1.0 / h;
        let mut dy = [0.0; N];
        let mut dz = [0.0; Q];
        let mut ry = [0.0; N];
        let mut rz = [0.0; Q];
        for i in 0..N {
            ry[i] = f[i] + h * C1X * lin.ft[i];
        }
        for i in 0..Q {
            rz[i] = g[i] + h * C1X * lin.gt[i];
        }
        let (g1y, g1z) = stage(ry, rz);

        let mut yt = [0.0; N];
        for i in 0..N {
            yt[i] = y[i] + A21 * g1y[i];
        }
        sys.rhs(t + A2X * h, &yt, &mut dy, &mut dz);
        stats.rhs_evals += 1;
        for i in 0..N {
            ry[i] = dy[i] + h * C2X * lin.ft[i] + C21 * g1y[i] * inv_h;
        }
        for i in 0..Q {
            rz[i] = dz[i] + h * C2X * lin.gt[i] + C21 * g1z[i] * inv_h;
        }
        let (g2y, g2z) = stage(ry, rz);

        for i in 0..N {
            yt[i] = y[i] + A31 * g1y[i] + A32 * g2y[i];
        }
        sys.rhs(t + A3X * h, &yt, &mut dy, &mut dz);
        stats.rhs_evals += 1;
        for i in 0..N {
            ry[i] = dy[i] + h * C3X * lin.ft[i] + (C31 * g1y[i] + C32 * g2y[i]) * inv_h;
        }
        for i in 0..Q {
            rz[i] = dz[i] + h * C3X * lin.gt[i] + (C31 * g1z[i] + C32 * g2z[i]) * inv_h;
        }
        let (g3y, g3z) = stage(ry, rz);

        for i in 0..N {
            ry[i] =
                dy[i] + h * C4X * lin.ft[i] + (C41 * g1y[i] + C42 * g2y[i] + C43 * g3y[i]) * inv_h;
        }
        for i in 0..Q {
            rz[i] =
                dz[i] + h * C4X * lin.gt[i] + (C41 * g1z[i] + C42 * g2z[i] + C43 * g3z[i]) * inv_h;
        }
        let (g4y, g4z) = stage(ry, rz);

        let mut y1 = [0.0; N];
        let mut z1 = [0.0; Q];
        let mut err: f64 = 0.0;
        for i in 0..N {
            y1[i] = y[i] + B1 * g1y[i] + B2 * g2y[i] + B3 * g3y[i] + B4 * g4y[i];
            let e = E1 * g1y[i] + E2 * g2y[i] + E3 * g3y[i] + E4 * g4y[i];
            let sc = self.atol[i] + self.rtol * y[i].abs().max(y1[i].abs());
            err = err.max((e / sc).abs());
        }
        for i in 0..Q {
            z1[i] = z[i] + B1 * g1z[i] + B2 * g2z[i] + B3 * g3z[i] + B4 * g4z[i];
        }
        if !err.is_finite() || y1.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some((y1, z1, err))
    }
}

/// Time in the step where the event function crosses zero (bisection on the dense output).
fn locate<const N: usize, const Q: usize>(step: &Step<N, Q>, ev: Event<'_, N>) -> f64 {
    let (mut a, mut b) = (step.t0, step.t1);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if ev(&step.at(m).0) >= 0.0 {
            b = m;
        } else {
            a = m;
        }
        if b - a <= 1e-12 * b.abs().max(1.0) {
            break;
        }
    }
    b
}

/// Limits beyond which the explicit scheme is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits<const N: usize> {
    /// Largest plausible magnitude of each state.
    pub max_abs: [f64; N],
}

/// The paper's scheme (eq. 6): uniform grid t_i = t0 + i h (eq. 9); the second-order state
/// `y[1]` is the forward difference of `y[0]`, so the angle obeys the recurrence
/// phi_{i+2} = 2 phi_{i+1} - phi_i + h^2 phi''_i (the paper's Phi^(1), eq. 10) and the
/// pressures p_{i+1} = p_i + h p'_i, P_A{i+1} = P_A{i} + h P_A'_i (eq. 11, 12 in their
/// first-order form). Starting values phi_1 = phi_0 + h phi'_0, p_1, P_A1 from the same
/// relations: this is the consistency condition (7). Runs `n_steps` steps or stops at the
/// first grid point where the event is reached. Errors with [`Error::Diverged`] when a
/// state leaves `limits` or is not finite.
#[allow(clippy::too_many_arguments)]
pub fn paper_scheme<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t0: f64,
    y0: [f64; N],
    z0: [f64; Q],
    h: f64,
    n_steps: usize,
    event: Option<Event<'_, N>>,
    limits: &DivergenceLimits<N>,
    stats: &mut SolverStats,
    sink: &mut dyn FnMut(&Step<N, Q>),
) -> Result<Outcome<N, Q>> {
    let started = Instant::now();
    // Recurrence variables: phi_i and phi_{i+1} (the pair a second-order recurrence carries),
    // the other states at i.
    let mut y = y0;
    let mut z = z0;
    let mut f = [0.0; N];
    let mut g = [0.0; Q];
    sys.rhs(t0, &y, &mut f, &mut g);
    stats.rhs_evals += 1;
    let mut phi_next = y[0] + h * y[1]; // phi_1 from (7): phi_1 - phi_0 = h phi'_0
    let mut result = Ok(Outcome {
        t: t0,
        y,
        z,
        event: false,
        h_next: h,
    });
    let check_every = ((0.05 / h).round() as usize).max(1);
    for i in 0..n_steps {
        let t = t0 + i as f64 * h;
        let t1 = t0 + (i + 1) as f64 * h;
        let mut y1 = [0.0; N];
        // phi_{i+2} = 2 phi_{i+1} - phi_i + h^2 phi''(t_i)  (eq. 6, 10, 13)
        let phi_next2 = 2.0 * phi_next - y[0] + h * h * f[1];
        y1[0] = phi_next;
        y1[1] = (phi_next2 - phi_next) / h;
        for j in 2..N {
            y1[j] = y[j] + h * f[j];
        }
        let mut z1 = [0.0; Q];
        for j in 0..Q {
            z1[j] = z[j] + h * g[j];
        }
        let diverged = y1
            .iter()
            .zip(&limits.max_abs)
            .position(|(v, m)| !v.is_finite() || v.abs() > *m);
        if let Some(j) = diverged {
            result = Err(Error::Diverged {
                t_s: t1,
                h_s: h,
                state: format!("state {j} = {:e}, limit {:e}", y1[j], limits.max_abs[j]),
                h_stable_s: stability_limit(sys, t, &y, &f, &g, &limits.max_abs),
            });
            break;
        }
        // Linear stability of the step: errors grow by rho(I + h J) per step; growth of
        // more than 2x per simulated second means the result is garbage (step too large).
        if i % check_every == 0 {
            let amp = amplification(sys, t, &y, &f, &g, h, &limits.max_abs, &mut stats.rhs_evals);
            if amp.ln() > h * std::f64::consts::LN_2 {
                result = Err(Error::Diverged {
                    t_s: t,
                    h_s: h,
                    state: format!(
                        "errors grow by rho(I + h J) = {amp:.5} per step, {:.3e}x per second",
                        (amp.ln() / h).exp()
                    ),
                    h_stable_s: stability_limit(sys, t, &y, &f, &g, &limits.max_abs),
                });
                break;
            }
        }
        let mut f1 = [0.0; N];
        let mut g1 = [0.0; Q];
        sys.rhs(t1, &y1, &mut f1, &mut g1);
        stats.rhs_evals += 1;
        stats.steps += 1;
        let step = Step {
            t0: t,
            t1,
            y0: y,
            y1,
            f0: f,
            f1,
            z0: z,
            z1,
            g0: g,
            g1,
            linear: true,
        };
        sink(&step);
        let hit = event.is_some_and(|ev| ev(&y) < 0.0 && ev(&y1) >= 0.0);
        y = y1;
        z = z1;
        f = f1;
        g = g1;
        phi_next = phi_next2;
        result = Ok(Outcome {
            t: t1,
            y,
            z,
            event: hit,
            h_next: h,
        });
        if hit {
            break;
        }
    }
    stats.wall_time_s += started.elapsed().as_secs_f64();
    result
}

/// Spectral radius of the explicit step's amplification matrix I + h J (power iteration).
#[allow(clippy::too_many_arguments)]
fn amplification<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    g: &[f64; Q],
    h: f64,
    scale_of: &[f64; N],
    evals: &mut usize,
) -> f64 {
    let scale = y.map(|v| v.abs().max(1e-3));
    let lin = linearise(sys, t, y, f, g, &scale, evals);
    spectral_radius(&balanced(&lin.jy, scale_of), h, 1.0)
}

/// D^-1 J D with D = diag(scale): same eigenvalues, but no 1e7 Pa vs 1 rad disparity, so
/// power iteration is not fooled by transient (non-normal) growth.
fn balanced<const N: usize>(jy: &[[f64; N]; N], scale: &[f64; N]) -> [[f64; N]; N] {
    let mut b = *jy;
    for i in 0..N {
        for j in 0..N {
            b[i][j] = jy[i][j] * scale[j] / scale[i];
        }
    }
    b
}

/// max |c + h lambda| over the eigenvalues lambda of J (Faddeev-LeVerrier characteristic
/// polynomial, Durand-Kerner roots; fine for the small, balanced matrices used here).
fn spectral_radius<const N: usize>(jy: &[[f64; N]; N], h: f64, c: f64) -> f64 {
    eigenvalues(jy)
        .iter()
        .map(|&(re, im)| ((c + h * re).powi(2) + (h * im).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// Eigenvalues (re, im) of a small matrix.
pub fn eigenvalues<const N: usize>(a: &[[f64; N]; N]) -> Vec<(f64, f64)> {
    // Characteristic polynomial lambda^N + c[N-1] lambda^(N-1) + ... + c[0].
    let mut coef = vec![0.0; N + 1];
    coef[N] = 1.0;
    let mut m = [[0.0; N]; N];
    for k in 1..=N {
        let mut next = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                let mut s = 0.0;
                for l in 0..N {
                    s += a[i][l] * m[l][j];
                }
                next[i][j] = s + if i == j { coef[N - k + 1] } else { 0.0 };
            }
        }
        m = next;
        let mut tr = 0.0;
        for i in 0..N {
            for l in 0..N {
                tr += a[i][l] * m[l][i];
            }
        }
        coef[N - k] = -tr / k as f64;
    }
    let radius = 1.0 + coef[..N].iter().map(|c| c.abs()).fold(0.0, f64::max);
    type C = (f64, f64);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let eval = |z: C| {
        let mut p = (1.0, 0.0);
        for k in (0..N).rev() {
            p = mul(p, z);
            p.0 += coef[k];
        }
        p
    };
    let mut roots: Vec<C> = (0..N)
        .map(|k| {
            let ang = 0.4 + 2.0 * std::f64::consts::PI * k as f64 / N as f64;
            (radius * 0.5 * ang.cos(), radius * 0.5 * ang.sin())
        })
        .collect();
    for _ in 0..2000 {
        let mut change: f64 = 0.0;
        for i in 0..N {
            let mut den = (1.0, 0.0);
            for j in 0..N {
                if i != j {
                    den = mul(den, (roots[i].0 - roots[j].0, roots[i].1 - roots[j].1));
                }
            }
            if den.0 == 0.0 && den.1 == 0.0 {
                den = (1e-300, 0.0);
            }
            let d = div(eval(roots[i]), den);
            roots[i] = (roots[i].0 - d.0, roots[i].1 - d.1);
            change = change.max(d.0.abs().max(d.1.abs()) / radius);
        }
        if change < 1e-15 {
            break;
        }
    }
    roots
}

/// Largest explicit Euler step for which the linearisation at (t, y) is stable.
fn stability_limit<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    g: &[f64; Q],
    scale_of: &[f64; N],
) -> f64 {
    let mut evals = 0;
    let scale = y.map(|v| v.abs().max(1e-3));
    let lin = linearise(sys, t, y, f, g, &scale, &mut evals);
    // |1 + h lambda| <= 1 needs h <= -2 Re(lambda) / |lambda|^2 for every eigenvalue.
    eigenvalues(&balanced(&lin.jy, scale_of))
        .iter()
        .filter(|(re, im)| re.hypot(*im) > 1e-9)
        .map(|&(re, im)| {
            if re < 0.0 {
                -2.0 * re / (re * re + im * im)
            } else {
                0.0
            }
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y1' = -y1 (exact e^-t), y2' = lambda (y2 - cos t) - sin t (Prothero-Robinson, exact
    /// cos t for y2(0) = 1, stiff for lambda = -1e5), quadrature z' = y1 (exact 1 - e^-t).
    struct Test {
        lambda: f64,
    }
    impl Ode<2, 1> for Test {
        fn rhs(&self, t: f64, y: &[f64; 2], dy: &mut [f64; 2], dz: &mut [f64; 1]) {
            dy[0] = -y[0];
            dy[1] = self.lambda * (y[1] - t.cos()) - t.sin();
            dz[0] = y[0];
        }
    }

    fn solver(rtol: f64) -> Rosenbrock<2> {
        Rosenbrock {
            rtol,
            atol: [rtol * 1e-3; 2],
            h_max: 1.0,
            max_steps: 1_000_000,
            scale: [1.0; 2],
        }
    }

    #[test]
    fn rosenbrock_meets_tolerance_on_stiff_and_nonstiff_parts() {
        let sys = Test { lambda: -1e5 };
        let mut stats = SolverStats::default();
        let out = solver(1e-8)
            .integrate(
                &sys,
                0.0,
                [1.0, 1.0],
                [0.0],
                2.0,
                1e-4,
                None,
                &mut stats,
                &mut |_| {},
            )
            .expect("integrates");
        assert!((out.y[0] - (-2.0f64).exp()).abs() < 1e-7, "{}", out.y[0]);
        assert!((out.y[1] - 2.0f64.cos()).abs() < 1e-7, "{}", out.y[1]);
        assert!(
            (out.z[0] - (1.0 - (-2.0f64).exp())).abs() < 1e-7,
            "{}",
            out.z[0]
        );
        // A stiff problem with an explicit method would need h < 2e-5: 1e5 steps.
        assert!(stats.steps < 10_000, "{stats:?}");
    }

    #[test]
    fn rosenbrock_is_fourth_order_at_fixed_step() {
        // Global error at t = 1 with h and h/2 (no error control: huge tolerance).
        let sys = Test { lambda: -1.0 };
        let run = |n: usize| {
            let mut s = Rosenbrock {
                rtol: 1e9,
                atol: [1e9; 2],
                h_max: 1.0 / n as f64,
                max_steps: 10 * n,
                scale: [1.0; 2],
            };
            s.h_max *= 1.0 + 1e-12;
            let mut st = SolverStats::default();
            let out = s
                .integrate(
                    &sys,
                    0.0,
                    [1.0, 1.0],
                    [0.0],
                    1.0,
                    1.0 / n as f64,
                    None,
                    &mut st,
                    &mut |_| {},
                )
                .expect("integrates");
            (out.y[0] - (-1.0f64).exp()).abs()
        };
        let (e1, e2) = (run(10), run(20));
        let order = (e1 / e2).log2();
        println!("Rosenbrock observed order {order:.3} (errors {e1:e}, {e2:e})");
        assert!((order - 4.0).abs() < 0.3, "order {order}");
    }

    #[test]
    fn steps_that_end_a_rounding_error_short_of_the_interval_finish_it() {
        // No error control (huge tolerance): every step is h_max = 0.05. Six of them end at
        // 0.3, the interval at 6 * 0.05 = 0.30000000000000004; the 5.6e-17 s left used to be
        // reported as a step size underflow.
        let sys = Test { lambda: -1.0 };
        let s = Rosenbrock {
            rtol: 1e9,
            atol: [1e9; 2],
            h_max: 0.05,
            max_steps: 100,
            scale: [1.0; 2],
        };
        let t_end = 6.0 * 0.05;
        assert!(t_end > 0.3, "the rounding this test needs");
        let mut st = SolverStats::default();
        let out = s
            .integrate(
                &sys,
                0.0,
                [1.0, 1.0],
                [0.0],
                t_end,
                0.05,
                None,
                &mut st,
                &mut |_| {},
            )
            .expect("finishes the interval");
        assert_eq!(out.t, t_end);
        assert_eq!(st.steps, 6);
        // 4th order at h = 0.05: e^-0.3 to about 1e-7.
        assert!((out.y[0] - (-0.3f64).exp()).abs() < 1e-6, "{}", out.y[0]);
    }

    #[test]
    fn gauss_jordan_inverts_and_refuses_a_singular_matrix() {
        // Needs a row swap (zero first pivot); the inverse by hand (python3 numpy.linalg.inv):
        // [[0, 2, 1], [1, 0, 0], [4, 1, 3]]^-1 = [[0, 1, 0], [0.6, 0.8, -0.2],
        // [-0.2, -1.6, 0.4]].
        let a = [[0.0, 2.0, 1.0], [1.0, 0.0, 0.0], [4.0, 1.0, 3.0]];
        let inv = invert(a).expect("regular");
        let want = [[0.0, 1.0, 0.0], [0.6, 0.8, -0.2], [-0.2, -1.6, 0.4]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((inv[i][j] - want[i][j]).abs() < 1e-14, "{inv:?}");
            }
        }
        assert_eq!(invert([[1.0, 2.0], [2.0, 4.0]]), None);
    }

    #[test]
    fn eigenvalues_of_a_damped_oscillator_and_a_stiff_mode() {
        // [[0, 1], [-k, -c]] with k = 144, c = 0.72: lambda = -0.36 +- i sqrt(144 - 0.1296)
        // = -0.36 +- 11.99460i; block-diagonal with -180.
        let a = [[0.0, 1.0, 0.0], [-144.0, -0.72, 0.0], [0.0, 0.0, -180.0]];
        let mut ev = eigenvalues(&a);
        ev.sort_by(|x, y| x.1.total_cmp(&y.1));
        let stiff = ev.iter().find(|e| e.1.abs() < 1e-9).expect("real root");
        assert!((stiff.0 + 180.0).abs() < 1e-8, "{ev:?}");
        assert!(
            (ev[2].0 + 0.36).abs() < 1e-9 && (ev[2].1 - 11.994_598).abs() < 1e-5,
            "{ev:?}"
        );
    }

    #[test]
    fn dense_output_is_accurate_between_steps() {
        // Mid-step values of y1 = e^-t and z = 1 - e^-t from the cubic Hermite interpolant.
        let sys = Test { lambda: -1.0 };
        let mut st = SolverStats::default();
        let mut worst: f64 = 0.0;
        let mut steps = 0;
        solver(1e-8)
            .integrate(
                &sys,
                0.0,
                [1.0, 1.0],
                [0.0],
                3.0,
                1e-3,
                None,
                &mut st,
                &mut |s| {
                    let tm = 0.5 * (s.t0 + s.t1);
                    let (y, z) = s.at(tm);
                    worst = worst
                        .max((y[0] - (-tm).exp()).abs())
                        .max((z[0] - (1.0 - (-tm).exp())).abs());
                    steps += 1;
                },
            )
            .expect("integrates");
        assert!(steps > 5);
        assert!(worst < 1e-7, "worst mid-step error {worst:e}");
    }

    #[test]
    fn event_is_located_on_the_dense_output() {
        // y1 = e^-t crosses 0.5 at t = ln 2.
        let sys = Test { lambda: -1.0 };
        let ev = |y: &[f64; 2]| 0.5 - y[0];
        let mut st = SolverStats::default();
        let out = solver(1e-9)
            .integrate(
                &sys,
                0.0,
                [1.0, 1.0],
                [0.0],
                5.0,
                1e-3,
                Some(&ev),
                &mut st,
                &mut |_| {},
            )
            .expect("integrates");
        assert!(out.event);
        assert!((out.t - 2.0f64.ln()).abs() < 1e-8, "{}", out.t);
    }

    /// x' = v, v' = lambda v: exact v = e^(lambda t), x = (e^(lambda t) - 1) / lambda.
    struct Second {
        lambda: f64,
    }
    impl Ode<2, 1> for Second {
        fn rhs(&self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2], dz: &mut [f64; 1]) {
            dy[0] = y[1];
            dy[1] = self.lambda * y[1];
            dz[0] = y[1];
        }
    }

    #[test]
    fn paper_scheme_is_first_order_and_reports_divergence() {
        // Forward differences: the error at t = 1 halves with h.
        let sys = Second { lambda: -1.0 };
        let limits = DivergenceLimits { max_abs: [10.0; 2] };
        let run = |n: usize| {
            let mut st = SolverStats::default();
            let out = paper_scheme(
                &sys,
                0.0,
                [0.0, 1.0],
                [0.0],
                1.0 / n as f64,
                n,
                None,
                &limits,
                &mut st,
                &mut |_| {},
            )
            .expect("stable");
            (out.y[0] - (1.0 - (-1.0f64).exp())).abs()
        };
        let order = (run(1000) / run(2000)).log2();
        assert!((order - 1.0).abs() < 0.05, "order {order}");
        // Stiff lambda = -1e5: Euler needs h < 2e-5; h = 1e-4 blows up.
        let stiff = Second { lambda: -1e5 };
        let mut st = SolverStats::default();
        let err = paper_scheme(
            &stiff,
            0.0,
            [0.0, 1.0],
            [0.0],
            1e-4,
            10_000,
            None,
            &limits,
            &mut st,
            &mut |_| {},
        )
        .expect_err("diverges");
        match err {
            Error::Diverged { h_stable_s, .. } => {
                assert!((h_stable_s - 2e-5).abs() < 2e-6, "limit {h_stable_s}")
            }
            other => panic!("unexpected {other}"),
        }
    }
}
