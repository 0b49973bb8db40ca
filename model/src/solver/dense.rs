//! Dense output: a [`Step`] evaluated anywhere inside (cubic Hermite for the Rosenbrock
//! method, linear for the grid scheme), and events located on it.

use super::Event;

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

/// One end of a step as the integrators carry it.
#[derive(Debug, Clone, Copy)]
pub(super) struct End<const N: usize, const Q: usize> {
    /// Time.
    pub(super) t: f64,
    /// States.
    pub(super) y: [f64; N],
    /// Their derivative.
    pub(super) f: [f64; N],
    /// Quadratures.
    pub(super) z: [f64; Q],
    /// Their integrands.
    pub(super) g: [f64; Q],
}

fn hermite(s: f64, h: f64, a: f64, b: f64, fa: f64, fb: f64) -> f64 {
    let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    let h10 = s * (1.0 - s) * (1.0 - s);
    let h01 = s * s * (3.0 - 2.0 * s);
    let h11 = s * s * (s - 1.0);
    h00 * a + h10 * h * fa + h01 * b + h11 * h * fb
}

impl<const N: usize, const Q: usize> Step<N, Q> {
    /// The step from `start` to `end`, interpolated linearly or by cubic Hermite.
    pub(super) fn new(start: End<N, Q>, end: End<N, Q>, linear: bool) -> Step<N, Q> {
        Step {
            t0: start.t,
            t1: end.t,
            y0: start.y,
            y1: end.y,
            f0: start.f,
            f1: end.f,
            z0: start.z,
            z1: end.z,
            g0: start.g,
            g1: end.g,
            linear,
        }
    }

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

    /// One component at `s` in a step of length `h`, from its values `a`, `b` and derivatives
    /// `fa`, `fb` at the ends.
    fn interpolate(&self, h: f64, s: f64, a: f64, b: f64, fa: f64, fb: f64) -> f64 {
        if self.linear {
            a + s * (b - a)
        } else {
            hermite(s, h, a, b, fa, fb)
        }
    }

    /// The states at `t` in `[t0, t1]` (the first half of [`Step::at`], without the
    /// quadratures).
    pub fn states_at(&self, t: f64) -> [f64; N] {
        let (h, s) = self.position(t);
        std::array::from_fn(|i| {
            self.interpolate(h, s, self.y0[i], self.y1[i], self.f0[i], self.f1[i])
        })
    }

    /// The solution at `t` in `[t0, t1]`.
    pub fn at(&self, t: f64) -> ([f64; N], [f64; Q]) {
        let (h, s) = self.position(t);
        let z = std::array::from_fn(|i| {
            self.interpolate(h, s, self.z0[i], self.z1[i], self.g0[i], self.g1[i])
        });
        (self.states_at(t), z)
    }
}

/// Time in the step where the event function crosses zero (bisection on the dense output).
pub(super) fn locate<const N: usize, const Q: usize>(step: &Step<N, Q>, ev: Event<'_, N>) -> f64 {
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
