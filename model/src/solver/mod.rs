//! Two integrators for `y' = f(t, y)` with quadratures `z' = g(t, y)`:
//!
//! - [`Rosenbrock`]: an adaptive, linearly implicit (stiff) 4th-order Rosenbrock method with
//!   an embedded 3rd-order error estimate (Kaps-Rentrop form with Shampine's 1982
//!   coefficients, as in Numerical Recipes' `stiff`), the system's closed-form Jacobian
//!   ([`Ode::jacobian`]) or finite differences, stage solves with one LU factorisation of the
//!   iteration matrix per step (partial pivoting), cubic Hermite dense output and event
//!   location. The accurate reference and the default.
//! - [`paper_scheme`]: the paper's forward differences on a uniform grid (eq. 6) iterated as
//!   second-order recurrences, with divergence detection.
//!
//! Both feed every step to a sink as a [`Step`], which can be evaluated anywhere inside.
//!
//! The parts: the [`Ode`] interface and what both integrators share (here), the dense output
//! [`Step`] and event location (`dense`), the Rosenbrock stepper (`rosenbrock`), the paper's
//! difference scheme with its stability checks (`paper`), and the small dense linear algebra
//! both need (`linalg`).

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

mod dense;
mod linalg;
mod paper;
mod rosenbrock;

pub use dense::Step;
pub use linalg::eigenvalues;
pub use paper::{DivergenceLimits, paper_scheme};
pub use rosenbrock::Rosenbrock;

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

/// An event: integration stops where `g(y)` crosses zero from below.
pub type Event<'a, const N: usize> = &'a dyn Fn(&[f64; N]) -> f64;

/// One integration as both integrators take it: the system, where it starts, the event that
/// may end it, the counters it adds to and the sink that takes every step. What ends it
/// besides the event is the integrator's own ([`Rosenbrock::solve`]: an end time and a
/// first step; [`paper_scheme`]: a step and a number of steps).
pub struct SolveSpec<'a, S, const N: usize, const Q: usize> {
    /// The system.
    pub sys: &'a S,
    /// Start time \[s\].
    pub t0: f64,
    /// Start state.
    pub y0: [f64; N],
    /// Start values of the quadratures.
    pub z0: [f64; Q],
    /// Stop where this crosses zero from below (`None`: no event).
    pub event: Option<Event<'a, N>>,
    /// Counters, added to.
    pub stats: &'a mut SolverStats,
    /// Takes every accepted step.
    pub sink: &'a mut dyn FnMut(&Step<N, Q>),
}

/// The fields of a [`SolveSpec`] in order (system, t0, y0, z0, event, counters, sink).
type SpecParts<'a, S, const N: usize, const Q: usize> = (
    &'a S,
    f64,
    [f64; N],
    [f64; Q],
    Option<Event<'a, N>>,
    &'a mut SolverStats,
    &'a mut dyn FnMut(&Step<N, Q>),
);

impl<'a, S, const N: usize, const Q: usize> SolveSpec<'a, S, N, Q> {
    /// The fields, for an integrator's loop.
    fn into_parts(self) -> SpecParts<'a, S, N, Q> {
        let s = self;
        (s.sys, s.t0, s.y0, s.z0, s.event, s.stats, s.sink)
    }
}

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

/// The right-hand side of `sys` at (`t`, `y`): the derivative of the states and the
/// quadratures' integrands, counted in `stats`.
fn derivatives<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    stats: &mut SolverStats,
) -> ([f64; N], [f64; Q]) {
    let mut f = [0.0; N];
    let mut g = [0.0; Q];
    sys.rhs(t, y, &mut f, &mut g);
    stats.rhs_evals += 1;
    (f, g)
}

/// The linearisation of `sys` at (`t`, `y`) with `f`, `g` its right-hand side there, by
/// forward differences (increments `sqrt(eps) max(|y_j|, scale_j)`), counting the
/// evaluations in `evals`.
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
