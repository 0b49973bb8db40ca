//! The closed-form linearisation of [`Dynamics::rhs`]: each formula of the right-hand side
//! differentiated by hand, inside the same branch, and checked against central differences.

use crate::solver::Jacobian;

use super::{
    Dynamics, E_ACC, E_CYL, E_FRICTION, E_LEAK, E_PUMP, E_RECUP, E_RELIEF, E_THROTTLE, E_VALVE, N,
    NE, OMEGA, P, PA, PHI, soft_ramp,
};

impl Dynamics {
    /// The Jacobians d(dy)/dy, d(dz)/dy and the time derivatives d(dy)/dt, d(dz)/dt of
    /// [`Dynamics::rhs`] at (`t`, `y`), differentiated by hand from the same formulas (each
    /// branch of `rhs` is differentiated inside that branch; at a branch's edge the
    /// derivative is the one of the branch `rhs` takes). Time enters through the valve
    /// command only ([`Valve::rate`](super::Valve::rate), from the right). Checked against central differences
    /// at random states in the tests.
    pub fn jacobian(&self, t: f64, y: &[f64; N]) -> Jacobian<N, NE> {
        let (mut dy, mut dz) = ([0.0; N], [0.0; NE]);
        self.rhs_and_jacobian(t, y, &mut dy, &mut dz)
    }

