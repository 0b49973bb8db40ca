//! The right-hand side of the model: equations (1)-(3) in their physically consistent form,
//! with the relief valve, the check valves, the directional valve and the recuperation
//! cylinder (see the crate docs for every deviation from the paper).
//!
//! State `y = [phi, omega, p, P_A]` (rad, rad/s, Pa, Pa); the energy integrals `z`
//! (J, see the `E_*` indices) are carried along as quadratures.

use crate::params::Params;
use crate::physics::{
    accumulator_compliance, accumulator_energy, cylinder_length_and_sin_beta, gravity_moment, k_ak,
    line_energy, moment_arm, piston_area, potential_energy, pump_flow, signed_sqrt,
};
use crate::solver::Jacobian;

/// Number of state variables.
pub const N: usize = 4;
/// Number of energy integrals.
pub const NE: usize = 9;

/// Index of the boom angle phi \[rad\] in the state.
pub const PHI: usize = 0;
/// Index of the boom speed phi' [rad/s].
pub const OMEGA: usize = 1;
/// Index of the piston-side line pressure p \[Pa\].
pub const P: usize = 2;
/// Index of the accumulator pressure P_A \[Pa\].
pub const PA: usize = 3;

/// Energy integral: pump energy into the line, integral of p Q_pump \[J\].
pub const E_PUMP: usize = 0;
/// Energy integral: accumulator energy delivered into the line, integral of p Q_acc \[J\].
pub const E_ACC: usize = 1;
/// Energy integral: hydraulic energy delivered to the boom cylinder, integral of p A r phi' \[J\].
pub const E_CYL: usize = 2;
/// Energy integral: throttle (damper) loss, integral of (P_A - p) Q_acc \[J\].
pub const E_THROTTLE: usize = 3;
/// Energy integral: leakage loss, integral of a_y p^2 \[J\].
pub const E_LEAK: usize = 4;
/// Energy integral: relief valve loss, integral of p Q_relief \[J\].
pub const E_RELIEF: usize = 5;
/// Energy integral: loss in the directional valve when lowering, integral of p Q_valve \[J\].
pub const E_VALVE: usize = 6;
/// Energy integral: energy pumped into the accumulator by the recuperation cylinder,
/// integral of P_A Q_recup \[J\].
pub const E_RECUP: usize = 7;
/// Energy integral: viscous friction loss, integral of c omega^2 \[J\].
pub const E_FRICTION: usize = 8;

/// Directional valve command u(t) in [-1, 1] (+1 full lift, -1 full lowering), linear from
/// `u0` at `t0` to `u1` at `t1` and constant outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Valve {
    /// Start of the ramp \[s\].
    pub t0: f64,
    /// End of the ramp \[s\].
    pub t1: f64,
    /// Command at and before `t0`.
    pub u0: f64,
    /// Command at and after `t1`.
    pub u1: f64,
}

impl Valve {
    /// A constant command.
    pub fn constant(u: f64) -> Valve {
        Valve {
            t0: 0.0,
            t1: 0.0,
            u0: u,
            u1: u,
        }
    }

    /// The command at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        if self.t1 <= self.t0 {
            return self.u1;
        }
        let s = ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0);
        self.u0 + (self.u1 - self.u0) * s
    }

    /// du/dt at `t` from the right: the ramp's slope on [t0, t1), 0 elsewhere.
    pub fn rate(&self, t: f64) -> f64 {
        if self.t1 > self.t0 && t >= self.t0 && t < self.t1 {
            (self.u1 - self.u0) / (self.t1 - self.t0)
        } else {
            0.0
        }
    }
}

