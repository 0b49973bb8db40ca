//! The paper's explicit scheme (eq. 6-16): forward differences on a uniform grid iterated
//! as recurrences, with divergence detection by state limits and by the linear stability of
//! the step.

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use crate::error::{Error, Result};

use super::dense::End;
use super::linalg::eigenvalues;
use super::{Ode, Outcome, SolveSpec, Step, derivatives, linearise};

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
pub fn paper_scheme<S: Ode<N, Q>, const N: usize, const Q: usize>(
    spec: SolveSpec<'_, S, N, Q>,
    h: f64,
    n_steps: usize,
    limits: &DivergenceLimits<N>,
) -> Result<Outcome<N, Q>> {
    let (sys, t0, y0, z0, event, stats, sink) = spec.into_parts();
    let started = Instant::now();
    // Recurrence variables: phi_i and phi_{i+1} (the pair a second-order recurrence carries),
    // the other states at i.
    let mut y = y0;
    let mut z = z0;
    let (mut f, mut g) = derivatives(sys, t0, &y, stats);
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
                // Differences not counted in the stats: the run ends here.
                h_stable_s: stability_limit(&balanced_jacobian(sys, t, &y, &f, &g, limits, &mut 0)),
            });
            break;
        }
        // Linear stability of the step: errors grow by rho(I + h J) per step; growth of
        // more than 2x per simulated second means the result is garbage (step too large).
        if i % check_every == 0 {
            let jy = balanced_jacobian(sys, t, &y, &f, &g, limits, &mut stats.rhs_evals);
            let amp = spectral_radius(&jy, h, 1.0);
            if amp.ln() > h * std::f64::consts::LN_2 {
                result = Err(Error::Diverged {
                    t_s: t,
                    h_s: h,
                    state: format!(
                        "errors grow by rho(I + h J) = {amp:.5} per step, {:.3e}x per second",
                        (amp.ln() / h).exp()
                    ),
                    h_stable_s: stability_limit(&jy),
                });
                break;
            }
        }
        let (f1, g1) = derivatives(sys, t1, &y1, stats);
        stats.steps += 1;
        sink(&Step::new(
            End { t, y, f, z, g },
            End {
                t: t1,
                y: y1,
                f: f1,
                z: z1,
                g: g1,
            },
            true,
        ));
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

/// The states' Jacobian at (`t`, `y`) by differences, balanced by the limits' magnitudes
/// ([`balanced`]): the matrix whose eigenvalues decide the explicit step's stability.
fn balanced_jacobian<S: Ode<N, Q>, const N: usize, const Q: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    g: &[f64; Q],
    limits: &DivergenceLimits<N>,
    evals: &mut usize,
) -> [[f64; N]; N] {
    let scale = y.map(|v| v.abs().max(1e-3));
    let lin = linearise(sys, t, y, f, g, &scale, evals);
    balanced(&lin.jy, &limits.max_abs)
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

/// Largest explicit Euler step for which the linearisation `jy` ([`balanced_jacobian`]) is
/// stable.
fn stability_limit<const N: usize>(jy: &[[f64; N]; N]) -> f64 {
    // |1 + h lambda| <= 1 needs h <= -2 Re(lambda) / |lambda|^2 for every eigenvalue.
    eigenvalues(jy)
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
    use crate::solver::SolverStats;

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
        let solve = |sys: &Second, h: f64, n: usize| {
            let mut st = SolverStats::default();
            let spec = SolveSpec {
                sys,
                t0: 0.0,
                y0: [0.0, 1.0],
                z0: [0.0],
                event: None,
                stats: &mut st,
                sink: &mut |_| {},
            };
            paper_scheme(spec, h, n, &limits)
        };
        let run = |n: usize| {
            let out = solve(&sys, 1.0 / n as f64, n).expect("stable");
            (out.y[0] - (1.0 - (-1.0f64).exp())).abs()
        };
        let order = (run(1000) / run(2000)).log2();
        assert!((order - 1.0).abs() < 0.05, "order {order}");
        // Stiff lambda = -1e5: Euler needs h < 2e-5; h = 1e-4 blows up.
        let stiff = Second { lambda: -1e5 };
        let err = solve(&stiff, 1e-4, 10_000).expect_err("diverges");
        match err {
            Error::Diverged { h_stable_s, .. } => {
                assert!((h_stable_s - 2e-5).abs() < 2e-6, "limit {h_stable_s}")
            }
            other => panic!("unexpected {other}"),
        }
    }
}