    /// [`Dynamics::rhs`] and [`Dynamics::jacobian`] at one point, sharing the geometry, the
    /// flows and the accumulator's compliance (one sine-cosine and one power instead of
    /// two). The solver takes both at the end of every step: the derivative for the step's
    /// dense output, the Jacobian for the next step. The values are those of `rhs` (the
    /// same operations; the tests check them).
    // Inlined into the solver's adapters, so that the states-only one (the fits, the replay)
    // drops the energy integrals' derivatives and rows instead of computing and copying them.
    #[inline(always)]
    pub fn rhs_and_jacobian(
        &self,
        t: f64,
        y: &[f64; N],
        dy: &mut [f64; N],
        dz: &mut [f64; NE],
    ) -> Jacobian<N, NE> {
        let p = &self.params;
        let (phi, omega, pl, pa) = (y[PHI], y[OMEGA], y[P], y[PA]);
        let u = self.valve.at(t);
        let du = self.valve.rate(t);
        // eq. (3): r = l b1 sin(g) / s, s^2 = l^2 + b1^2 - 2 l b1 cos(g), g = gamma + phi;
        // ds/dphi = r, so dr/dphi = (l b1 cos(g) - r^2) / s.
        let lb = p.l * p.b1;
        let (sin_g, cos_g) = (p.gamma + phi).sin_cos();
        let s = (p.l * p.l + p.b1 * p.b1 - 2.0 * lb * cos_g).sqrt();
        let arm = p.l * (p.b1 * sin_g / s);
        let d_arm = (lb * cos_g - arm * arm) / s;
        let lift = u.max(0.0);
        let lower = (-u).max(0.0);
        // The spool's opening rates from the right (u = 0 opens whichever way u moves).
        let d_lift = if u > 0.0 || (u == 0.0 && du > 0.0) {
            du
        } else {
            0.0
        };
        let d_lower = if u < 0.0 || (u == 0.0 && du < 0.0) {
            -du
        } else {
            0.0
        };
        let q_pump = self.circuit.q_nominal * lift;
        let dq_pump_dt = self.circuit.q_nominal * d_lift;
        // Q_acc = k lift ssqrt(P_A - p) e(P_A) while discharging (e: empty_factor), without
        // e while charging (eq. 2 with sign).
        let (mut q_acc, mut dq_acc_dp, mut dq_acc_dpa, mut dq_acc_dt) = (0.0, 0.0, 0.0, 0.0);
        if self.accumulator && (lift > 0.0 || d_lift > 0.0) {
            let x = pa - pl;
            let (ss, dss) = signed_sqrt_and_slope(x, p.p_cr);
            let (e, de) = if x > 0.0 {
                empty_factor_and_slope(pa, p.p0, p.p_cr)
            } else {
                (1.0, 0.0)
            };
            q_acc = self.circuit.k_throttle * lift * ss * e;
            dq_acc_dp = -self.circuit.k_throttle * lift * dss * e;
            dq_acc_dpa = self.circuit.k_throttle * lift * (dss * e + ss * de);
            dq_acc_dt = self.circuit.k_throttle * ss * e * d_lift;
        }
        let q_cyl = self.circuit.area * arm * omega;
        let dq_cyl_dphi = self.circuit.area * d_arm * omega;
        let dq_cyl_domega = self.circuit.area * arm;
        // Recuperation: opening w^2 / (w^2 + w_c^2) with w = -omega > 0.
        let (mut open, mut d_open_domega) = (0.0, 0.0);
        if self.accumulator && omega < 0.0 {
            let w = -omega;
            let den = w * w + p.omega_check * p.omega_check;
            open = w * w / den;
            d_open_domega = -2.0 * w * p.omega_check * p.omega_check / (den * den);
        }
        let w = (-omega).max(0.0);
        let q_recup = open * self.circuit.area_p * arm * w;
        let dq_recup_dphi = open * self.circuit.area_p * d_arm * w;
        let dq_recup_domega = if omega < 0.0 {
            self.circuit.area_p * arm * (d_open_domega * w - open)
        } else {
            0.0
        };
        let x = pl - p.p_relief;
        let q_relief = p.k_relief * soft_ramp(x, p.relief_band);
        let dq_relief_dp = p.k_relief * soft_ramp_slope(x, p.relief_band);
        let (mut q_valve, mut dq_valve_dp, mut dq_valve_dt) = (0.0, 0.0, 0.0);
        if lower > 0.0 || d_lower > 0.0 {
            let (ss, dss) = signed_sqrt_and_slope(pl - p.p_return, p.p_cr);
            q_valve = p.k_valve * lower * ss;
            dq_valve_dp = p.k_valve * lower * dss;
            dq_valve_dt = p.k_valve * ss * d_lower;
        }
        let q_leak = p.a_y * pl;
        // Recuperation torque T = P_A A_p r open.
        let dt_recup_dphi = pa * self.circuit.area_p * d_arm * open;
        let dt_recup_domega = pa * self.circuit.area_p * arm * d_open_domega;
        let dt_recup_dpa = self.circuit.area_p * arm * open;
        // Without the accumulator its flows and so P_A' and its row are zero whatever C is
        // (1 here spares the power).
        let (c_acc, dc_acc) = if self.accumulator {
            accumulator_compliance_and_slope(pa, p.p0, p.v0, p.k, p.e_liq)
        } else {
            (1.0, 0.0)
        };
        let q_net_acc = q_recup - q_acc;
        let (sin_ga, cos_ga) = (phi - p.alpha).sin_cos();

        // The right-hand side, as in `rhs`.
        let t_recup = pa * self.circuit.area_p * arm * open;
        let stop = self.stops.torque(phi, omega);
        let torque = self.circuit.area * arm * pl - self.m_g * cos_ga + t_recup - p.c_visc * omega
            + stop.torque;
        dy[PHI] = omega;
        dy[OMEGA] = torque * self.inv_j_total;
        dy[P] = (q_pump + q_acc - q_cyl - q_leak - q_relief - q_valve) * self.inv_line_compliance;
        dy[PA] = q_net_acc / c_acc;
        dz[E_PUMP] = pl * q_pump;
        dz[E_ACC] = pl * q_acc;
        dz[E_CYL] = pl * q_cyl;
        dz[E_THROTTLE] = (pa - pl) * q_acc;
        dz[E_LEAK] = pl * q_leak;
        dz[E_RELIEF] = pl * q_relief;
        dz[E_VALVE] = pl * q_valve;
        dz[E_RECUP] = pa * q_recup;
        dz[E_FRICTION] = p.c_visc * omega * omega + stop.loss;

        let mut jac = Jacobian {
            jy: [[0.0; N]; N],
            jz: [[0.0; N]; NE],
            ft: [0.0; N],
            gt: [0.0; NE],
        };
        // dphi/dt = omega.
        jac.jy[PHI][OMEGA] = 1.0;
        // eq. (1), line 1: J omega' = A r p - M_g cos(phi - alpha) + T - c omega.
        let inv_j = self.inv_j_total;
        jac.jy[OMEGA][PHI] =
            (self.circuit.area * d_arm * pl + self.m_g * sin_ga + dt_recup_dphi + stop.d_phi)
                * inv_j;
        jac.jy[OMEGA][OMEGA] = (dt_recup_domega - p.c_visc + stop.d_omega) * inv_j;
        jac.jy[OMEGA][P] = self.circuit.area * arm * inv_j;
        jac.jy[OMEGA][PA] = dt_recup_dpa * inv_j;
        // eq. (1), line 2: (V/E) p' = Q_pump + Q_acc - Q_cyl - a_y p - Q_relief - Q_valve.
        let inv_c = self.inv_line_compliance;
        jac.jy[P][PHI] = -dq_cyl_dphi * inv_c;
        jac.jy[P][OMEGA] = -dq_cyl_domega * inv_c;
        jac.jy[P][P] = (dq_acc_dp - p.a_y - dq_relief_dp - dq_valve_dp) * inv_c;
        jac.jy[P][PA] = dq_acc_dpa * inv_c;
        jac.ft[P] = (dq_pump_dt + dq_acc_dt - dq_valve_dt) * inv_c;
        // eq. (1), line 3: P_A' = (Q_recup - Q_acc) / C(P_A).
        let inv_c_acc = 1.0 / c_acc;
        jac.jy[PA][PHI] = dq_recup_dphi * inv_c_acc;
        jac.jy[PA][OMEGA] = dq_recup_domega * inv_c_acc;
        jac.jy[PA][P] = -dq_acc_dp * inv_c_acc;
        jac.jy[PA][PA] = -dq_acc_dpa * inv_c_acc - q_net_acc * dc_acc * inv_c_acc * inv_c_acc;
        jac.ft[PA] = -dq_acc_dt * inv_c_acc;
        // The energy integrands (products of a pressure and a flow).
        let z = &mut jac.jz;
        z[E_PUMP][P] = q_pump;
        jac.gt[E_PUMP] = pl * dq_pump_dt;
        z[E_ACC][P] = q_acc + pl * dq_acc_dp;
        z[E_ACC][PA] = pl * dq_acc_dpa;
        jac.gt[E_ACC] = pl * dq_acc_dt;
        z[E_CYL][PHI] = pl * dq_cyl_dphi;
        z[E_CYL][OMEGA] = pl * dq_cyl_domega;
        z[E_CYL][P] = q_cyl;
        z[E_THROTTLE][P] = -q_acc + (pa - pl) * dq_acc_dp;
        z[E_THROTTLE][PA] = q_acc + (pa - pl) * dq_acc_dpa;
        jac.gt[E_THROTTLE] = (pa - pl) * dq_acc_dt;
        z[E_LEAK][P] = q_leak + pl * p.a_y;
        z[E_RELIEF][P] = q_relief + pl * dq_relief_dp;
        z[E_VALVE][P] = q_valve + pl * dq_valve_dp;
        jac.gt[E_VALVE] = pl * dq_valve_dt;
        z[E_RECUP][PHI] = pa * dq_recup_dphi;
        z[E_RECUP][OMEGA] = pa * dq_recup_domega;
        z[E_RECUP][PA] = q_recup;
        // Viscous friction c omega^2 and the stop's damping loss c_stop omega^2.
        z[E_FRICTION][OMEGA] = 2.0 * (p.c_visc - stop.d_omega) * omega;
        jac
    }
}