/// Every flow and pressure of the circuit at one instant (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Flows {
    /// Valve command [-1, 1].
    pub u: f64,
    /// Pump flow into the piston-side line [m^3/s].
    pub q_pump: f64,
    /// Flow from the accumulator through the damper into the line [m^3/s] (negative: charging).
    pub q_acc: f64,
    /// Flow swept by the boom cylinder, A r phi' [m^3/s].
    pub q_cyl: f64,
    /// Flow from the recuperation cylinder into the accumulator [m^3/s].
    pub q_recup: f64,
    /// Opening of the recuperation delivery check valve, 0..1.
    pub recup_open: f64,
    /// Flow through the relief valve [m^3/s].
    pub q_relief: f64,
    /// Flow from the piston side to tank through the directional valve (lowering) [m^3/s].
    pub q_valve: f64,
    /// Leakage flow [m^3/s].
    pub q_leak: f64,
    /// Pump outlet pressure \[Pa\].
    pub p_pump: f64,
    /// Rod-side pressure of the boom cylinder \[Pa\].
    pub p_rod: f64,
    /// Moment arm r(phi) \[m\].
    pub arm: f64,
    /// sin(beta)(phi) (eq. 3).
    pub sin_beta: f64,
    /// Boom cylinder length \[m\].
    pub s: f64,
}

/// The model with one configuration (accumulator on or off) and one load.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// The parameters.
    pub params: Params,
    /// True when the accumulator branch and the recuperation cylinder are connected.
    pub accumulator: bool,
    /// Weight of the load in the grab [N] (G_logs of this run).
    pub g_logs: f64,
    /// Moment of inertia of the load about O1 [kg m^2] (J_logs of this run).
    pub j_logs: f64,
    /// The valve command of the current segment.
    pub valve: Valve,
    area: f64,
    area_p: f64,
    j_total: f64,
    m_g: f64,
    k_throttle: f64,
    q_nominal: f64,
    line_compliance: f64,
}

impl Dynamics {
    /// The model for `params` with the file's load (G_logs, J_logs).
    pub fn new(params: &Params, accumulator: bool) -> Dynamics {
        let mut d = Dynamics {
            params: params.clone(),
            accumulator,
            g_logs: params.g_logs,
            j_logs: params.j_logs,
            valve: Valve::constant(0.0),
            area: piston_area(params.d_c),
            area_p: piston_area(params.d_p),
            j_total: 0.0,
            m_g: 0.0,
            k_throttle: k_ak(params.mu, params.d_ak, params.rho),
            q_nominal: pump_flow(params.q_n, params.n_n),
            line_compliance: params.v_sum / params.e_red,
        };
        d.set_load(params.g_logs, params.j_logs);
        d
    }

    /// Changes the load (weight [N], inertia about O1 [kg m^2]).
    pub fn set_load(&mut self, g_logs: f64, j_logs: f64) {
        let p = &self.params;
        self.g_logs = g_logs;
        self.j_logs = j_logs;
        self.j_total = j_logs + p.j_stick + p.j_boom;
        self.m_g = gravity_moment(g_logs, p.l_load, p.g_stick, p.l_stick, p.g_boom, p.l_boom);
    }

    /// A load of `mass_kg` carried at the reach L as a point mass: G = m g, J = m L^2.
    pub fn set_load_mass(&mut self, mass_kg: f64) {
        let (g, l) = (self.params.g, self.params.l_load);
        self.set_load(mass_kg * g, mass_kg * l * l);
    }

    /// Gravity moment amplitude M_g [N m] of the current load.
    pub fn gravity_moment(&self) -> f64 {
        self.m_g
    }

    /// Total moment of inertia J [kg m^2].
    pub fn inertia(&self) -> f64 {
        self.j_total
    }

    /// Boom cylinder piston area A [m^2].
    pub fn area(&self) -> f64 {
        self.area
    }

    /// Line pressure that holds the boom at rest at `phi` against gravity alone \[Pa\]
    /// (eq. 1 with phi'' = 0, phi' = 0).
    pub fn holding_pressure(&self, phi: f64) -> f64 {
        let p = &self.params;
        self.m_g * (phi - p.alpha).cos() / (self.area * moment_arm(p.l, p.b1, p.gamma, phi))
    }

