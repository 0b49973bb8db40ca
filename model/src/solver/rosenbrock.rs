//! The adaptive Rosenbrock integrator: a linearly implicit 4th-order method with an embedded
//! 3rd-order error estimate (Kaps-Rentrop form, Shampine's 1982 coefficients), step size
//! control, and event location on its dense output.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use crate::error::{Error, Result};

use super::dense::{End, locate};
use super::linalg::Lu;
use super::{Jacobian, Ode, Outcome, SolveSpec, SolverStats, Step, derivatives, linearise};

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

impl<const N: usize> Rosenbrock<N> {
    /// Integrates `spec` from its start to `t_end` or to its event, passing each accepted
    /// step to its sink. `h0` is the first step to try.
    pub fn solve<S: Ode<N, Q>, const Q: usize>(
        &self,
        spec: SolveSpec<'_, S, N, Q>,
        t_end: f64,
        h0: f64,
    ) -> Result<Outcome<N, Q>> {
        let (sys, t0, y0, z0, event, stats, sink) = spec.into_parts();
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
            let Some(w_lu) = Lu::new(w) else {
                break Err(Error::SolverFailed {
                    t_s: t,
                    reason: format!("singular iteration matrix at h = {h_step:e} s"),
                });
            };
            match self.attempt(sys, &w_lu, &lin, t, h_step, &y, &z, &f, &g, stats) {
                Some((y1, z1, err)) if err <= 1.0 => {
                    let t1 = t + h_step;
                    let mut f1 = [0.0; N];
                    let mut g1 = [0.0; Q];
                    let lin1 = sys.rhs_and_jacobian(t1, &y1, &mut f1, &mut g1);
                    stats.rhs_evals += 1;
                    stats.jacobians += usize::from(lin1.is_some());
                    let step = Step::new(
                        End { t, y, f, z, g },
                        End {
                            t: t1,
                            y: y1,
                            f: f1,
                            z: z1,
                            g: g1,
                        },
                        false,
                    );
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
                        let te = locate(&step, ev);
                        let (ye, ze) = step.at(te);
                        let (fe, ge) = derivatives(sys, te, &ye, stats);
                        // The cut step keeps the cubic of the whole step on [t0, te].
                        sink(&Step {
                            t1: te,
                            y1: ye,
                            z1: ze,
                            f1: fe,
                            g1: ge,
                            ..step
                        });
                        break Ok(Outcome {
                            t: te,
                            y: ye,
                            z: ze,
                            event: true,
                            h_next,
                        });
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
        w_lu: &Lu<N>,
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
            let ky = w_lu.solve(&ry);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Event;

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

    /// No error control (a tolerance no error reaches): every step is `h_max`.
    fn fixed_step(h_max: f64, max_steps: usize) -> Rosenbrock<2> {
        Rosenbrock {
            rtol: 1e9,
            atol: [1e9; 2],
            h_max,
            max_steps,
            scale: [1.0; 2],
        }
    }

    /// `sys` integrated by `s` from y = (1, 1), z = 0 at t = 0 to `t_end` or the event, the
    /// first step `h0`; the outcome and the counters.
    fn solve(
        s: &Rosenbrock<2>,
        sys: &Test,
        (t_end, h0): (f64, f64),
        event: Option<Event<'_, 2>>,
        sink: &mut dyn FnMut(&Step<2, 1>),
    ) -> Result<(Outcome<2, 1>, SolverStats)> {
        let mut stats = SolverStats::default();
        let spec = SolveSpec {
            sys,
            t0: 0.0,
            y0: [1.0, 1.0],
            z0: [0.0],
            event,
            stats: &mut stats,
            sink,
        };
        let out = s.solve(spec, t_end, h0)?;
        Ok((out, stats))
    }

    #[test]
    fn rosenbrock_meets_tolerance_on_stiff_and_nonstiff_parts() {
        let sys = Test { lambda: -1e5 };
        let (out, stats) =
            solve(&solver(1e-8), &sys, (2.0, 1e-4), None, &mut |_| {}).expect("integrates");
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
            let s = fixed_step(1.0 / n as f64 * (1.0 + 1e-12), 10 * n);
            let (out, _) =
                solve(&s, &sys, (1.0, 1.0 / n as f64), None, &mut |_| {}).expect("integrates");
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
        let t_end = 6.0 * 0.05;
        assert!(t_end > 0.3, "the rounding this test needs");
        let (out, st) = solve(
            &fixed_step(0.05, 100),
            &sys,
            (t_end, 0.05),
            None,
            &mut |_| {},
        )
        .expect("finishes the interval");
        assert_eq!(out.t, t_end);
        assert_eq!(st.steps, 6);
        // 4th order at h = 0.05: e^-0.3 to about 1e-7.
        assert!((out.y[0] - (-0.3f64).exp()).abs() < 1e-6, "{}", out.y[0]);
    }

    #[test]
    fn dense_output_is_accurate_between_steps() {
        // Mid-step values of y1 = e^-t and z = 1 - e^-t from the cubic Hermite interpolant.
        let sys = Test { lambda: -1.0 };
        let mut worst: f64 = 0.0;
        let mut steps = 0;
        solve(&solver(1e-8), &sys, (3.0, 1e-3), None, &mut |s| {
            let tm = 0.5 * (s.t0 + s.t1);
            let (y, z) = s.at(tm);
            worst = worst
                .max((y[0] - (-tm).exp()).abs())
                .max((z[0] - (1.0 - (-tm).exp())).abs());
            steps += 1;
        })
        .expect("integrates");
        assert!(steps > 5);
        assert!(worst < 1e-7, "worst mid-step error {worst:e}");
    }

    #[test]
    fn event_is_located_on_the_dense_output() {
        // y1 = e^-t crosses 0.5 at t = ln 2.
        let sys = Test { lambda: -1.0 };
        let ev = |y: &[f64; 2]| 0.5 - y[0];
        let (out, _) =
            solve(&solver(1e-9), &sys, (5.0, 1e-3), Some(&ev), &mut |_| {}).expect("integrates");
        assert!(out.event);
        assert!((out.t - 2.0f64.ln()).abs() < 1e-8, "{}", out.t);
    }
}