/// [`empty_factor`](super::empty_factor) and its derivative in `pa`.
fn empty_factor_and_slope(pa: f64, p0: f64, band: f64) -> (f64, f64) {
    let x = (pa - p0) / band;
    if x <= 0.0 || x >= 1.0 {
        (x.clamp(0.0, 1.0), 0.0)
    } else {
        (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / band)
    }
}

/// [`signed_sqrt`](crate::physics::signed_sqrt) and its derivative: d/dx x (x^2 + c^2)^(-1/4)
/// = (x^2 + 2 c^2) / (2 (x^2 + c^2)^(5/4)).
fn signed_sqrt_and_slope(x: f64, x_cr: f64) -> (f64, f64) {
    let r = x * x + x_cr * x_cr;
    let q = r.sqrt().sqrt(); // r^(1/4)
    (x / q, (x * x + 2.0 * x_cr * x_cr) / (2.0 * r * q))
}

/// [`accumulator_compliance`](crate::physics::accumulator_compliance) C(P_A) and dC/dP_A. With x = (P0/P_A)^(1/K) (1 at and below
/// P0), dx/dP_A = -x / (K P_A) above P0, and C = V0 ((1 - x)/E_liq + x / (K P_A)).
fn accumulator_compliance_and_slope(pa: f64, p0: f64, v0: f64, k: f64, e_liq: f64) -> (f64, f64) {
    let (x, dx) = if pa <= p0 {
        (1.0, 0.0)
    } else {
        let x = (p0 / pa).powf(1.0 / k);
        (x, -x / (k * pa))
    };
    let c = v0 * ((1.0 - x) / e_liq + x / (k * pa));
    let dc = v0 * (-dx / e_liq + dx / (k * pa) - x / (k * pa * pa));
    (c, dc)
}