    /// All flows at time `t` and state `y`.
    pub fn flows(&self, t: f64, y: &[f64; N]) -> Flows {
        let p = &self.params;
        let (phi, omega, pl, pa) = (y[PHI], y[OMEGA], y[P], y[PA]);
        let u = self.valve.at(t);
        // eq. (3): s and sin(beta) from one cosine rule; r = l sin(beta).
        let (s, sin_beta) = cylinder_length_and_sin_beta(p.l, p.b1, p.gamma, phi);
        let arm = p.l * sin_beta;
        let lift = u.max(0.0);
        let lower = (-u).max(0.0);
        let q_pump = self.q_nominal * lift;
        // Accumulator branch: open with the lift spool; signed, regularised throttle law
        // (eq. 2 with sign), discharge only while gas law region P_A > P0 holds.
        let q_acc = if self.accumulator && lift > 0.0 {
            let q = self.k_throttle * lift * signed_sqrt(pa - pl, p.p_cr);
            if q > 0.0 {
                q * empty_factor(pa, p.p0, p.p_cr)
            } else {
                q
            }
        } else {
            0.0
        };
        let q_cyl = self.area * arm * omega;
        // Recuperation cylinder: compressed when lowering (omega < 0), delivers through its
        // check valve into the accumulator; the opening is regularised over omega_check.
        let recup_open = if self.accumulator && omega < 0.0 {
            let w = -omega;
            w * w / (w * w + p.omega_check * p.omega_check)
        } else {
            0.0
        };
        let q_recup = recup_open * self.area_p * arm * (-omega).max(0.0);
        let q_relief = p.k_relief * soft_ramp(pl - p.p_relief, p.relief_band);
        let q_valve = if lower > 0.0 {
            p.k_valve * lower * signed_sqrt(pl - p.p_return, p.p_cr)
        } else {
            0.0
        };
        let q_leak = p.a_y * pl;
        let p_pump = p.p_standby + (pl.max(p.p_standby) - p.p_standby) * lift;
        Flows {
            u,
            q_pump,
            q_acc,
            q_cyl,
            q_recup,
            recup_open,
            q_relief,
            q_valve,
            q_leak,
            p_pump,
            p_rod: p.p_return,
            arm,
            sin_beta,
            s,
        }
    }

    /// The right-hand side dy/dt and the energy integrands (powers) dz/dt.
    pub fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], dz: &mut [f64; NE]) {
        let p = &self.params;
        let f = self.flows(t, y);
        let (phi, omega, pl, pa) = (y[PHI], y[OMEGA], y[P], y[PA]);
        // Recuperation torque: the chamber pressure P_A s on area A_p at arm r, so that its
        // power T omega equals -P_A Q_recup exactly.
        let t_recup = pa * self.area_p * f.arm * f.recup_open;
        // eq. (1), line 1, with viscous friction.
        let torque =
            self.area * f.arm * pl - self.m_g * (phi - p.alpha).cos() + t_recup - p.c_visc * omega;
        dy[PHI] = omega;
        dy[OMEGA] = torque / self.j_total;
        // eq. (1), line 2, physical sign: (V/E) p' = Q_pump + Q_acc - A r phi' - a_y p - ...
        dy[P] = (f.q_pump + f.q_acc - f.q_cyl - f.q_leak - f.q_relief - f.q_valve)
            / self.line_compliance;
        // eq. (1), line 3: C(P_A) P_A' = Q_recup - Q_acc.
        dy[PA] = (f.q_recup - f.q_acc) / accumulator_compliance(pa, p.p0, p.v0, p.k, p.e_liq);
        dz[E_PUMP] = pl * f.q_pump;
        dz[E_ACC] = pl * f.q_acc;
        dz[E_CYL] = pl * f.q_cyl;
        dz[E_THROTTLE] = (pa - pl) * f.q_acc;
        dz[E_LEAK] = pl * f.q_leak;
        dz[E_RELIEF] = pl * f.q_relief;
        dz[E_VALVE] = pl * f.q_valve;
        dz[E_RECUP] = pa * f.q_recup;
        dz[E_FRICTION] = p.c_visc * omega * omega;
    }

    /// The Jacobians d(dy)/dy, d(dz)/dy and the time derivatives d(dy)/dt, d(dz)/dt of
    /// [`Dynamics::rhs`] at (`t`, `y`), differentiated by hand from the same formulas (each
    /// branch of `rhs` is differentiated inside that branch; at a branch's edge the
    /// derivative is the one of the branch `rhs` takes). Time enters through the valve
    /// command only ([`Valve::rate`], from the right). Checked against central differences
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
        let q_pump = self.q_nominal * lift;
        let dq_pump_dt = self.q_nominal * d_lift;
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
            q_acc = self.k_throttle * lift * ss * e;
            dq_acc_dp = -self.k_throttle * lift * dss * e;
            dq_acc_dpa = self.k_throttle * lift * (dss * e + ss * de);
            dq_acc_dt = self.k_throttle * ss * e * d_lift;
        }
        let q_cyl = self.area * arm * omega;
        let dq_cyl_dphi = self.area * d_arm * omega;
        let dq_cyl_domega = self.area * arm;
        // Recuperation: opening w^2 / (w^2 + w_c^2) with w = -omega > 0.
        let (mut open, mut d_open_domega) = (0.0, 0.0);
        if self.accumulator && omega < 0.0 {
            let w = -omega;
            let den = w * w + p.omega_check * p.omega_check;
            open = w * w / den;
            d_open_domega = -2.0 * w * p.omega_check * p.omega_check / (den * den);
        }
        let w = (-omega).max(0.0);
        let q_recup = open * self.area_p * arm * w;
        let dq_recup_dphi = open * self.area_p * d_arm * w;
        let dq_recup_domega = if omega < 0.0 {
            self.area_p * arm * (d_open_domega * w - open)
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
        let dt_recup_dphi = pa * self.area_p * d_arm * open;
        let dt_recup_domega = pa * self.area_p * arm * d_open_domega;
        let dt_recup_dpa = self.area_p * arm * open;
        let (c_acc, dc_acc) = accumulator_compliance_and_slope(pa, p.p0, p.v0, p.k, p.e_liq);
        let q_net_acc = q_recup - q_acc;
        let (sin_ga, cos_ga) = (phi - p.alpha).sin_cos();

        // The right-hand side, as in `rhs`.
        let t_recup = pa * self.area_p * arm * open;
        let torque = self.area * arm * pl - self.m_g * cos_ga + t_recup - p.c_visc * omega;
        dy[PHI] = omega;
        dy[OMEGA] = torque / self.j_total;
        dy[P] = (q_pump + q_acc - q_cyl - q_leak - q_relief - q_valve) / self.line_compliance;
        dy[PA] = q_net_acc / c_acc;
        dz[E_PUMP] = pl * q_pump;
        dz[E_ACC] = pl * q_acc;
        dz[E_CYL] = pl * q_cyl;
        dz[E_THROTTLE] = (pa - pl) * q_acc;
        dz[E_LEAK] = pl * q_leak;
        dz[E_RELIEF] = pl * q_relief;
        dz[E_VALVE] = pl * q_valve;
        dz[E_RECUP] = pa * q_recup;
        dz[E_FRICTION] = p.c_visc * omega * omega;

        let mut jac = Jacobian {
            jy: [[0.0; N]; N],
            jz: [[0.0; N]; NE],
            ft: [0.0; N],
            gt: [0.0; NE],
        };
        // dphi/dt = omega.
        jac.jy[PHI][OMEGA] = 1.0;
        // eq. (1), line 1: J omega' = A r p - M_g cos(phi - alpha) + T - c omega.
        let j = self.j_total;
        jac.jy[OMEGA][PHI] = (self.area * d_arm * pl + self.m_g * sin_ga + dt_recup_dphi) / j;
        jac.jy[OMEGA][OMEGA] = (dt_recup_domega - p.c_visc) / j;
        jac.jy[OMEGA][P] = self.area * arm / j;
        jac.jy[OMEGA][PA] = dt_recup_dpa / j;
        // eq. (1), line 2: (V/E) p' = Q_pump + Q_acc - Q_cyl - a_y p - Q_relief - Q_valve.
        let c = self.line_compliance;
        jac.jy[P][PHI] = -dq_cyl_dphi / c;
        jac.jy[P][OMEGA] = -dq_cyl_domega / c;
        jac.jy[P][P] = (dq_acc_dp - p.a_y - dq_relief_dp - dq_valve_dp) / c;
        jac.jy[P][PA] = dq_acc_dpa / c;
        jac.ft[P] = (dq_pump_dt + dq_acc_dt - dq_valve_dt) / c;
        // eq. (1), line 3: P_A' = (Q_recup - Q_acc) / C(P_A).
        jac.jy[PA][PHI] = dq_recup_dphi / c_acc;
        jac.jy[PA][OMEGA] = dq_recup_domega / c_acc;
        jac.jy[PA][P] = -dq_acc_dp / c_acc;
        jac.jy[PA][PA] = -dq_acc_dpa / c_acc - q_net_acc * dc_acc / (c_acc * c_acc);
        jac.ft[PA] = -dq_acc_dt / c_acc;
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
        z[E_FRICTION][OMEGA] = 2.0 * p.c_visc * omega;
        jac
    }

    /// Energy stored in the state \[J\]: (potential, kinetic, line, accumulator).
    pub fn stored_energy(&self, y: &[f64; N]) -> [f64; 4] {
        let p = &self.params;
        [
            potential_energy(self.m_g, y[PHI], p.alpha),
            0.5 * self.j_total * y[OMEGA] * y[OMEGA],
            line_energy(y[P], p.v_sum, p.e_red),
            accumulator_energy(y[PA], p.p0, p.v0, p.k, p.e_liq),
        ]
    }
}