/// Slope of [`soft_ramp`](super::soft_ramp): 0, x / band, 1.
fn soft_ramp_slope(x: f64, band: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x < band {
        x / band
    } else {
        1.0
    }
}

#[cfg(test)]
// Jacobian rows and columns read best with explicit indices.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::system::Valve;

    /// Deterministic numbers in [0, 1) (64-bit LCG, Knuth's MMIX constants).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn eval(d: &Dynamics, t: f64, y: &[f64; N]) -> ([f64; N], [f64; NE]) {
        let (mut dy, mut dz) = ([0.0; N], [0.0; NE]);
        d.rhs(t, y, &mut dy, &mut dz);
        (dy, dz)
    }

    /// Largest |closed form - central difference| of one row, each column scaled by its
    /// state's scale, relative to the row's largest scaled entry.
    fn row_error(analytic: &[f64], fd: &[f64], scale: &[f64]) -> f64 {
        let size = analytic
            .iter()
            .zip(scale)
            .map(|(a, s)| (a * s).abs())
            .fold(0.0, f64::max);
        let worst = analytic
            .iter()
            .zip(fd)
            .zip(scale)
            .map(|((a, f), s)| ((a - f) * s).abs())
            .fold(0.0, f64::max);
        if size == 0.0 { worst } else { worst / size }
    }

    #[test]
    fn rhs_and_jacobian_gives_the_values_of_rhs() {
        let params = Params::lv184a10().expect("shipped parameters");
        let mut rng = Lcg(7);
        for case in 0..2000 {
            let mut d = Dynamics::new(&params, case % 3 != 0);
            d.valve = match case % 4 {
                0 => Valve {
                    t0: 0.0,
                    t1: 1.0,
                    u0: 0.0,
                    u1: 0.8,
                },
                1 => Valve::constant(-0.6),
                2 => Valve::constant(0.0),
                _ => Valve::constant(1.0),
            };
            let t = rng.next();
            let y = [
                -0.3 + 1.2 * rng.next(),
                rng.next() - 0.6,
                2.2e7 * rng.next(),
                params.p0 - 1e5 + 1e7 * rng.next(),
            ];
            let (mut a, mut az) = ([0.0; N], [0.0; NE]);
            let (mut b, mut bz) = ([0.0; N], [0.0; NE]);
            d.rhs(t, &y, &mut a, &mut az);
            d.rhs_and_jacobian(t, &y, &mut b, &mut bz);
            // The same operations; sin_cos may round the gravity moment's cosine differently
            // from cos in the last bit.
            for (x, z) in a.iter().chain(&az).zip(b.iter().chain(&bz)) {
                assert!(
                    (x - z).abs() <= 1e-14 * x.abs().max(1e-300),
                    "{x:e} vs {z:e} at t = {t}, y = {y:?}"
                );
            }
        }
    }

    #[test]
    fn closed_form_jacobian_matches_central_differences() {
        let params = Params::lv184a10().expect("shipped parameters");
        // The states' scales (SCALE of scenario/runner.rs) and 1 s for time; central differences with
        // steps of 1e-6 scale: truncation (h/x)^2 and round-off eps x/h both far below 1e-6.
        let scale: [f64; N + 1] = [1.0, 0.1, 1e7, 1e7, 1.0];
        let mut rng = Lcg(2026);
        let (mut checked, mut worst) = (0, 0.0f64);
        for case in 0..3000 {
            let accumulator = case % 4 != 0;
            let mut d = Dynamics::new(&params, accumulator);
            d.set_load_mass(200.0 + 600.0 * rng.next());
            // Lift or lowering ramps (time-dependent), held lift or lowering, closed.
            let u_end = match case % 5 {
                0 | 2 => 0.05 + 0.95 * rng.next(),
                1 | 3 => -(0.05 + 0.95 * rng.next()),
                _ => 0.0,
            };
            d.valve = if case % 5 < 2 {
                Valve {
                    t0: 1.0,
                    t1: 1.3,
                    u0: 0.0,
                    u1: u_end,
                }
            } else {
                Valve::constant(u_end)
            };
            let t = 1.0 + 0.3 * (0.01 + 0.98 * rng.next());
            let (p0, band) = (params.p0, params.p_cr);
            let y = [
                -0.3 + 1.2 * rng.next(),
                // Near the recuperation check valve's regularisation (1e-3 rad/s) or anywhere.
                if rng.next() < 0.3 {
                    0.005 * (rng.next() - 0.8)
                } else {
                    rng.next() - 0.5
                },
                // Below, in and above the relief valve's band at 20 MPa.
                if rng.next() < 0.3 {
                    params.p_relief + 4.0 * params.relief_band * (rng.next() - 0.25)
                } else {
                    2.2e7 * rng.next()
                },
                // In the empty factor's band above P0, or in the gas law's range.
                if rng.next() < 0.3 {
                    p0 + band * (3.0 * rng.next() - 1.0)
                } else {
                    p0 + 1e7 * rng.next()
                },
            ];
            // The branches' edges, where one-sided slopes differ (central differences
            // straddling them are not derivatives).
            let edges = [
                y[PA] - y[P],
                y[PA] - p0,
                y[PA] - p0 - band,
                y[P] - params.p_relief,
                y[P] - params.p_relief - params.relief_band,
            ];
            if edges.iter().any(|e| e.abs() < 1e3) || y[OMEGA].abs() < 1e-6 {
                continue;
            }
            let jac = d.jacobian(t, &y);
            let mut fd_y = [[0.0; N + 1]; N];
            let mut fd_z = [[0.0; N + 1]; NE];
            for j in 0..=N {
                // The check valve's opening varies on the scale of omega itself near 0:
                // h <= 1e-3 |omega| keeps the truncation error at (h/omega)^2 / 6 < 2e-7.
                let h = if j == OMEGA {
                    (1e-6 * scale[j]).min(1e-3 * y[OMEGA].abs())
                } else {
                    1e-6 * scale[j]
                };
                let (plus, minus) = if j < N {
                    let (mut yp, mut ym) = (y, y);
                    yp[j] += h;
                    ym[j] -= h;
                    (eval(&d, t, &yp), eval(&d, t, &ym))
                } else {
                    (eval(&d, t + h, &y), eval(&d, t - h, &y))
                };
                for i in 0..N {
                    fd_y[i][j] = (plus.0[i] - minus.0[i]) / (2.0 * h);
                }
                for i in 0..NE {
                    fd_z[i][j] = (plus.1[i] - minus.1[i]) / (2.0 * h);
                }
            }
            // Each row of the closed form (df/dy | df/dt) against its differences.
            let rows = (0..N)
                .map(|i| ("dy", i, jac.jy[i], jac.ft[i], fd_y[i]))
                .chain((0..NE).map(|i| ("dz", i, jac.jz[i], jac.gt[i], fd_z[i])));
            for (what, i, dy, dt, fd) in rows {
                let mut row = [0.0; N + 1];
                row[..N].copy_from_slice(&dy);
                row[N] = dt;
                let e = row_error(&row, &fd, &scale);
                assert!(
                    e < 1e-6,
                    "d({what}[{i}]): closed form {row:?} vs differences {fd:?} at t = {t}, y = \
                     {y:?}, valve {:?}, accumulator {accumulator} (error {e:e})",
                    d.valve
                );
                worst = worst.max(e);
            }
            checked += 1;
        }
        println!("closed-form Jacobian: {checked} states, worst scaled error {worst:e}");
        assert!(checked > 2500, "only {checked} states away from the edges");
    }
}