/// Smooth 0 -> 1 factor that stops the discharge as P_A falls to P0: the accumulator is
/// empty at P0 (eq. 1's gas law holds only for P_A >= P0).
fn empty_factor(pa: f64, p0: f64, band: f64) -> f64 {
    let x = ((pa - p0) / band).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// [`empty_factor`] and its derivative in `pa`.
fn empty_factor_and_slope(pa: f64, p0: f64, band: f64) -> (f64, f64) {
    let x = (pa - p0) / band;
    if x <= 0.0 || x >= 1.0 {
        (x.clamp(0.0, 1.0), 0.0)
    } else {
        (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / band)
    }
}

/// [`signed_sqrt`] and its derivative: d/dx x (x^2 + c^2)^(-1/4)
/// = (x^2 + 2 c^2) / (2 (x^2 + c^2)^(5/4)).
fn signed_sqrt_and_slope(x: f64, x_cr: f64) -> (f64, f64) {
    let r = x * x + x_cr * x_cr;
    let q = r.sqrt().sqrt(); // r^(1/4)
    (x / q, (x * x + 2.0 * x_cr * x_cr) / (2.0 * r * q))
}

/// [`accumulator_compliance`] C(P_A) and dC/dP_A. With x = (P0/P_A)^(1/K) (1 at and below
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

/// Slope of [`soft_ramp`]: 0, x / band, 1.
fn soft_ramp_slope(x: f64, band: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x < band {
        x / band
    } else {
        1.0
    }
}

/// C1 ramp: 0 below 0, x^2/(2 band) up to band, x - band/2 above (relief valve opening).
fn soft_ramp(x: f64, band: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x < band {
        x * x / (2.0 * band)
    } else {
        x - band / 2.0
    }
}

#[cfg(test)]
// Jacobian rows and columns read best with explicit indices.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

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
        // The states' scales (scenario.rs SCALE) and 1 s for time; central differences with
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
            for i in 0..N {
                let mut row = [0.0; N + 1];
                row[..N].copy_from_slice(&jac.jy[i]);
                row[N] = jac.ft[i];
                let e = row_error(&row, &fd_y[i], &scale);
                assert!(
                    e < 1e-6,
                    "d(dy[{i}]): closed form {row:?} vs differences {:?} at t = {t}, y = \
                     {y:?}, valve {:?}, accumulator {accumulator} (error {e:e})",
                    fd_y[i],
                    d.valve
                );
                worst = worst.max(e);
            }
            for i in 0..NE {
                let mut row = [0.0; N + 1];
                row[..N].copy_from_slice(&jac.jz[i]);
                row[N] = jac.gt[i];
                let e = row_error(&row, &fd_z[i], &scale);
                assert!(
                    e < 1e-6,
                    "d(dz[{i}]): closed form {row:?} vs differences {:?} at t = {t}, y = \
                     {y:?}, valve {:?}, accumulator {accumulator} (error {e:e})",
                    fd_z[i],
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
